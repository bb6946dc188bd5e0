"""Episode inputs (EnvFns.episode: EpisodeInputs.make / show): made once per episode by the learner,
they must give exactly what expand_obs gives every step, in the rollout, the update and a
resumed run."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from cartpole import make_mlp_policy
from gesjax.ppo import EnvFns, EpisodeInputs, PPOConfig, RunBatch, make_trainer, quantize_obs
from gesjax.ppo.batch import split_states
from gesjax.ppo.rollout import expand_sequence

pytestmark = pytest.mark.slow  # compiles trainers both ways

NUM_ENVS, NUM_STEPS = 6, 13
CODE = 3  # width of the per-episode code


def _reset_one(key):
    """obs [t, length, episode id]: episodes last 2 to 5 steps, each with its own id."""
    k_len, k_id = jax.random.split(key)
    length = jax.random.randint(k_len, (), 2, 6)
    ep_id = jax.random.uniform(k_id, (), minval=0.5, maxval=2.0)
    return jnp.stack([0.0, length.astype(jnp.float32), ep_id]), (jnp.zeros((), jnp.int32), length, ep_id)


def _step_one(key, state, action):
    t, length, ep_id = state
    t = t + 1
    ended = t >= length
    final_obs = jnp.stack([t.astype(jnp.float32), length.astype(jnp.float32), ep_id])
    new_obs, new_state = _reset_one(key)
    obs = jnp.where(ended, new_obs, final_obs)
    state = jax.tree.map(lambda a, b: jnp.where(ended, a, b), new_state, (t, length, ep_id))
    reward = jnp.where(action == 1, 1.0, 0.0) * jnp.sin(3.0 * ep_id)
    return obs, state, reward, ended & (length % 2 == 0), ended & (length % 2 == 1), {"final_obs": final_obs}


def episode_code(obs):
    """The costly, episode-constant part: depends on the episode id only."""
    return {"code": jnp.sin(obs[:, 2:3] * jnp.arange(1, CODE + 1))}


def show(obs, inputs):
    """The network input: the step's time and the code, shown on even steps only."""
    visible = (obs[:, :1] % 2 == 0).astype(jnp.float32)
    return jnp.concatenate([obs[:, :1] / 5.0, inputs["code"] * visible], axis=-1)


def env_fns(split: bool) -> EnvFns:
    def reset(key):
        return jax.vmap(_reset_one)(jax.random.split(key, NUM_ENVS))

    def step(key, state, action):
        return jax.vmap(_step_one)(jax.random.split(key, NUM_ENVS), state, action)

    def expand_obs(obs):
        return show(obs, episode_code(obs))

    return EnvFns(reset, step, expand_obs, EpisodeInputs(episode_code, show) if split else None)


def make(split: bool, **cfg):
    # 4 updates: two chunks of two, every update inside the run's num_updates.
    cfg = PPOConfig(num_envs=NUM_ENVS, num_steps=NUM_STEPS, total_steps=NUM_ENVS * NUM_STEPS * 4,
                    num_minibatches=2, num_epochs=2, **{"num_updates_per_chunk": 2, **cfg})
    policy = make_mlp_policy(1 + CODE, 2, hidden=(8,), gru_size=8, head_hidden=0)
    return make_trainer(env_fns(split), policy, cfg, donate=False)


@pytest.fixture(scope="module")
def rollouts():
    split, whole = make(True), make(False)
    ts_s, buf_s = split.rollout(split.init(jax.random.PRNGKey(3)))
    ts_w, buf_w = whole.rollout(whole.init(jax.random.PRNGKey(3)))
    return split, (ts_s, buf_s), (ts_w, buf_w)


def test_runner_keeps_each_env_s_current_episode_inputs(rollouts):
    _, (ts, buf), _ = rollouts
    np.testing.assert_array_equal(ts.runner.episode_inputs["code"],
                                  episode_code(ts.runner.obs)["code"])
    assert not np.asarray(ts.runner.inputs_stale).any()
    # Several episodes start inside the rollout, in every env: the inputs had to be renewed.
    assert (np.asarray(buf.resets[1:]).sum(axis=0) >= 2).all()


def test_rollout_with_episode_inputs_equals_expanding_every_step(rollouts):
    """Same actions, log-probs, values and bootstrapped rewards (truncated envs' final values
    use the finished episode's inputs) as the env expanded whole at every step."""
    _, (_, buf_s), (_, buf_w) = rollouts
    assert np.asarray(buf_w.dones).any() and not np.asarray(buf_w.dones).all()
    np.testing.assert_array_equal(buf_s.actions, buf_w.actions)
    for name in ("logp", "values", "rewards", "last_value"):
        np.testing.assert_allclose(getattr(buf_s, name), getattr(buf_w, name), rtol=1e-6, atol=1e-7, err_msg=name)


def test_expand_sequence_gives_each_step_its_episode_s_inputs(rollouts):
    split, (_, buf), _ = rollouts
    got = expand_sequence(split.env, buf.obs, buf.resets)
    want = jax.vmap(env_fns(False).expand_obs)(buf.obs)
    np.testing.assert_array_equal(got, want)
    # A buffer column with a start at every step (capacity B per group: several trips).
    obs = jnp.stack([jnp.stack([jnp.zeros(5), jnp.full(5, 3.0), 0.5 + 0.1 * jnp.arange(5) + 0.01 * t], -1)
                     for t in range(7)])
    resets = jnp.ones((7, 5), bool)
    got = expand_sequence(split.env, obs, resets)
    np.testing.assert_array_equal(got, jax.vmap(show)(obs, jax.vmap(episode_code)(obs)))


def assert_same_training(one, other):
    """Two chunks of updates (rollout, minibatch epochs) of two trainers from the same key end
    with the same parameters and loss."""
    results = []
    for trainer in (one, other):
        batch = RunBatch(trainer, [5])
        ts = batch.init()
        for _ in range(2):
            ts, (metrics,) = batch.run_chunk(ts)
        results.append((split_states(ts)[0].params, metrics))
    (p_a, m_a), (p_b, m_b) = results
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=2e-5, atol=1e-6), p_a, p_b)
    assert m_a["losses/loss"] == pytest.approx(m_b["losses/loss"], rel=1e-4, abs=1e-6)


def test_training_with_episode_inputs_matches_expanding_every_step():
    assert_same_training(make(True), make(False))


def test_checkpoint_leaves_the_inputs_out_and_load_remakes_them(tmp_path):
    batch = RunBatch(make(True), [7])
    ts, _ = batch.run_chunk(batch.init())
    path = str(tmp_path / "ckpt.npz")
    batch.save([path], ts)
    assert not [k for k in np.load(path).files if "episode_inputs" in k]
    loaded = batch.load([path])
    assert np.asarray(loaded.runner.inputs_stale).all()   # remade from the observations next step
    (_, (m_a,)), (_, (m_b,)) = batch.run_chunk(ts), batch.run_chunk(loaded)
    timing = {"charts/SPS"}
    assert {k: v for k, v in m_a.items() if k not in timing} == {k: v for k, v in m_b.items() if k not in timing}


def test_quantize_obs_passes_the_split_on_with_fields_decoded():
    def reset(key):
        return {"rgb": jnp.full((2, 1), 0.5), "ep": jnp.array([1.0, 2.0])}, ()

    def code(obs):
        return obs["rgb"] * obs["ep"][:, None]

    env = quantize_obs(EnvFns(reset, None, lambda o: code(o), EpisodeInputs(code, lambda o, i: i + 1.0)),
                       {"rgb": jnp.uint8})
    obs, _ = env.reset(None)
    assert obs["rgb"].dtype == jnp.uint8
    np.testing.assert_allclose(env.inputs_of(obs), [[128 / 255], [256 / 255]], rtol=1e-6)
    np.testing.assert_allclose(env.expand(obs, env.inputs_of(obs)), [[1 + 128 / 255], [1 + 256 / 255]], rtol=1e-6)
    plain = quantize_obs(EnvFns(reset, None, code), {"rgb": jnp.uint8})
    assert plain.episode is None and plain.inputs_of(obs) == ()
