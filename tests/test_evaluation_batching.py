"""Evaluation numbers belong to the episodes, not to how they are batched or grouped: the same
parameters give the same per-episode metrics at any batch size, in a one-split or a
several-split evaluator, and ``python -m gesjax.evaluate`` over several run dirs of one config
shares one evaluator and writes each run's tables."""

import json

import jax
import numpy as np
import pytest

from gesjax import evaluate
from gesjax.errors import UserError
from gesjax.evaluation import SplitsEvaluator
from gesjax.experiment import TrainConfig, policy_config, resolve_defaults
from gesjax.nn.policy import make_policy

pytestmark = pytest.mark.slow  # compiles evaluators

CFG = resolve_defaults(TrainConfig(room_type="bathroom", method="referencing", resolution=32,
                                   gru_size=16, num_envs=4, num_steps=4, num_minibatches=2))
VARYING = ("path_length", "steps", "collisions", "stops", "final_geodesic")


@pytest.fixture(scope="module")
def setup():
    policy = make_policy(policy_config(CFG))
    params = jax.jit(policy.init)(jax.random.PRNGKey(7))
    both = SplitsEvaluator(CFG, policy, ("val", "test"), episodes_per_scene=2, batch_size=3)
    return policy, params, both, both.episode_metrics(params)


@pytest.mark.slow
def test_untrained_policy_metrics_vary_so_the_comparisons_mean_something(setup):
    *_, metrics = setup
    for split in ("val", "test"):
        assert len(metrics[split]["steps"]) == 10  # 5 bathroom scenes x 2 episodes
        assert np.unique(metrics[split]["path_length"]).size > 3
        assert metrics[split]["stops"].sum() > 0


@pytest.mark.slow
def test_a_split_alone_at_another_batch_size_matches_it_evaluated_with_others(setup):
    policy, params, _, metrics = setup
    test_only = SplitsEvaluator(CFG, policy, ("test",), episodes_per_scene=2, batch_size=4)
    alone = test_only.episode_metrics(params)["test"]
    for name in VARYING + ("success_1", "spl_1", "success"):
        np.testing.assert_allclose(alone[name], metrics["test"][name], rtol=1e-6, err_msg=name)


@pytest.mark.slow
def test_an_evaluator_refuses_a_batch_of_zero(setup):
    policy, *_ = setup
    with pytest.raises(ValueError, match="batch_size >= 1 and episodes, got 0 and 5"):
        SplitsEvaluator(CFG, policy, ("test",), episodes_per_scene=1, batch_size=0)


@pytest.mark.slow
def test_evaluate_cli_takes_several_runs_of_one_config(tmp_path):
    import shutil

    from analysis_runs import trained_referencing
    trained = trained_referencing()  # the tiny run of test_train_end_to_end's flags
    runs = [tmp_path / "s1", tmp_path / "s2", tmp_path / "other", tmp_path / "relabelled"]
    for run, change in zip(runs, ({}, {"seed": 4}, {"gru_size": 64}, {"method": "baseline"})):
        shutil.copytree(trained, run)  # same checkpoint; only the config differs
        config = json.loads((run / "config.json").read_text())
        (run / "config.json").write_text(json.dumps({**config, **change}))
    # The flags of test_train_end_to_end's evaluation: the same compiled evaluator.
    args = ["--split", "val", "--episodes-per-scene", "1", "--batch-size", "5"]
    assert evaluate.main(["--run-dir", f"{runs[0]},{runs[1]}", "--out-root", str(tmp_path / "eval")] + args) == 0
    results = [json.loads((tmp_path / "eval" / r.name / "results.json").read_text()) for r in runs[:2]]
    assert [r["train_seed"] for r in results] == [3, 4]
    assert results[0]["splits"] == results[1]["splits"] and results[0]["splits"]["val"]["episodes"] == 5
    with pytest.raises(UserError, match=r"config differs .*'gru_size': \(32, 64\)"):
        evaluate.main(["--run-dir", f"{runs[0]},{runs[2]}", "--out-root", str(tmp_path / "bad")] + args)
    # Methods may differ (each run is evaluated under its own), but each checkpoint must be
    # its run's: a referencing checkpoint under a baseline config is refused by name.
    with pytest.raises(UserError, match="different config: method: checkpoint 'referencing' vs config.json 'baseline'"):
        evaluate.main(["--run-dir", f"{runs[0]},{runs[3]}", "--out-root", str(tmp_path / "bad")] + args)
