"""A gymnax-style face on the Ges-THOR env, for training loops written for gymnax (PureJaxRL's).

```python
env = gesjax.make("kitchen/referencing", resolution=32)
params = env.default_params
obs, state = env.reset(key, params)
obs, state, reward, done, info = env.step(key, state, action, params)
env.num_actions, env.action_space(params).n, env.observation_space(params).shape
```

Both functions are pure and act on one env (``jax.vmap`` them for a batch); ``step`` starts
a fresh episode when one ends, as gymnax's does. The observation is a dict of arrays (the
agent's RGB-D view, the gesture shown this step, the target category, the human's pose,
the collision flag), or one float vector with ``flat_obs=True``. Everything is built as
``python -m gesjax.train`` builds its env (``gesjax.experiment``), in ``_env_of`` alone.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gesjax.errors import UserError
from gesjax.experiment import TrainConfig, env_config, resolve_defaults, validate
from gesjax.gestures import NUM_FRAMES, NUM_MUSCLES
from gesjax.scenes import CATEGORIES, ROOM_TYPES
from gesjax.sim import METHODS, NUM_ACTIONS, EnvState, GesThorEnv

#: ``TrainConfig`` fields that shape the env (the name gives room_type and method).
TRAIN_OVERRIDES = ("resolution", "physics", "gesture_bank", "ray_kernel", "flip", "env_methods", "human")
#: ``EnvConfig`` fields a caller may set directly.
ENV_OVERRIDES = ("split", "max_steps", "persona_split", "scene_names", "physics_substeps",
                 "cull_fraction", "fast_math")
#: Flat observations, in this order (``flat_obs``); ``target`` enters one-hot.
OBS_KEYS = ("rgb", "depth", "gesture", "human_pose", "collision", "target")


class EnvParams(NamedTuple):
    """What ``reset`` and ``step`` take besides keys and states: the gesture condition of the
    episodes ``reset`` starts (a method id among the env's carried methods, may be traced)."""

    method: jax.Array


class Discrete(NamedTuple):
    """gymnax's ``spaces.Discrete``: actions 0 .. n-1."""

    n: int
    shape: tuple = ()
    dtype: jnp.dtype = jnp.int32

    def sample(self, key) -> jax.Array:
        return jax.random.randint(key, self.shape, 0, self.n, self.dtype)


class Box(NamedTuple):
    """gymnax's ``spaces.Box``: arrays of ``shape`` with values in [low, high]."""

    low: float
    high: float
    shape: tuple
    dtype: jnp.dtype = jnp.float32

    def sample(self, key) -> jax.Array:
        if jnp.issubdtype(self.dtype, jnp.integer):
            return jax.random.randint(key, self.shape, int(self.low), int(self.high) + 1, self.dtype)
        return jax.random.uniform(key, self.shape, self.dtype, self.low, self.high)


class SpaceDict(NamedTuple):
    """gymnax's ``spaces.Dict``: one space per observation key."""

    spaces: dict

    def sample(self, key) -> dict:
        keys = jax.random.split(key, len(self.spaces))
        return {k: s.sample(kk) for (k, s), kk in zip(self.spaces.items(), keys)}


def _env_of(room_type: str, method: str, overrides: dict) -> GesThorEnv:
    """The one-env GesThorEnv of ``gesjax.train``'s config with ``overrides`` applied."""
    train = {k: overrides[k] for k in TRAIN_OVERRIDES if k in overrides}
    cfg = resolve_defaults(TrainConfig(room_type=room_type, method=method, **train))
    validate(cfg)
    env_fields = {k: overrides[k] for k in ENV_OVERRIDES if k in overrides}
    try:  # EnvConfig validates its fields on construction
        built = env_config(cfg, split=env_fields.pop("split", "train"), num_envs=1, flip=cfg.flip)
        built = dataclasses.replace(built, **env_fields)
    except (TypeError, ValueError) as e:
        raise UserError(f"gesjax.make: {e}") from None
    return GesThorEnv(built)


class GymnaxEnv:
    """One Ges-THOR env as gymnax presents one: pure ``reset`` and ``step`` with a params
    pytree, ``default_params``, ``num_actions`` and the spaces."""

    def __init__(self, env: GesThorEnv, flat_obs: bool = False):
        self.env = env
        self.flat_obs = flat_obs
        self.name = f"{env.cfg.room_type}/{env.cfg.method}"
        self.max_steps_in_episode = env.cfg.max_steps

    @property
    def default_params(self) -> EnvParams:
        return EnvParams(method=jnp.asarray(self.env.method_id, jnp.int32))

    @property
    def num_actions(self) -> int:
        return NUM_ACTIONS

    def action_space(self, params: EnvParams | None = None) -> Discrete:
        return Discrete(NUM_ACTIONS)

    def observation_space(self, params: EnvParams | None = None):
        r = self.env.cfg.resolution
        spaces = {"rgb": Box(0.0, 1.0, (r, r, 3)), "depth": Box(0.0, 1.0, (r, r, 1)),
                  "gesture": Box(-1.0, 1.0, (NUM_FRAMES, NUM_MUSCLES)),
                  "human_pose": Box(-jnp.inf, jnp.inf, (4,)), "collision": Box(0.0, 1.0, ()),
                  "target": Box(0, len(CATEGORIES) - 1, (), jnp.int32)}
        if not self.flat_obs:
            return SpaceDict(spaces)
        size = sum(math.prod(spaces[k].shape) for k in OBS_KEYS[:-1])
        return Box(-jnp.inf, jnp.inf, (size + len(CATEGORIES),))

    def _obs(self, obs: dict):
        """The env's observation with its gesture shown (``GesThorEnv.gesture``), its spec
        dropped; flattened with ``flat_obs``."""
        shown = {**{k: v for k, v in obs.items() if k != "gesture_spec"},
                 "gesture": self.env.gesture(obs["gesture_spec"])}
        if not self.flat_obs:
            return shown
        parts = [jnp.ravel(shown[k]).astype(jnp.float32) for k in OBS_KEYS[:-1]]
        return jnp.concatenate(parts + [jax.nn.one_hot(shown["target"], len(CATEGORIES))])

    def reset(self, key, params: EnvParams | None = None):
        """(obs, state) of a fresh episode under ``params.method``."""
        params = self.default_params if params is None else params
        obs, state = self.env.reset(key, params.method)
        return self._obs(obs), state

    def step(self, key, state: EnvState, action, params: EnvParams | None = None):
        """(obs, state, reward, done, info), a fresh episode after ``done``; ``info`` holds
        the env's (``final_obs`` raw, ``episode``, ``success``) plus ``terminated``,
        ``truncated`` and gymnax's ``discount``."""
        obs, state, reward, terminated, truncated, info = self.env.step(key, state, action)
        info = {**info, "terminated": terminated, "truncated": truncated,
                "discount": 1.0 - terminated.astype(jnp.float32)}
        return self._obs(obs), state, reward, terminated | truncated, info


def make(name: str, flat_obs: bool = False, **overrides) -> GymnaxEnv:
    """The env ``"room/method"`` (e.g. ``"kitchen/referencing"``; room ``all`` mixes every
    room type) as a ``GymnaxEnv``. ``overrides`` set config fields: those of ``gesjax.train``
    that shape the env (TRAIN_OVERRIDES: resolution, physics, flip, ...) and some of
    ``EnvConfig`` (ENV_OVERRIDES: split, max_steps, ...). Defaults are the training env's
    (its resolution for this machine, episodes mirrored half the time: ``flip=False`` turns
    that off). One env, so no num_envs: vmap ``reset`` and ``step``."""
    room, sep, method = str(name).partition("/")
    rooms = (*ROOM_TYPES, "all")
    if not sep or room not in rooms or method not in METHODS:
        raise UserError(f"gesjax.make: unknown env {name!r}; expected 'room/method' with room one of "
                        f"{', '.join(rooms)} and method one of {', '.join(METHODS)}")
    unknown = sorted(set(overrides) - set(TRAIN_OVERRIDES) - set(ENV_OVERRIDES))
    if unknown:
        raise UserError(f"gesjax.make: unknown override(s) {', '.join(unknown)}; expected some of "
                        f"{', '.join(TRAIN_OVERRIDES + ENV_OVERRIDES)}")
    return GymnaxEnv(_env_of(room, method, overrides), flat_obs=flat_obs)
