"""Counter-based random numbers for gesture synthesis: an integer hash of (seed, stream, index).

A JAX key is folded into one 32-bit seed from its raw words (no threefry rounds), and every
random quantity a gesture needs is a hash of that seed, a stream number and an element
index. Every stream is named in ``STREAMS``, so two uses can never share one by accident
(a use that needs independent numbers takes a stream of its own). On CPU, threefry's rolled loops cost more than the whole 100 x 95 gesture; this is
a handful of integer ops per number, deterministic in the key and fusable by XLA.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

_GOLDEN = np.uint32(0x9E3779B9)

#: The random streams of gesture synthesis: name -> the stream number hashed with the seed.
#: ``timing`` is shared on purpose: a pointing and a rejective gesture of one episode keep
#: the same timing draws.
STREAMS = {
    "cross_limit": 1,       # referencing: the persona's cross-body limit, jittered
    "hand_shape": 2,        # referencing: the hand shape drawn from the persona's preference
    "aim_error": 3,         # referencing: the pointing error
    "shape_noise": 4,       # referencing: the hand-shape deltas' noise
    "timing": 5,            # both kinds: rise, hold and fall timing
    "phase": 6,             # intervention: the oscillation phase
    "sway": 50,             # motion: the idle sway's periods and phases
    "sway_weights": 51,     # motion: the idle sway's per-muscle weights
    "jitter": 60,           # motion: sensor jitter
}


def stream_number(stream: str) -> int:
    """The number of a named stream (``STREAMS``); an unknown name is an error."""
    if stream not in STREAMS:
        raise ValueError(f"unknown noise stream {stream!r}; expected one of {tuple(STREAMS)}")
    return STREAMS[stream]


def mix32(x):
    """A 32-bit avalanche hash (xor-shift-multiply), elementwise on uint32."""
    x = (x ^ (x >> 16)) * jnp.uint32(0x7FEB352D)
    x = (x ^ (x >> 15)) * jnp.uint32(0x846CA68B)
    return x ^ (x >> 16)


def seed_from_key(key):
    """uint32 seed from a JAX key (typed or a legacy uint32[2] key)."""
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    words = jnp.asarray(key, jnp.uint32).reshape(-1)
    seed = jnp.uint32(0x243F6A88)
    for i in range(words.shape[0]):
        seed = mix32(seed ^ words[i] + jnp.uint32(i) * _GOLDEN)
    return seed


def uniform(seed, shape, stream: str):
    """float32 uniform in [0, 1) of ``shape`` from the named ``stream``."""
    return _uniform(seed, shape, stream_number(stream))


def _uniform(seed, shape, number: int):
    size = int(np.prod(shape)) if len(shape) else 1
    index = jnp.arange(size, dtype=jnp.uint32).reshape(shape)
    x = mix32(index * _GOLDEN + mix32(seed + jnp.uint32(number) * jnp.uint32(0x85EBCA6B)))
    return (x >> 8).astype(jnp.float32) * (1.0 / (1 << 24))


def normal(seed, shape, stream: str):
    """float32 standard normal of ``shape`` from the named ``stream`` (Box-Muller on two
    uniform numbers of its own, 2 n + 1000 and 2 n + 1001 for stream number n)."""
    number = stream_number(stream)
    u1 = _uniform(seed, shape, 2 * number + 1000)
    u2 = _uniform(seed, shape, 2 * number + 1001)
    return jnp.sqrt(-2.0 * jnp.log1p(-u1)) * jnp.cos(2.0 * jnp.pi * u2)


def categorical(seed, probabilities, stream: str):
    """int32 index drawn with the given probabilities (last axis, normalised here) from the
    named ``stream``."""
    cdf = jnp.cumsum(probabilities, axis=-1)
    u = uniform(seed, (), stream) * cdf[..., -1]
    return jnp.sum(u >= cdf[..., :-1], axis=-1).astype(jnp.int32)
