"""``gesjax.make``: the gymnax-style face of the env (names, overrides, shapes, spaces)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gesjax
from gesjax.errors import UserError
from gesjax.gym_face import EnvParams
from gesjax.sim import NUM_ACTIONS, STOP


@pytest.mark.parametrize("name", ["kitchen/foo", "garage/referencing", "kitchen"])
def test_unknown_env_names_list_the_valid_ones(name):
    with pytest.raises(UserError, match="kitchen, living_room, bedroom, bathroom, all.*"
                                        "baseline, referencing, intervention"):
        gesjax.make(name)


def test_unknown_and_bad_overrides_are_user_errors():
    with pytest.raises(UserError, match="unknown override.*lr.*expected some of resolution"):
        gesjax.make("kitchen/baseline", lr=0.1)
    with pytest.raises(UserError, match="resolution"):
        gesjax.make("kitchen/baseline", resolution=8)
    with pytest.raises(UserError, match="split"):
        gesjax.make("kitchen/baseline", split="holdout")
    with pytest.raises(UserError, match="max_steps"):
        gesjax.make("kitchen/baseline", max_steps=0)


@pytest.mark.slow
def test_reset_and_step_in_the_gymnax_shape():
    env = gesjax.make("kitchen/referencing", resolution=32, max_steps=3, split="val")
    params = env.default_params
    assert isinstance(params, EnvParams) and int(params.method) == 1
    assert env.num_actions == env.action_space(params).n == NUM_ACTIONS
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    obs, state = jax.jit(jax.vmap(env.reset, in_axes=(0, None)))(keys, params)
    space = env.observation_space(params).spaces
    assert {k: v.shape[1:] for k, v in obs.items()} == {k: s.shape for k, s in space.items()}
    assert float(obs["rgb"].min()) >= 0 and float(obs["rgb"].max()) <= 1
    step = jax.jit(jax.vmap(env.step, in_axes=(0, 0, 0, None)))
    turn = jnp.full((4,), 1, jnp.int32)
    dones = []
    for _ in range(3):
        obs, state, reward, done, info = step(keys, state, turn, params)
        dones.append(np.asarray(done))
        assert reward.shape == (4,) and done.dtype == jnp.bool_
    # Turning never succeeds: each episode is truncated at max_steps and starts afresh.
    assert not np.any(dones[:2]) and np.all(dones[2])
    assert np.all(np.asarray(info["truncated"])) and np.all(np.asarray(info["discount"]) == 1.0)
    assert np.all(np.asarray(state.t) == 0)
    # obs["gesture"] is the gesture the env's spec says is shown, zeros when none is.
    spec = jax.jit(jax.vmap(env.env.observe))(state)["gesture_spec"]
    shown = np.abs(np.asarray(obs["gesture"])).max(axis=(1, 2)) > 0
    assert np.array_equal(shown, np.asarray(spec["visible"]) > 0)
    assert env.action_space().sample(keys[0]).shape == () and STOP < NUM_ACTIONS


def test_flat_observations_match_their_space():
    env = gesjax.make("kitchen/baseline", flat_obs=True, split="val")
    obs, _ = jax.jit(env.reset)(jax.random.PRNGKey(1), env.default_params)
    assert obs.shape == env.observation_space().shape and obs.dtype == jnp.float32
