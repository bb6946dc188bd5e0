"""The PPO objective against numpy formulas, and config validation."""

import numpy as np
import pytest

from gesjax.ppo import PPOConfig, ppo_loss


def _np_log_softmax(x):
    x = x - x.max(-1, keepdims=True)
    return x - np.log(np.exp(x).sum(-1, keepdims=True))


@pytest.mark.parametrize("clip_value", [True, False])
def test_ppo_loss_matches_numpy(clip_value):
    rng = np.random.default_rng(0)
    cfg = PPOConfig(clip_eps=0.1, clip_value_loss=clip_value, vf_coef=0.5, ent_coef=0.01)
    shape = (7, 3)
    logits = rng.normal(size=shape + (4,)).astype(np.float32)
    actions = rng.integers(0, 4, size=shape)
    logp_all = _np_log_softmax(logits.astype(np.float64))
    logp = np.take_along_axis(logp_all, actions[..., None], -1)[..., 0]
    old_logp = logp + rng.normal(0, 0.2, size=shape)
    values = rng.normal(size=shape)
    old_values = values + rng.normal(0, 0.2, size=shape)
    adv = rng.normal(1.0, 2.0, size=shape)
    ret = rng.normal(size=shape)

    total, m = ppo_loss(logits, values.astype(np.float32), actions, old_logp.astype(np.float32),
                        old_values.astype(np.float32), adv.astype(np.float32), ret.astype(np.float32), cfg)

    ratio = np.exp(logp - old_logp)
    a = (adv - adv.mean()) / (adv.std() + 1e-8)
    pg = -np.minimum(ratio * a, np.clip(ratio, 0.9, 1.1) * a).mean()
    v_err = (values - ret) ** 2
    if clip_value:
        v_err = np.maximum(v_err, (old_values + np.clip(values - old_values, -0.1, 0.1) - ret) ** 2)
    v_loss = 0.5 * v_err.mean()
    ent = -(np.exp(logp_all) * logp_all).sum(-1).mean()
    np.testing.assert_allclose(float(m["pg_loss"]), pg, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(float(m["v_loss"]), v_loss, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(float(m["entropy"]), ent, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(float(total), pg + 0.5 * v_loss - 0.01 * ent, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(float(m["approx_kl"]), ((ratio - 1) - np.log(ratio)).mean(), rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(float(m["clipfrac"]), (np.abs(ratio - 1) > 0.1).mean(), atol=1e-6)
    assert 0 < float(m["clipfrac"]) < 1


def test_defaults_are_the_original_config_and_bad_values_are_named():
    cfg = PPOConfig()
    assert (cfg.num_steps, cfg.num_epochs, cfg.gamma, cfg.gae_lambda, cfg.lr, cfg.clip_eps, cfg.vf_coef,
            cfg.ent_coef, cfg.max_grad_norm, cfg.anneal_lr) == (128, 4, 0.99, 0.95, 3e-4, 0.1, 0.5, 0.01, 0.5, True)
    assert cfg.optimizer_steps == (10_000_000 // (16 * 128)) * 4 * 4
    with pytest.raises(ValueError, match="num_envs .* divisible by num_minibatches"):
        PPOConfig(num_envs=10, num_minibatches=4)
    with pytest.raises(ValueError, match="num_steps must be positive"):
        PPOConfig(num_steps=0)
    with pytest.raises(ValueError, match="gamma"):
        PPOConfig(gamma=1.5)


def test_quantize_obs_stores_integers_and_restores_floats():
    import jax
    import jax.numpy as jnp

    from gesjax.ppo import EnvFns, quantize_obs

    def reset(key):
        rgb = jax.random.uniform(key, (2, 4, 4, 3))
        return {"rgb": rgb, "depth": rgb[..., :1], "target": jnp.array([3, 5])}, rgb

    def step(key, state, action):
        obs, _ = reset(key)
        return obs, state, jnp.zeros(2), jnp.zeros(2, bool), jnp.ones(2, bool), {"final_obs": obs}

    env = quantize_obs(EnvFns(reset, step, lambda o: dict(o, seen=jnp.ones(2))), {"rgb": jnp.uint8, "depth": jnp.uint16})
    obs, state = env.reset(jax.random.PRNGKey(0))
    assert obs["rgb"].dtype == jnp.uint8 and obs["depth"].dtype == jnp.uint16 and obs["target"].dtype == jnp.int32
    _, _, _, _, _, info = env.step(jax.random.PRNGKey(1), state, jnp.zeros(2, jnp.int32))
    assert info["final_obs"]["rgb"].dtype == jnp.uint8
    net = env.expand_obs(obs)
    assert net["rgb"].dtype == jnp.float32 and "seen" in net
    np.testing.assert_allclose(net["rgb"], state, atol=0.5 / 255 + 1e-7)
    np.testing.assert_allclose(net["depth"], state[..., :1], atol=0.5 / 65535 + 1e-7)
    with pytest.raises(ValueError, match="'rgb' needs an unsigned integer dtype"):
        quantize_obs(env, {"rgb": jnp.float16})
