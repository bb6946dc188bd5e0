"""CartPole-v1 in JAX with gym's dynamics, and a small MLP policy, for the learner's tests.

Euler integration (tau 0.02), force +-10 N, termination when |x| > 2.4 or |theta| > 12 deg,
reward 1 on every step (the terminating one included), truncation at 500 steps, start state
uniform in [-0.05, 0.05]^4. Auto-reset: on an episode end the returned obs/state are a fresh
episode's and info["final_obs"] is the finished episode's last observation.
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gesjax.nn.layers import dense, dense_init
from gesjax.nn.precision import compute_dtype
from gesjax.nn.recurrent import RecurrentPolicy
from gesjax.ppo.env import EnvFns, identity

GRAVITY, MASS_CART, MASS_POLE, HALF_LENGTH, FORCE, TAU = 9.8, 1.0, 0.1, 0.5, 10.0, 0.02
TOTAL_MASS = MASS_CART + MASS_POLE
POLE_MASS_LENGTH = MASS_POLE * HALF_LENGTH
THETA_LIMIT = 12 * 2 * math.pi / 360
X_LIMIT = 2.4
MAX_STEPS = 500


class CartPoleState(NamedTuple):
    physics: jax.Array   # float32[4]: x, x_dot, theta, theta_dot
    t: jax.Array         # int32 steps taken in this episode


def dynamics(physics: jax.Array, action: jax.Array) -> jax.Array:
    """One gym CartPole Euler step."""
    x, x_dot, theta, theta_dot = physics
    force = jnp.where(action == 1, FORCE, -FORCE)
    cos, sin = jnp.cos(theta), jnp.sin(theta)
    temp = (force + POLE_MASS_LENGTH * theta_dot ** 2 * sin) / TOTAL_MASS
    theta_acc = (GRAVITY * sin - cos * temp) / (HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * cos ** 2 / TOTAL_MASS))
    x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos / TOTAL_MASS
    return jnp.stack([x + TAU * x_dot, x_dot + TAU * x_acc, theta + TAU * theta_dot, theta_dot + TAU * theta_acc])


def reset(key):
    physics = jax.random.uniform(key, (4,), jnp.float32, -0.05, 0.05)
    return physics, CartPoleState(physics, jnp.zeros((), jnp.int32))


def step(key, state: CartPoleState, action):
    """Actions: 0 push left, 1 push right (any other value pushes left, as gym's `action == 1` test)."""
    physics = dynamics(state.physics, action)
    t = state.t + 1
    x, theta = physics[0], physics[2]
    terminated = (jnp.abs(x) > X_LIMIT) | (jnp.abs(theta) > THETA_LIMIT)
    truncated = (t >= MAX_STEPS) & ~terminated
    done = terminated | truncated
    new_obs, new_state = reset(key)
    state = jax.tree.map(lambda a, b: jnp.where(done, a, b), new_state, CartPoleState(physics, t))
    obs = jnp.where(done, new_obs, physics)
    return obs, state, jnp.float32(1.0), terminated, truncated, {"final_obs": physics}


def make_env(num_envs: int):
    """Batched CartPole-v1 EnvFns with num_envs copies."""
    return vmap_env(reset, step, num_envs)


def vmap_env(reset_one, step_one, num_envs: int, expand_obs=identity) -> EnvFns:
    """Batch single-env functions reset_one(key) / step_one(key, state, action) over num_envs,
    splitting each key into one key per env."""
    batched_reset, batched_step = jax.vmap(reset_one), jax.vmap(step_one)

    def reset(key):
        return batched_reset(jax.random.split(key, num_envs))

    def step(key, state, action):
        return batched_step(jax.random.split(key, num_envs), state, action)

    return EnvFns(reset, step, expand_obs)


def make_mlp_policy(obs_dim: int, num_actions: int, hidden: tuple[int, ...] = (64,),
                    gru_size: int = 64, head_hidden: int = 64, dtype: str = "float32") -> RecurrentPolicy:
    """MLP (tanh) encoder of a float[N, obs_dim] observation, then GRU and heads
    (each with a ReLU layer of head_hidden units when > 0)."""
    dt = compute_dtype(dtype)
    sizes = (obs_dim,) + tuple(hidden)

    def init_encoder(key):
        keys = jax.random.split(key, len(hidden))
        return [dense_init(k, i, o) for k, i, o in zip(keys, sizes[:-1], sizes[1:])]

    def encode(params, obs):
        x = jnp.asarray(obs, jnp.float32)
        for layer in params:
            x = jnp.tanh(dense(layer, x, dt))
        return x

    return RecurrentPolicy(init_encoder, encode, sizes[-1], gru_size, num_actions, dt, head_hidden)
