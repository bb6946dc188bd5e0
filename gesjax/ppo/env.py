"""The env contract the learner is handed (batched, gymnax-style auto-reset)."""

from typing import Any, Callable, NamedTuple

import jax


def identity(obs):
    return obs


class EnvFns(NamedTuple):
    """Batched env functions.

    reset(key, **env_args) -> (obs, state) (``env_args``: optional per-batch settings the env
    accepts, e.g. GesThorEnv's ``method``); step(key, state, action int32[N]) ->
    (obs, state, reward f32[N], terminated bool[N], truncated bool[N], info). Obs is any pytree
    with leading axis N. On an episode end the returned obs/state are already the next
    episode's; info["final_obs"] holds the finished episode's last obs, and the optional
    info["episode"] a dict of f32[N] metrics (success, spl, ...) valid where the episode ended.
    expand_obs(obs) -> obs runs inside the network forward (leaves [M, ...]) and turns
    compact stored fields into network inputs.

    Optionally, an env whose expansion is costly but fixed through an episode splits it in two:
    episode_inputs(obs) -> pytree with leading axis M (the costly part; the same for every
    observation of an episode) and expand_with(obs, inputs) -> obs (the rest), such that
    expand_with(obs, episode_inputs(obs)) == expand_obs(obs). The learner then computes the
    inputs once per episode (at its first observation) and keeps them per env.

    Further optionally, input_choice(obs) -> int32[M] says that each step shows one of K
    alternatives of its episode's inputs, whole or not at all: every leaf of the inputs is a
    dict entry inputs[name] [M, K, ...], and expand_with(obs, inputs)[name] is
    inputs[name][m, choice[m]], or zeros where choice[m] < 0; whatever else expand_with returns
    must not depend on the inputs. A policy that encodes such an input row by row
    (``encode_input``) can then encode each episode's K alternatives once, and every step take
    its encoding (``gesjax.ppo.rollout.encoded_sequence``).
    """

    reset: Callable[[jax.Array], tuple[Any, Any]]
    step: Callable[..., tuple]
    expand_obs: Callable[[Any], Any] = identity
    episode_inputs: Callable[[Any], Any] | None = None
    expand_with: Callable[[Any, Any], Any] | None = None
    input_choice: Callable[[Any], Any] | None = None

    def inputs_of(self, obs):
        """The episode inputs of a batch of observations: () without the split hooks."""
        return () if self.episode_inputs is None else self.episode_inputs(obs)

    def expand(self, obs, inputs):
        """The network observation, from the episode inputs (``inputs_of``) when the env has them."""
        return self.expand_obs(obs) if self.expand_with is None else self.expand_with(obs, inputs)


def quantize_obs(env: EnvFns, fields: dict) -> EnvFns:
    """Store observation fields in [0, 1] as unsigned integers, e.g.
    {"rgb": jnp.uint8, "depth": jnp.uint16}: reset/step (and info["final_obs"]) return
    round(x * max_int) of that dtype, so the rollout buffer holds 1-2 bytes per value instead
    of 4; the returned expand_obs (and episode_inputs / expand_with / input_choice, when env has them) convert
    them back to float32 before env's own run."""
    import jax.numpy as jnp

    for name, dtype in fields.items():
        if not jnp.issubdtype(dtype, jnp.unsignedinteger):
            raise ValueError(f"quantize_obs: field {name!r} needs an unsigned integer dtype, got {dtype}")

    def check(obs):
        missing = [k for k in fields if k not in obs]
        if missing:
            raise KeyError(f"quantize_obs: observation lacks {missing} (has {sorted(obs)})")

    def encode(obs):
        check(obs)
        out = dict(obs)
        for name, dtype in fields.items():
            top = float(jnp.iinfo(dtype).max)
            out[name] = jnp.round(jnp.clip(obs[name], 0.0, 1.0) * top).astype(dtype)
        return out

    def decode_fields(obs):
        out = dict(obs)
        for name, dtype in fields.items():
            out[name] = obs[name].astype(jnp.float32) / float(jnp.iinfo(dtype).max)
        return out

    def reset(key, **env_args):
        obs, state = env.reset(key, **env_args)
        return encode(obs), state

    def step(key, state, action):
        obs, state, reward, terminated, truncated, info = env.step(key, state, action)
        info = dict(info, final_obs=encode(info["final_obs"]))
        return encode(obs), state, reward, terminated, truncated, info

    split = env.episode_inputs is not None
    return EnvFns(reset, step, lambda obs: env.expand_obs(decode_fields(obs)),
                  (lambda obs: env.episode_inputs(decode_fields(obs))) if split else None,
                  (lambda obs, inputs: env.expand_with(decode_fields(obs), inputs)) if split else None,
                  None if env.input_choice is None else (lambda obs: env.input_choice(decode_fields(obs))))
