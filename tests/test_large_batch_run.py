"""`python -m gesjax.train` with the large-batch learner settings the GPU sweeps use, scaled
down to the CPU (more envs than steps, the learning rate scaled by the square root of the
minibatch, a warm-up then a cosine, value normalisation): it trains, a run stopped halfway
and resumed equals the uninterrupted one bit for bit, and its validation rows carry the
seconds since the command started."""

import json

import numpy as np
import pytest

from gesjax import train
from gesjax.runs import MetricsLog
from test_behaviour_pinned import params_fingerprint
from test_train_end_to_end import TIMING

pytestmark = pytest.mark.slow  # trains tiny runs

CHUNKS = 4
LARGE = ["--room-type", "kitchen", "--method", "referencing", "--num-envs", "16", "--num-steps", "4",
         "--num-minibatches", "2", "--updates-per-chunk", "1", "--total-steps", str(16 * 4 * CHUNKS),
         "--resolution", "32", "--gru-size", "32", "--image-encoder", "rgbd", "--checkpoint-every", "1",
         "--lr-scaling", "sqrt", "--lr-schedule", "cosine", "--lr-warmup", "1", "--norm-values",
         "--eval-episodes-per-scene", "0", "--seed", "5"]


def without_timing(rows):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def test_large_batch_settings_train_and_resume_exactly(tmp_path):
    """Four chunks straight against two, a stop and two resumed. The straight run also
    evaluates after its second chunk (a validation row between the chunks' rows) and at its
    end; the split one never evaluates (evaluations change nothing of the training)."""
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert train.main(LARGE + ["--run-dir", str(straight), "--eval-every", "2", "--eval-episodes-per-scene", "1"]) == 0
    assert train.main(LARGE + ["--run-dir", str(split), "--max-chunks", str(CHUNKS // 2)]) == 0
    assert [r["step"] for r in MetricsLog(split).rows()] == [64, 128]
    assert train.main(["--resume", str(split)]) == 0

    rows = [r for r in MetricsLog(straight).rows() if "losses/loss" in r]
    assert without_timing(MetricsLog(split).rows()) == without_timing(rows)
    assert [r["step"] for r in rows] == [64 * (i + 1) for i in range(CHUNKS)]
    assert all(np.isfinite(r["losses/value_loss"]) and r["charts/return_std"] > 0 for r in rows)
    # the warm-up's one update (4 epochs x 2 minibatches) up to the peak (16 x 4 / 2 = 32 env
    # steps a minibatch: 3e-4 x sqrt(32 / 32768)), then a cosine to 0 at the end of the run
    peak = 3e-4 * (32 / 32768) ** 0.5
    lr = [r["charts/learning_rate"] for r in rows]
    assert lr[0] == pytest.approx(peak, rel=1e-5) and lr[-1] == pytest.approx(0.0, abs=1e-12)
    assert lr[1] == pytest.approx(peak * 0.5 * (1 + np.cos(np.pi / 3)), rel=1e-4)
    assert all(r["time/wall_s"] > r["time/train_start_s"] > r["time/compile_s"] for r in rows)
    assert params_fingerprint(split / "checkpoints" / "latest.npz") == \
        params_fingerprint(straight / "checkpoints" / "latest.npz")
    config = json.loads((split / "config.json").read_text())
    assert (config["lr_scaling"], config["lr_schedule"], config["norm_values"]) == ("sqrt", "cosine", True)

    evals = [r for r in MetricsLog(straight).rows() if "eval/val_SR@1" in r]
    assert len(evals) == 1 and evals[0]["step"] == 128   # the end's is the final evaluation
    e = evals[0]
    assert 0 <= e["eval/val_SR@1"] <= 100 and e["time/eval_s"] > 0 and e["time/eval_compile_s"] > 0
    assert rows[1]["time/wall_s"] < e["time/wall_s"] < rows[2]["time/wall_s"]
    assert (straight / "eval" / "val.json").is_file()
