"""Rollout semantics: hidden reset at episode starts, truncation bootstrap, no bootstrap on termination."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from cartpole import make_mlp_policy, vmap_env
from gesjax.ppo import PPOConfig, RunBatch, make_trainer

EPISODE_LEN = 3
GAMMA = 0.9


def _reset(key):
    kind = jax.random.bernoulli(key).astype(jnp.float32)  # 1: terminates, 0: truncated
    state = (jnp.zeros((), jnp.int32), kind)
    return jnp.stack([0.0, kind]), state


def _step(key, state, action):
    t, kind = state
    t = t + 1
    ended = t >= EPISODE_LEN
    terminated = ended & (kind == 1)
    truncated = ended & (kind == 0)
    final_obs = jnp.stack([t.astype(jnp.float32), kind])
    new_obs, new_state = _reset(key)
    obs = jnp.where(ended, new_obs, final_obs)
    state = jax.tree.map(lambda a, b: jnp.where(ended, a, b), new_state, (t, kind))
    return obs, state, jnp.float32(1.0) + 0.0 * action, terminated, truncated, {"final_obs": final_obs}


@pytest.fixture(scope="module")
def setup():
    cfg = PPOConfig(num_envs=6, num_steps=11, total_steps=660, num_minibatches=2, gamma=GAMMA)
    policy = make_mlp_policy(2, 3, hidden=(8,), gru_size=8, head_hidden=0)
    trainer = make_trainer(vmap_env(_reset, _step, cfg.num_envs), policy, cfg, donate=False)
    ts = trainer.init(jax.random.PRNGKey(0))
    ts, buf = trainer.rollout(ts)
    return policy, ts, buf


def test_resets_and_dones_follow_episode_boundaries(setup):
    _, _, buf = setup
    t_in_episode = np.asarray(buf.obs[..., 0])
    np.testing.assert_array_equal(np.asarray(buf.resets), t_in_episode == 0)
    np.testing.assert_array_equal(np.asarray(buf.dones), t_in_episode == EPISODE_LEN - 1)
    assert np.asarray(buf.resets[0]).all()


def test_values_logp_and_bootstrap_match_a_manual_replay(setup):
    policy, ts, buf = setup
    params = ts.params
    step = jax.jit(policy.apply_step)
    h = buf.hidden0
    kinds = np.asarray(buf.obs[..., 1])
    saw_truncation = saw_termination = False
    for t in range(buf.resets.shape[0]):
        h, logits, value = step(params, h, buf.obs[t], buf.resets[t])
        np.testing.assert_allclose(value, buf.values[t], rtol=1e-6, atol=1e-6)
        logp = jax.nn.log_softmax(logits)[jnp.arange(6), buf.actions[t]]
        np.testing.assert_allclose(logp, buf.logp[t], rtol=1e-6, atol=1e-6)
        final_obs = jnp.stack([jnp.full(6, float(EPISODE_LEN)), buf.obs[t, :, 1]], axis=1)
        _, _, v_final = step(params, h, final_obs, jnp.zeros(6, bool))
        done = np.asarray(buf.dones[t])
        expected = np.where(done & (kinds[t] == 0), 1.0 + GAMMA * np.asarray(v_final), 1.0)
        np.testing.assert_allclose(buf.rewards[t], expected, rtol=1e-6, atol=1e-6)
        saw_truncation |= bool((done & (kinds[t] == 0)).any())
        saw_termination |= bool((done & (kinds[t] == 1)).any())
        # At an episode start the output does not depend on the previous episode.
        starts = np.asarray(buf.resets[t])
        _, _, v_fresh = step(params, jnp.zeros_like(h), buf.obs[t], jnp.zeros(6, bool))
        np.testing.assert_allclose(np.asarray(v_fresh)[starts], np.asarray(buf.values[t])[starts], rtol=1e-6, atol=1e-6)
    assert saw_truncation and saw_termination
    np.testing.assert_allclose(h, ts.runner.hidden, rtol=1e-6, atol=1e-6)
    _, _, v_last = step(params, h, ts.runner.obs, ts.runner.reset)
    np.testing.assert_allclose(v_last, buf.last_value, rtol=1e-6, atol=1e-6)
    # The hidden state carries information across steps within an episode.
    assert float(jnp.abs(h).max()) > 1e-3


def test_env_batch_that_does_not_match_num_envs_is_named():
    cfg = PPOConfig(num_envs=6, num_steps=4, total_steps=24, num_minibatches=2)
    policy = make_mlp_policy(2, 3, hidden=(8,), gru_size=8)
    trainer = make_trainer(vmap_env(_reset, _step, 4), policy, cfg)
    with pytest.raises(ValueError, match=r"shape \(4, 2\).*leading axis of num_envs = 6"):
        trainer.init(jax.random.PRNGKey(0))


@pytest.mark.parametrize("capacity", [1, 3, 6])
def test_gathered_truncation_values_equal_the_full_forward(setup, capacity):
    """V(final_obs) computed on the gathered truncated envs only (capacity 3 or 6: 3 of the 6
    envs truncate together here) or on every env (capacity 1: more truncate than fit) gives
    the same bootstrapped rewards as the reference rollout (capacity 0 -> num_envs // 8 = 1)."""
    _, ts_ref, buf_ref = setup
    cfg = PPOConfig(num_envs=6, num_steps=11, total_steps=660, num_minibatches=2, gamma=GAMMA,
                    final_value_capacity=capacity)
    policy = make_mlp_policy(2, 3, hidden=(8,), gru_size=8, head_hidden=0)
    trainer = make_trainer(vmap_env(_reset, _step, cfg.num_envs), policy, cfg, donate=False)
    _, buf = trainer.rollout(trainer.init(jax.random.PRNGKey(0)))
    kinds = np.asarray(buf.obs[..., 1])
    assert ((np.asarray(buf.dones) & (kinds == 0)).sum(axis=1) == 3).any()  # 3 truncate at once
    np.testing.assert_allclose(buf.rewards, buf_ref.rewards, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(buf.actions, buf_ref.actions)


def test_chunk_episode_statistics_count_every_episode_that_ended():
    """Two updates of 11 steps per chunk, episodes of exactly 3 steps earning 1 per step: each
    env ends 7 episodes in each chunk (steps 3, 6, ..., 21, then 24, ..., 42), all of return 3
    and length 3, and the env's own info["episode"] metrics are averaged over those episodes
    (``kind``: the fraction of the ended episodes that terminated, a count over 42)."""
    num_envs, chunks = 6, 2

    def step(key, state, action):
        obs, new_state, reward, terminated, truncated, info = _step(key, state, action)
        info["episode"] = {"ended_at": state[0].astype(jnp.float32) + 1, "kind": state[1]}
        return obs, new_state, reward, terminated, truncated, info

    cfg = PPOConfig(num_envs=num_envs, num_steps=11, total_steps=num_envs * 11 * 2 * chunks,
                    num_updates_per_chunk=2, num_minibatches=2, gamma=GAMMA)
    policy = make_mlp_policy(2, 3, hidden=(8,), gru_size=8, head_hidden=0)
    trainer = make_trainer(vmap_env(_reset, step, num_envs), policy, cfg, donate=False)
    batch = RunBatch(trainer, [0])
    ts = batch.init()
    for _ in range(chunks):
        ts, (m,) = batch.run_chunk(ts)
        assert m["charts/episodes"] == 7 * num_envs
        assert (m["charts/episodic_return"], m["charts/episodic_length"], m["charts/ended_at"]) == (3.0, 3.0, 3.0)
        # Some of the 42 ended episodes terminated and some were truncated: a mean over them.
        terminated = m["charts/kind"] * 7 * num_envs
        assert 0 < terminated < 7 * num_envs and abs(terminated - round(terminated)) < 1e-4, m["charts/kind"]
