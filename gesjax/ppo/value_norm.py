"""Value-target normalisation: running statistics of the returns, so that the critic fits
targets of unit scale whatever the reward scale (``PPOConfig.norm_values``).

The statistics (mean, variance, count of every return seen) live in the TrainState and are
checkpointed with it. The critic predicts normalised values: the rollout de-normalises them
for GAE with the statistics it starts with; the update first adds the rollout's returns to
the statistics, then normalises the returns (the critic's targets) and the rollout's values
(the value clipping's centre) with them. Fresh statistics (mean 0, variance 1, count 0) leave
values as they are, and the first batch replaces them (a count of 0 has no weight).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

#: Added to the variance before its square root: a batch of equal returns normalises to 0.
VAR_EPS = 1e-8


class ValueNorm(NamedTuple):
    mean: jax.Array    # float32 scalar: mean of every return seen
    var: jax.Array     # float32 scalar: their (population) variance
    count: jax.Array   # float32 scalar: how many returns


def init_value_norm() -> ValueNorm:
    return ValueNorm(jnp.zeros((), jnp.float32), jnp.ones((), jnp.float32), jnp.zeros((), jnp.float32))


def update_value_norm(stats: ValueNorm, x: jax.Array) -> ValueNorm:
    """``stats`` joined with every value of ``x`` (Chan et al.'s parallel combination of two
    sets' mean and variance)."""
    x = jnp.asarray(x, jnp.float32).reshape(-1)
    n = jnp.asarray(x.size, jnp.float32)
    batch_mean = x.mean()
    batch_var = jnp.mean(jnp.square(x - batch_mean))
    total = stats.count + n
    delta = batch_mean - stats.mean
    mean = stats.mean + delta * (n / total)
    m2 = stats.var * stats.count + batch_var * n + jnp.square(delta) * (stats.count * n / total)
    return ValueNorm(mean, m2 / total, total)


def std_of(stats: ValueNorm) -> jax.Array:
    return jnp.sqrt(stats.var + VAR_EPS)


def normalise(stats: ValueNorm, v: jax.Array) -> jax.Array:
    return (v - stats.mean) / std_of(stats)


def denormalise(stats: ValueNorm, v: jax.Array) -> jax.Array:
    return v * std_of(stats) + stats.mean
