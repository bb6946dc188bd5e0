"""Compute a function only on the selected rows of a batch, a bounded group at a time.

The env renders final images only for the envs whose episode ended, and the learner runs the
critic on final observations only for truncated envs. ``map_selected`` does both with a
``lax.while_loop`` over groups of at most ``capacity`` selected rows: no trip when nothing is
selected, one in the common case, more when many rows are selected at once. A while loop (not
``lax.cond``/``switch``) keeps this cheap under ``jax.vmap`` (e.g. over seeds), where a
batched predicate would run every branch: the loop runs only as many trips as the fullest
batch member needs.
"""

import jax
import jax.numpy as jnp


def map_selected(fn, mask, capacity: int, out, *args):
    """``out`` with every row i where ``mask[i]`` replaced by row i of ``fn(*args)``.

    ``fn`` maps pytrees whose leaves have a leading axis of G = min(capacity, N) rows to a
    pytree shaped like ``out`` with leading axis G; ``args`` are pytrees with leading axis N.
    ``fn`` is evaluated on ceil(mask.sum() / G) groups of gathered rows (the last group padded
    by repeating one of its own rows, whose duplicate writes carry the same value)."""
    n = mask.shape[0]
    group = max(1, min(int(capacity), n))
    order = jnp.nonzero(mask, size=n, fill_value=0)[0]      # the selected rows first
    count = jnp.sum(mask.astype(jnp.int32))

    def more(carry):
        return carry[0] * group < count

    def trip(carry):
        k, out = carry
        pos = k * group + jnp.arange(group)
        idx = jnp.where(pos < count, order[jnp.minimum(pos, n - 1)], order[k * group])
        computed = fn(*jax.tree.map(lambda x: x[idx], args))
        return k + 1, jax.tree.map(lambda o, c: o.at[idx].set(c.astype(o.dtype)), out, computed)

    return jax.lax.while_loop(more, trip, (jnp.zeros((), jnp.int32), out))[1]
