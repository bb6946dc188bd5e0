"""The env contract the learner is handed (batched, gymnax-style auto-reset)."""

from typing import Any, Callable, NamedTuple

import jax


def identity(obs):
    return obs


class EpisodeInputs(NamedTuple):
    """The part of an env's network input that is costly to make but fixed through an episode,
    and how the learner makes, shows and encodes it once per episode (supplied by whoever
    builds the env and the policy, ``gesjax.experiment.env_fns``).

    make(obs) -> inputs (a pytree with leading axis M; the same for every observation of an
    episode) and show(obs, inputs) -> network obs, such that show(obs, make(obs)) is the env's
    expand_obs(obs). The learner makes each episode's inputs once (at its first observation)
    and keeps them per env.

    Optionally, choice(obs) -> int32[M] says that each step shows one of K alternatives of its
    episode's inputs, whole or not at all: every leaf of the inputs is a dict entry
    inputs[name] [M, K, ...], show(obs, inputs)[name] is inputs[name][m, choice[m]], or zeros
    where choice[m] < 0; whatever else show returns must not depend on the inputs. With
    encode(encoder params, name, x [M, ...]) -> float32[M, d] (the policy's encoding of one
    such input) and encoder(params) -> the part of the policy's parameters it reads, the
    update encodes each episode's K alternatives once and every step takes its encoding
    (``gesjax.ppo.rollout.encoded_sequence``).
    """

    make: Callable[[Any], Any]
    show: Callable[[Any, Any], Any]
    choice: Callable[[Any], Any] | None = None
    encoder: Callable[[Any], Any] | None = None
    encode: Callable[[Any, str, Any], Any] | None = None

    @property
    def encodes(self) -> bool:
        """Whether the update can encode each episode's inputs once (``choice`` and ``encode``)."""
        return self.choice is not None and self.encode is not None and self.encoder is not None


class EnvFns(NamedTuple):
    """Batched env functions.

    reset(key, **env_args) -> (obs, state) (``env_args``: optional per-batch settings the env
    accepts, e.g. GesThorEnv's ``method``); step(key, state, action int32[N]) ->
    (obs, state, reward f32[N], terminated bool[N], truncated bool[N], info). Obs is any pytree
    with leading axis N. On an episode end the returned obs/state are already the next
    episode's; info["final_obs"] holds the finished episode's last obs, and the optional
    info["episode"] a dict of f32[N] metrics (success, spl, ...) valid where the episode ended.
    expand_obs(obs) -> obs runs inside the network forward (leaves [M, ...]) and turns
    compact stored fields into network inputs; ``episode`` (``EpisodeInputs``) splits it for
    an env whose expansion is costly but fixed through an episode.
    """

    reset: Callable[[jax.Array], tuple[Any, Any]]
    step: Callable[..., tuple]
    expand_obs: Callable[[Any], Any] = identity
    episode: EpisodeInputs | None = None

    def inputs_of(self, obs):
        """The episode inputs of a batch of observations: () without ``episode``."""
        return () if self.episode is None else self.episode.make(obs)

    def expand(self, obs, inputs):
        """The network observation, from the episode inputs (``inputs_of``) when the env has them."""
        return self.expand_obs(obs) if self.episode is None else self.episode.show(obs, inputs)


def quantize_obs(env: EnvFns, fields: dict) -> EnvFns:
    """Store observation fields in [0, 1] as unsigned integers, e.g.
    {"rgb": jnp.uint8, "depth": jnp.uint16}: reset/step (and info["final_obs"]) return
    round(x * max_int) of that dtype, so the rollout buffer holds 1-2 bytes per value instead
    of 4; the returned expand_obs (and the episode hooks' make / show / choice, when env has
    them) convert them back to float32 before env's own run."""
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

    episode = env.episode
    if episode is not None:
        episode = episode._replace(
            make=lambda obs: env.episode.make(decode_fields(obs)),
            show=lambda obs, inputs: env.episode.show(decode_fields(obs), inputs),
            choice=None if episode.choice is None else (lambda obs: env.episode.choice(decode_fields(obs))))
    return EnvFns(reset, step, lambda obs: env.expand_obs(decode_fields(obs)), episode)
