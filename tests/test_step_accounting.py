"""A run performs exactly num_updates PPO updates, also when they do not fill its last chunk,
and every update runs at a learning rate above zero."""

import jax
import numpy as np
import pytest

from cartpole import make_env, make_mlp_policy
from gesjax.ppo import PPOConfig, RunBatch, fit, make_trainer
from gesjax.ppo.batch import split_states

pytestmark = pytest.mark.slow  # compiles tiny trainers

POLICY = make_mlp_policy(4, 2, hidden=(16,), gru_size=16, head_hidden=16)


def _trained(updates: int, per_chunk: int):
    cfg = PPOConfig(num_envs=8, num_steps=16, total_steps=updates * 8 * 16, num_updates_per_chunk=per_chunk,
                    num_minibatches=2, num_epochs=1)
    batch = RunBatch(make_trainer(make_env(cfg.num_envs), POLICY, cfg), [0])
    state, history = fit(batch, batch.init())
    return batch, state, [rows[0] for rows in history]


def test_a_last_short_chunk_stops_at_num_updates():
    batch, state, history = _trained(updates=3, per_chunk=2)
    trainer, ts = batch.trainer, batch.split(state)[0]
    assert trainer.cfg.num_chunks == 2
    assert int(ts.update) == 3 and [m["update"] for m in history] == [2, 3]
    assert [m["env_steps"] for m in history] == [256, 384]
    # Adam stepped once per minibatch of the 3 updates: the schedule ends exactly at 0.
    assert int(ts.opt_state.count) == trainer.cfg.optimizer_steps == 6
    assert history[-1]["charts/learning_rate"] == pytest.approx(0.0, abs=1e-9)
    assert all(np.isfinite(m["losses/loss"]) and m["charts/SPS"] > 0 for m in history)

    # The same three updates as a run of one update per chunk.
    _, state1, _ = _trained(updates=3, per_chunk=1)
    ts1 = split_states(state1)[0]
    assert int(ts1.update) == 3
    for a, b in zip(jax.tree.leaves(jax.device_get(ts.params)), jax.tree.leaves(jax.device_get(ts1.params))):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)


def test_a_chunk_past_the_end_changes_nothing():
    batch, ts, _ = _trained(updates=1, per_chunk=2)
    before = jax.device_get(ts)
    ts, (metrics,) = batch.run_chunk(ts)
    assert metrics["update"] == 1 and metrics["charts/SPS"] == 0.0
    for a, b in zip(jax.tree.leaves(before), jax.tree.leaves(jax.device_get(ts))):
        np.testing.assert_array_equal(a, b)
