"""Time profiles over the 100 frames: minimum-jerk rise/hold/fall envelopes, idle sway, sensor jitter."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gesjax.gestures import noise
from gesjax.gestures.muscles import NUM_FRAMES, NUM_MUSCLES

FRAMES = jnp.arange(NUM_FRAMES, dtype=jnp.float32)


def min_jerk(tau):
    """Minimum-jerk position profile 10t^3 - 15t^4 + 6t^5, with t clipped to [0, 1]."""
    t = jnp.clip(tau, 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def envelope(start, rise, hold, fall):
    """float32[100]: 0 before ``start``, a min-jerk rise over ``rise`` frames, 1 for ``hold``
    frames, a min-jerk fall over ``fall`` frames, then 0 (all in frames, may be fractional)."""
    up = min_jerk((FRAMES - start) / jnp.maximum(rise, 1.0))
    down = min_jerk((FRAMES - start - rise - hold) / jnp.maximum(fall, 1.0))
    return up * (1.0 - down)


def bump(e):
    """Peaks at 1 halfway through a rise or fall of envelope ``e``, 0 at rest and at the hold."""
    return 4.0 * e * (1.0 - e)


def oscillation(start, period, phase=0.0):
    """float32[100]: sin(2 pi (t - start) / period + phase)."""
    return jnp.sin(2.0 * jnp.pi * (FRAMES - start) / jnp.maximum(period, 1.0) + phase)


def sway_components(seed, amplitude, mask):
    """Idle sway as two slow sinusoids (2-5 s and 0.8-1.7 s at 30 fps) with random
    per-muscle weights on the tracked muscles: (waves [2, 100], weights [2, 95])."""
    u = noise.uniform(seed, (4,), "sway")
    period = jnp.array([60.0, 25.0]) + u[:2] * jnp.array([90.0, 25.0])
    phase = 2.0 * jnp.pi * u[2:]
    waves = jnp.sin(2.0 * jnp.pi * FRAMES[None, :] / period[:, None] + phase[:, None])
    weights = noise.normal(seed, (2, NUM_MUSCLES), "sway_weights") * (amplitude * mask)
    return waves, weights


def mix(envelopes, deltas):
    """sum_k envelopes[k] (outer) deltas[k]: [K, T] x [K, 95] -> [T, 95], written as K
    broadcast products so XLA fuses it with the rest of the gesture into one loop."""
    return sum(envelopes[k][:, None] * deltas[k][None, :] for k in range(envelopes.shape[0]))


def compose(seed, rest, envelopes, deltas, sway, jitter, mask):
    """The gesture float32[100, 95]: ``rest + mix(envelopes, deltas)`` plus idle sway and
    sensor jitter, clamped and rounded (:func:`finish`).

    The small per-gesture inputs are materialised first (``optimization_barrier``): otherwise
    XLA fuses their computation (IK, trigonometry, hashing) into the 9500-element loop and
    recomputes it for every element, which made synthesis ~20x slower on CPU.
    """
    waves, weights = sway_components(seed, sway, mask)
    envelopes = jnp.concatenate([envelopes, waves])
    deltas = jnp.concatenate([deltas, weights])
    rest, envelopes, deltas, seed, jitter_std = jax.lax.optimization_barrier(
        (rest, envelopes, deltas, seed, jitter * mask))
    # Uniform white noise with standard deviation ``jitter`` (sqrt(12) = 3.4641).
    u = noise.uniform(seed, (NUM_FRAMES, NUM_MUSCLES), "jitter") - 0.5
    return finish(rest + mix(envelopes, deltas) + u * (3.4641016 * jitter_std))


def finish(gesture):
    """Clamp to [-1, 1] and round to 3 decimals as the recorder did."""
    return jnp.round(jnp.clip(gesture, -1.0, 1.0) * 1000.0) / 1000.0
