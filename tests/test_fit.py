"""``fit``: the one host loop. Its progress callback sees every chunk's step and metrics, its
evaluation callback every ``eval_every`` chunks but after the last, and checkpoints follow the
evaluation periods; a tracker attaches in one line."""

import jax
import pytest

from cartpole import make_env, make_mlp_policy
from gesjax.ppo import PPOConfig, RunBatch, fit, make_trainer

CFG = PPOConfig(num_envs=4, num_steps=8, total_steps=7 * 4 * 8, num_updates_per_chunk=1, num_minibatches=2,
                num_epochs=1)


@pytest.fixture(scope="module")
def batch():
    trainer = make_trainer(make_env(CFG.num_envs), make_mlp_policy(4, 2, hidden=(8,), gru_size=8, head_hidden=0),
                           CFG)
    return RunBatch(trainer, [0])


class Tracker:
    """The shape of ``gesjax.tracking``'s trackers: ``log(step, metrics)``."""

    def __init__(self):
        self.logged = []

    def log(self, step, metrics):
        self.logged.append((step, metrics["losses/loss"]))


def test_callbacks_and_checkpoints_follow_the_evaluation_periods(batch, monkeypatch):
    saved, evaluated = [], []
    monkeypatch.setattr(RunBatch, "save", lambda self, paths, state: saved.append(self.done_updates(state)))
    tracker = Tracker()
    state, history = fit(batch, batch.init(), checkpoint_paths=["unused.npz"], checkpoint_every=2,
                         on_chunk=lambda step, rows: tracker.log(step, rows[0]), eval_every=3,
                         on_eval=lambda step, states: evaluated.append((step, int(states[0].update))))
    assert len(history) == CFG.num_chunks == 7 and batch.done_updates(state) == 7
    assert [s for s, _ in tracker.logged] == [u * CFG.steps_per_update for u in range(1, 8)]
    assert [loss for _, loss in tracker.logged] == [rows[0]["losses/loss"] for rows in history]
    # Periods of 3 chunks (1-3, 4-6, 7): every 2nd chunk of a period, each period's end, the end.
    assert saved == [2, 3, 5, 6, 7]
    assert evaluated == [(3 * CFG.steps_per_update, 3), (6 * CFG.steps_per_update, 6)]


def test_a_part_of_the_run_and_no_callbacks(batch):
    state, history = fit(batch, batch.init(), num_chunks=2)
    assert len(history) == 2 and batch.done_updates(state) == 2
    assert jax.tree.leaves(state)[0].shape[0] == 1   # a plain run is a batch of one
