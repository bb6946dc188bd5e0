"""A tiny synthetic gesture task: a 100x95 'gesture', regenerated from a compact spec through
expand_obs, tells which of two goals is right. With the gesture (referencing) the agent learns
it; without (baseline, zeros) success stays near chance. Also: the rollout buffer never holds
the 9500-float gesture."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from cartpole import vmap_env
from gesjax.nn import PolicyConfig, make_policy
from gesjax.ppo import PPOConfig, RunBatch, fit, make_trainer
from gesjax.ppo.batch import stack_states

RES = 16
MAX_STEPS = 3
FRAMES, MUSCLES = 100, 95
POLICY_CFG = PolicyConfig(cnn_channels=(4, 8), cnn_kernels=(8, 3), cnn_strides=(4, 2), cnn_pool=2, image_dim=8,
                          target_dim=4, gesture_dim=16, pose_dim=8, gru_size=32)
PPO_CFG = PPOConfig(num_envs=16, num_steps=16, total_steps=30 * 16 * 16, num_updates_per_chunk=10,
                    num_minibatches=2, lr=2e-3, clip_eps=0.2)


def gesture_from_spec(spec):
    """float32[N, 100, 95]: a side-dependent waveform plus a seeded distractor wave (a
    persona's style), zero when not shown. Deterministic given the spec."""
    frames = jnp.arange(FRAMES, dtype=jnp.float32)[None, :, None] / FRAMES
    channels = jnp.arange(MUSCLES, dtype=jnp.float32)[None, None, :]
    wave = jnp.sin(2 * math.pi * frames * (1 + channels % 3) + channels)
    seed = spec["seed"].astype(jnp.float32)[:, None, None]
    style = jnp.sin(2 * math.pi * frames * (1 + seed % 5) + channels * (seed % 7))
    sign = (2.0 * spec["side"].astype(jnp.float32) - 1.0)[:, None, None]
    shown = spec["shown"].astype(jnp.float32)[:, None, None]
    return shown * jnp.clip(0.5 * sign * wave + 0.4 * style, -1.0, 1.0)


def expand_obs(obs):
    n = obs["target"].shape[0]
    return {
        "rgb": jnp.broadcast_to(obs["brightness"][:, None, None, None], (n, RES, RES, 3)),
        "depth": jnp.zeros((n, RES, RES, 1)),
        "target": obs["target"],
        "gesture": gesture_from_spec(obs["gesture_spec"]),
        "human_pose": obs["human_pose"],
        "collision": obs["collision"],
    }


def make_env():
    """Batched env; state["shown"] (1 referencing, 0 baseline) is a per-env setting that
    survives auto-resets, so one compiled trainer runs both methods."""

    def observe(state, key):
        k1, k2, k3 = jax.random.split(key, 3)
        return {
            "brightness": jax.random.uniform(k1),
            "target": jax.random.randint(k2, (), 0, 38),
            "gesture_spec": {"side": state["side"], "seed": state["seed"], "shown": state["shown"]},
            "human_pose": jax.random.normal(k3, (4,)),
            "collision": jnp.float32(0.0),
        }

    def reset(key):
        k_side, k_seed, k_obs = jax.random.split(key, 3)
        state = {"side": jax.random.bernoulli(k_side).astype(jnp.int32),
                 "seed": jax.random.randint(k_seed, (), 0, 1000), "t": jnp.zeros((), jnp.int32),
                 "shown": jnp.float32(1.0)}
        return observe(state, k_obs), state

    def step(key, state, action):
        k_obs, k_reset, k_new_obs = jax.random.split(key, 3)
        chose = (action == 1) | (action == 2)
        success = chose & (action - 1 == state["side"])
        t = state["t"] + 1
        terminated = chose
        truncated = (t >= MAX_STEPS) & ~chose
        # Waiting costs 0.1: with the time-limit bootstrap (time is not observed) a smaller
        # cost makes waiting look almost as good as guessing, and the baseline drifts to it.
        reward = jnp.where(success, 1.0, jnp.where(chose, 0.0, -0.1))
        cont = dict(state, t=t)
        final_obs = observe(cont, k_obs)
        new_state = dict(reset(k_reset)[1], shown=state["shown"])
        new_obs = observe(new_state, k_new_obs)
        done = terminated | truncated
        obs = jax.tree.map(lambda a, b: jnp.where(done, a, b), new_obs, final_obs)
        state = jax.tree.map(lambda a, b: jnp.where(done, a, b), new_state, cont)
        info = {"final_obs": final_obs, "episode": {"success": success.astype(jnp.float32)}}
        return obs, state, reward, terminated, truncated, info

    return vmap_env(reset, step, PPO_CFG.num_envs, expand_obs)


@pytest.fixture(scope="module")
def trainer():
    return make_trainer(make_env(), make_policy(POLICY_CFG), PPO_CFG)


def _as_baseline(ts):
    """Switch every env to the baseline method (no gesture shown)."""
    runner = ts.runner
    env_state = dict(runner.env_state, shown=jnp.zeros_like(runner.env_state["shown"]))
    spec = dict(runner.obs["gesture_spec"], shown=jnp.zeros_like(runner.obs["gesture_spec"]["shown"]))
    return ts._replace(runner=runner._replace(env_state=env_state, obs=dict(runner.obs, gesture_spec=spec)))


def _final_success(trainer, ts):
    _, history = fit(RunBatch(trainer, [0]), stack_states([ts]))
    history = [rows[0] for rows in history]
    return history[-1]["charts/success"], history


@pytest.mark.slow
def test_referencing_agent_beats_baseline_by_20_points(trainer):
    ref_success, ref_hist = _final_success(trainer, trainer.init(jax.random.PRNGKey(0)))
    base_success, base_hist = _final_success(trainer, _as_baseline(trainer.init(jax.random.PRNGKey(0))))
    print("success referencing", [round(h["charts/success"], 3) for h in ref_hist],
          "baseline", [round(h["charts/success"], 3) for h in base_hist])
    assert ref_success >= base_success + 0.20, (ref_success, base_success)
    assert ref_success >= 0.8
    assert 0.3 <= base_success <= 0.7  # chance level: without the gesture the side is unknowable
    assert ref_hist[-1]["charts/episodes"] > 100


def test_rollout_buffer_stores_compact_gesture_spec_only(trainer):
    ts = trainer.init(jax.random.PRNGKey(1))
    _, buf = trainer.rollout(ts)
    t, n = PPO_CFG.num_steps, PPO_CFG.num_envs
    leaves = jax.tree_util.tree_flatten_with_path(buf)[0]
    for path, leaf in leaves:
        per_step = leaf.size / (t * n) if leaf.shape[:2] == (t, n) else leaf.size / n
        assert per_step < 64, (jax.tree_util.keystr(path), leaf.shape)
    total_bytes = sum(leaf.nbytes for _, leaf in leaves)
    assert total_bytes < t * n * FRAMES * MUSCLES * 4 / 50
    # The network still sees the full gesture: expand_obs regenerates it from the spec.
    expanded = expand_obs(jax.tree.map(lambda x: x[0], buf.obs))
    assert expanded["gesture"].shape == (n, FRAMES, MUSCLES)
    sides = np.asarray(buf.obs["gesture_spec"]["side"][0])
    assert 0 < sides.sum() < n
    g = np.asarray(expanded["gesture"])
    assert np.abs(g).max() > 0.5 and not np.allclose(g[sides == 0].mean(0), g[sides == 1].mean(0), atol=0.2)
