"""examples/external_loop.py trains a linear actor-critic through ``gesjax.make`` and learns."""

import runpy

import numpy as np
import pytest

from gesjax import REPO_ROOT

EXAMPLE = REPO_ROOT / "examples" / "external_loop.py"
UPDATES = 24


@pytest.mark.slow
def test_external_loop_learns_to_stop_less_than_a_random_policy():
    """A random policy stops on 25% of its steps and pays the failed-stop penalty each time;
    the loop must run every update with finite losses and learn to stop and collide less:
    its step reward rises above the random policy's (about -0.0042 a step here; a loop that
    ascends the loss instead collides more and ends near -0.005). The median over updates
    sets aside the rare updates whose mean carries a success's +1."""
    train = runpy.run_path(str(EXAMPLE))["train"]
    history = train("kitchen/baseline", updates=UPDATES, num_envs=8, num_steps=16, lr=0.05, max_steps=30)
    assert {k: np.shape(v) for k, v in history.items()} == {
        "loss": (UPDATES,), "reward": (UPDATES,), "stop_fraction": (UPDATES,)}
    assert np.isfinite(history["loss"]).all()
    assert history["stop_fraction"][0] > 0.2           # zero weights: uniform over 4 actions
    late = slice(UPDATES // 2, None)
    assert history["stop_fraction"][late].mean() < 0.2, history["stop_fraction"]
    assert np.median(history["reward"][late]) > -0.0033, history["reward"]
