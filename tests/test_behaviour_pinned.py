"""Behaviour pinned across refactors: a fixed-seed tiny CPU training run's losses and
parameters, and the evaluation of a committed checkpoint, against values recorded from the
code as it stood before the restructuring of the env core, the runs package and the learner
loop. A change that is meant to alter them updates the pinned values and says why."""

import numpy as np
import pytest

from analysis_runs import trained_referencing
from gesjax import evaluate
from gesjax.runs import MetricsLog

pytestmark = pytest.mark.slow  # a tiny training run (shared) and a 20-episode evaluation

# tests/test_train_end_to_end.py's TINY run (kitchen, referencing, 4 envs x 16 steps, two updates).
# The values of planar physics whose step is the feasible displacement nearest to its increment
# (sim.planar.solve_step): against the iterated projection before it, an agent stopped in a
# corner or touching a wall ends up to 1 mm elsewhere, which moves the losses in the 6th digit.
PINNED_LOSSES = [  # (policy_loss, value_loss, entropy) after each of the two chunks
    (-0.0009112050756812096, 0.1794978678226471, 1.3862786293029785),
    (-0.0003709492739289999, 0.010058058425784111, 1.3862496614456177),
]
PINNED_PARAMS = {"leaves": 33, "l2": 76.83848077630189, "projection": 19.002620143391905}


def params_fingerprint(path) -> dict:
    """The number of parameter leaves, their joint L2 norm, and a projection of every value
    onto a fixed pseudo-random direction (sensitive to any change of any weight)."""
    with np.load(path) as z:
        names = sorted(k for k in z.files if k.startswith(".params"))
        leaves = [np.asarray(z[k], np.float64).ravel() for k in names]
    values = np.concatenate(leaves)
    direction = np.cos(np.arange(values.size, dtype=np.float64) * 0.7071)
    return {"leaves": len(names), "l2": float(np.linalg.norm(values)),
            "projection": float(values @ direction)}


def test_tiny_training_run_keeps_its_losses_and_parameters():
    run = trained_referencing()
    rows = MetricsLog(run).rows()
    got = [(r["losses/policy_loss"], r["losses/value_loss"], r["losses/entropy"]) for r in rows]
    np.testing.assert_allclose(got, PINNED_LOSSES, rtol=2e-3, atol=2e-6)
    fp = params_fingerprint(run / "checkpoints" / "latest.npz")
    assert fp["leaves"] == PINNED_PARAMS["leaves"]
    np.testing.assert_allclose([fp["l2"], fp["projection"]],
                               [PINNED_PARAMS["l2"], PINNED_PARAMS["projection"]], rtol=1e-5)


# checkpoints/kitchen/referencing on 4 val episodes of each of the 5 val scenes.
PINNED_STEPS = [25, 22, 12, 66, 17, 29, 14, 61, 21, 23, 18, 32, 28, 29, 22, 26, 25, 66, 24, 18]
PINNED_STOPS = [4, 2, 1, 10, 1, 2, 1, 13, 1, 2, 1, 1, 1, 1, 1, 1, 1, 9, 2, 1]
PINNED_SUCCESS_AT_1 = "00101010101111111001"
PINNED_TABLE_ROW = "| Kitchen | 60.0 | 49.3 | 80.0 | 65.2 | 80.0 | 65.2 | 100.0 | 78.3 |"


def test_committed_checkpoint_evaluates_to_the_same_episodes(tmp_path):
    out = tmp_path / "eval"
    assert evaluate.main(["--run-dir", "checkpoints/kitchen/referencing", "--out", str(out),
                          "--split", "val", "--episodes-per-scene", "4",
                          "--batch-size", "20"]) == 0
    with np.load(out / "episodes.npz") as z:
        assert z["steps"].tolist() == PINNED_STEPS
        assert z["stops"].tolist() == PINNED_STOPS
        assert "".join(str(int(v)) for v in z["success"][:, 0]) == PINNED_SUCCESS_AT_1
    assert PINNED_TABLE_ROW in (out / "table2.md").read_text().splitlines()
    assert "| Kitchen | 60.0 | 49.3 |" in (out / "table1.md").read_text().splitlines()
