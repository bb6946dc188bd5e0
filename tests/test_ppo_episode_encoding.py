"""Episode inputs encoded once (EpisodeInputs.choice + the policy's encoding hooks): the update's
network sees, and differentiates, exactly what it would encoding the shown input every step."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.nn.layers import dense, dense_init
from gesjax.nn.recurrent import RecurrentPolicy
from gesjax.ppo import EnvFns, EpisodeInputs, PPOConfig, make_trainer
from gesjax.ppo.rollout import encoded_sequence, encodes_per_episode, expand_sequence
from test_ppo_episode_inputs import NUM_ENVS, NUM_STEPS, _reset_one, _step_one, assert_same_training

pytestmark = pytest.mark.slow  # compiles trainers both ways

CODE, WIDTH = 3, 5


def episode_codes(obs):
    """Two alternatives per episode (as pointing and rejective gestures), from its id."""
    ep = obs[:, 2:3] * jnp.arange(1, CODE + 1)
    return {"code": jnp.stack([jnp.sin(ep), jnp.cos(ep)], axis=1)}          # [M, 2, CODE]


def choice_of(obs):
    """-1 (none shown), 0 or 1 by the step's time in its episode."""
    return (obs[:, 0].astype(jnp.int32) % 3) - 1


def show(obs, inputs):
    choice = choice_of(obs)
    picked = inputs["code"][jnp.arange(obs.shape[0]), jnp.maximum(choice, 0)]
    return {"time": obs[:, :1] / 5.0, "code": jnp.where(choice[:, None] >= 0, picked, 0.0)}


def encode_code(params, x):
    return jnp.tanh(dense(params["code"], x))      # tanh(b) for an absent (zero) code


def encode_input(params, name, x):
    assert name == "code"
    return encode_code(params, x)


def env_fns(choice: bool = True, num_envs: int = NUM_ENVS, encode: bool = True) -> EnvFns:
    def reset(key):
        return jax.vmap(_reset_one)(jax.random.split(key, num_envs))

    def step(key, state, action):
        return jax.vmap(_step_one)(jax.random.split(key, num_envs), state, action)

    episode = EpisodeInputs(episode_codes, show, choice_of if choice else None,
                            encoder=lambda params: params["encoder"], encode=encode_input if encode else None)
    return EnvFns(reset, step, lambda obs: show(obs, episode_codes(obs)), episode)


def policy() -> RecurrentPolicy:
    def encode(params, obs):
        code = obs["encoded"]["code"] if "code" in obs.get("encoded", {}) else encode_code(params, obs["code"])
        return jnp.concatenate([obs["time"], code], axis=-1)

    return RecurrentPolicy(lambda key: {"code": dense_init(key, CODE, WIDTH)}, encode, 1 + WIDTH,
                           gru_size=8, num_actions=2)


def make(encode_per_episode: bool):
    cfg = PPOConfig(num_envs=NUM_ENVS, num_steps=NUM_STEPS, total_steps=NUM_ENVS * NUM_STEPS * 4,
                    num_minibatches=2, num_epochs=2, encode_per_episode=encode_per_episode)
    return make_trainer(env_fns(), policy(), cfg, donate=False)


@pytest.fixture(scope="module")
def rollout():
    trainer = make(True)
    ts, buf = trainer.rollout(trainer.init(jax.random.PRNGKey(3)))
    return trainer, ts.params, buf


def _heads(trainer, params, buf, encoded: bool):
    net = trainer.policy
    if encoded:
        obs = encoded_sequence(trainer.env, params, buf.obs, buf.resets)
    else:
        obs = expand_sequence(trainer.env, buf.obs, buf.resets)
    _, logits, values = net.apply_sequence(params, buf.hidden0, obs, buf.resets)
    return logits, values


def _assert_same_heads_and_gradients(trainer, params, buf):
    weights = jax.random.normal(jax.random.PRNGKey(1), buf.resets.shape + (3,))

    def loss(p, encoded):
        logits, values = _heads(trainer, p, buf, encoded)
        return jnp.sum(logits * weights[..., :2]) + jnp.sum(values * weights[..., 2])

    for a, b in zip(_heads(trainer, params, buf, True), _heads(trainer, params, buf, False)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    got, want = (jax.jit(jax.grad(loss), static_argnums=1)(params, e) for e in (True, False))
    for (path, g), w in zip(jax.tree_util.tree_flatten_with_path(got)[0], jax.tree.leaves(want)):
        np.testing.assert_allclose(g, w, rtol=1e-5, atol=1e-6, err_msg=jax.tree_util.keystr(path))
    assert np.abs(np.asarray(want["encoder"]["code"]["w"])).max() > 1e-3   # the encoder is trained


def test_encoded_sequence_equals_encoding_every_step(rollout):
    """Same logits and values, and the same gradients for every parameter (the code encoder's
    included), with steps showing either alternative or none, episodes starting inside columns."""
    trainer, params, buf = rollout
    steps = jax.tree.map(lambda x: x[:NUM_STEPS], buf.obs)
    assert set(np.asarray(jax.vmap(choice_of)(steps)).ravel().tolist()) == {-1, 0, 1}
    assert (np.asarray(buf.resets[1:]).sum(axis=0) >= 2).all()
    _assert_same_heads_and_gradients(trainer, params, buf._replace(obs=steps))


def test_a_start_at_every_step_still_encodes_each_step_s_episode(rollout):
    """Every step starts an episode: NUM_STEPS * B encodings, B at a time (many trips)."""
    trainer, params, buf = rollout
    steps = jax.tree.map(lambda x: x[:NUM_STEPS], buf.obs)
    ids = 0.5 + 0.1 * jnp.arange(NUM_STEPS * NUM_ENVS, dtype=jnp.float32).reshape(NUM_STEPS, NUM_ENVS)
    obs = steps.at[..., 2].set(ids)
    _assert_same_heads_and_gradients(trainer, params, buf._replace(obs=obs, resets=jnp.ones_like(buf.resets)))


def test_training_with_per_episode_encoding_matches_encoding_every_step():
    assert_same_training(make(True), make(False))


def test_it_applies_only_with_both_hooks():
    assert encodes_per_episode(env_fns())
    assert not encodes_per_episode(env_fns(choice=False))
    assert not encodes_per_episode(env_fns(encode=False))
