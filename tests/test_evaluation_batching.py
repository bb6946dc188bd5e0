"""Evaluation numbers belong to the episodes, not to how they are batched or grouped: the same
parameters give the same per-episode metrics at any batch size, in a one-split or a
several-split evaluator, and ``python -m gesjax.evaluate`` over several run dirs of one config
shares one evaluator and writes each run's tables."""

import json

import jax
import numpy as np
import pytest

from gesjax import evaluate
from gesjax.evaluation import EpisodeEvaluator, SplitsEvaluator
from gesjax.experiment import TrainConfig, policy_config, resolve_defaults
from gesjax.nn.policy import make_policy

CFG = resolve_defaults(TrainConfig(room_type="bathroom", method="referencing", resolution=32,
                                   gru_size=16, num_envs=4, num_steps=4, num_minibatches=2))
VARYING = ("path_length", "steps", "collisions", "stops", "final_geodesic")


@pytest.fixture(scope="module")
def setup():
    policy = make_policy(policy_config(CFG))
    params = policy.init(jax.random.PRNGKey(7))
    both = SplitsEvaluator(CFG, policy, ("val", "test"), episodes_per_scene=2, batch_size=3)
    return policy, params, both, both.episode_metrics(params)


def test_untrained_policy_metrics_vary_so_the_comparisons_mean_something(setup):
    *_, metrics = setup
    for split in ("val", "test"):
        assert len(metrics[split]["steps"]) == 10  # 5 bathroom scenes x 2 episodes
        assert np.unique(metrics[split]["path_length"]).size > 3
        assert metrics[split]["stops"].sum() > 0


def test_batch_size_does_not_change_any_episode(setup):
    policy, params, both, metrics = setup
    alone = EpisodeEvaluator(both.env, policy, both.run.episodes, batch_size=7)(params)
    joined = {k: np.concatenate([metrics["val"][k], metrics["test"][k]]) for k in VARYING}
    for name in VARYING:
        np.testing.assert_allclose(alone[name], joined[name], rtol=1e-6, err_msg=name)


def test_a_split_evaluated_alone_matches_it_evaluated_with_others(setup):
    policy, params, _, metrics = setup
    test_only = SplitsEvaluator(CFG, policy, ("test",), episodes_per_scene=2, batch_size=4)
    alone = test_only.episode_metrics(params)["test"]
    for name in VARYING + ("success_1", "spl_1", "success"):
        np.testing.assert_allclose(alone[name], metrics["test"][name], rtol=1e-6, err_msg=name)


def test_evaluate_cli_takes_several_runs_of_one_config(tmp_path):
    import shutil

    from gesjax import train
    tiny = ["--room-type", "bathroom", "--method", "baseline", "--total-steps", "32",
            "--num-envs", "2", "--num-steps", "16", "--num-minibatches", "1",
            "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "16",
            "--eval-episodes-per-scene", "0", "--seed", "1"]
    runs = [tmp_path / "s1", tmp_path / "s2", tmp_path / "other"]
    assert train.main(tiny + ["--run-dir", str(runs[0])]) == 0
    for run, change in zip(runs[1:], ({"seed": 2}, {"method": "referencing"})):
        shutil.copytree(runs[0], run)  # same checkpoint; only the config differs
        config = json.loads((run / "config.json").read_text())
        (run / "config.json").write_text(json.dumps({**config, **change}))
    assert evaluate.main(["--run-dir", f"{runs[0]},{runs[1]}", "--split", "test",
                          "--episodes-per-scene", "1", "--out-root", str(tmp_path / "eval")]) == 0
    results = [json.loads((tmp_path / "eval" / r.name / "results.json").read_text()) for r in runs[:2]]
    assert [r["train_seed"] for r in results] == [1, 2]
    assert results[0]["splits"] == results[1]["splits"] and results[0]["splits"]["test"]["episodes"] == 5
    with pytest.raises(SystemExit, match="config differs"):
        evaluate.main(["--run-dir", f"{runs[0]},{runs[2]}", "--split", "test", "--episodes-per-scene", "1",
                       "--out-root", str(tmp_path / "bad")])
