"""benchmarks/time_to_quality.py without training: every built-in configuration is a valid
GPU run of gesjax.train with validation evaluations about every --eval-every-steps, a custom
one parses, and the seconds to each target are read from the train command's rows."""

import sys

import pytest

from gesjax import REPO_ROOT
from gesjax.errors import UserError

sys.path.insert(0, str(REPO_ROOT / "benchmarks"))
import time_to_quality as ttq  # noqa: E402


@pytest.mark.parametrize("name", sorted(ttq.CONFIGS))
def test_built_in_configurations_are_valid_gpu_runs(name):
    argv, cfg = ttq.training_argv(ttq.parse_config(name), ["--total-steps", "10000000"], "gpu", 1_048_576)
    chunk = cfg.num_envs * cfg.num_steps * cfg.updates_per_chunk
    assert cfg.eval_every * chunk == pytest.approx(1_048_576, rel=0.5) or cfg.eval_every == 1
    assert (cfg.room_type, cfg.method, cfg.eval_episodes_per_scene, cfg.resolution) == ("kitchen", "referencing", 50, 64)
    assert ttq.learner_summary(cfg)["updates"] >= 19


def test_a_custom_configuration_overrides_the_common_flags():
    config = ttq.parse_config("mine: --num-envs 2048 --eval-episodes-per-scene 10 --eval-every 3")
    argv, cfg = ttq.training_argv(config, ["--num-envs", "512"], "gpu", 1)
    assert (config.name, cfg.num_envs, cfg.eval_episodes_per_scene, cfg.eval_every) == ("mine", 2048, 10, 3)
    assert ttq.training_argv(ttq.parse_config("eq: --eval-every=5"), [], "gpu", 1)[1].eval_every == 5
    with pytest.raises(UserError, match="name takes letters"):
        ttq.parse_config("two words: --num-envs 8")


def rows():
    """A train command's metrics rows: chunks, and evaluations reaching 20% then 40%."""
    out = []
    for i, (sr, wall) in enumerate([(10.0, 30.0), (20.0, 40.0), (40.0, 50.0)]):
        out.append({"step": 100 * (i + 1), "losses/loss": 0.1, "charts/SPS": 1000.0 + i, "time/compile_s": 12.0,
                    "time/train_start_s": 20.5, "time/wall_s": wall - 1})
        out.append({"step": 100 * (i + 1), "eval/val_SR@1": sr, "eval/val_SPL@1": sr / 2, "time/eval_s": 2.0,
                    "time/eval_compile_s": 5.0, "time/wall_s": wall})
    return out


def test_seconds_to_each_target_are_the_first_evaluation_reaching_it():
    s = ttq.summarise(rows(), [0.15, 0.4, 0.9])
    assert s["reached"]["0.15"] == {"wall_s": 40.0, "step": 200, "eval_s": 4.0, "train_s": 36.0}
    assert s["reached"]["0.4"]["wall_s"] == 50.0 and s["reached"]["0.4"]["step"] == 300
    assert s["reached"]["0.9"] is None
    assert (s["compile_s"], s["eval_compile_s"], s["steps_per_s"], s["final_sr1"], s["eval_every_steps"]) == \
        (12.0, 5.0, 1001.0, 40.0, 100)
    result = {"device": "cpu", "room_type": "kitchen", "method": "referencing", "targets": [0.15, 0.4],
              "max_seconds": 60, "common_flags": ttq.BASE_FLAGS, "compilation_cache": "empty", "rows": [{
                  "name": "x", "flags": [], "stopped": "target", **s, "warm": {"train_start_s": 4.25},
                  "learner": {"num_envs": 4, "num_steps": 8, "num_minibatches": 2, "num_epochs": 4, "peak_lr": 3e-4}}]}
    table = ttq.to_markdown(result)
    assert "| `x` | 4 x 8 / 2, 4 | 0.0003 | 12 (5) | 29 | 20.5 (4.2) | 40 (36) | 200 | 50 (44) | 300 | 40.0 |" in table
