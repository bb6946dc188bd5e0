"""The learning rate of a PPOConfig: its peak (``--lr`` scaled with the minibatch) and its
schedule over the run's Adam steps (an optional linear warm-up, then linear decay to 0,
constant, or a cosine to 0).

Scaling follows the minibatch's samples (envs x steps per minibatch) against a reference
minibatch, the one ``--lr`` was tuned for: ``lr x (samples / reference) ** p`` with p = 1
(linear scaling, as for SGD) or 0.5 (square-root scaling, the usual rule for Adam).
"""

from __future__ import annotations

import jax.numpy as jnp

from gesjax.ppo.adam import linear_schedule

#: --lr-scaling: the exponent p of (minibatch samples / reference samples).
LR_SCALINGS = {"none": 0.0, "sqrt": 0.5, "linear": 1.0}
#: --lr-schedule: what the learning rate does after the warm-up.
LR_SCHEDULES = ("linear", "constant", "cosine")


def lr_scale(minibatch_samples: int, reference_samples: int, scaling: str) -> float:
    """The factor ``(minibatch_samples / reference_samples) ** p`` of ``scaling`` (1 for none)."""
    if scaling not in LR_SCALINGS:
        raise ValueError(f"unknown lr scaling {scaling!r}; expected one of {', '.join(LR_SCALINGS)}")
    if scaling == "none":
        return 1.0
    return (minibatch_samples / reference_samples) ** LR_SCALINGS[scaling]


def cosine_schedule(init_value: float, transition_steps: int):
    """count -> ``init_value * (1 + cos(pi * count / transition_steps)) / 2``, 0 after."""
    def schedule(count):
        done = jnp.clip(count, 0, transition_steps)
        return init_value * 0.5 * (1.0 + jnp.cos(jnp.pi * done / transition_steps))

    return schedule


def warmup_then(peak: float, warmup_steps: int, after):
    """count -> ``peak * (count + 1) / warmup_steps`` for the first ``warmup_steps`` counts
    (the first step already moves, the last warm-up step is at the peak), then
    ``after(count - warmup_steps)``."""
    if warmup_steps <= 0:
        return after

    def schedule(count):
        warm = peak * (count + 1) / warmup_steps
        return jnp.where(count < warmup_steps, warm, after(jnp.maximum(count - warmup_steps, 0)))

    return schedule


def make_lr_schedule(name: str, peak: float, total_steps: int, warmup_steps: int = 0):
    """count (Adam steps taken) -> learning rate: ``warmup_steps`` of linear warm-up to
    ``peak``, then ``name`` over the remaining ``total_steps - warmup_steps``. Linear without
    warm-up is ``linear_schedule(peak, 0, total_steps)`` itself."""
    if name not in LR_SCHEDULES:
        raise ValueError(f"unknown lr schedule {name!r}; expected one of {', '.join(LR_SCHEDULES)}")
    decay = max(total_steps - warmup_steps, 0)
    if name == "constant" or decay == 0:
        after = linear_schedule(peak, peak, 0)
    elif name == "linear":
        after = linear_schedule(peak, 0.0, decay)
    else:
        after = cosine_schedule(peak, decay)
    return warmup_then(peak, warmup_steps, after)
