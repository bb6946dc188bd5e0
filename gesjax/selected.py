"""Compute a function only on the selected rows of a batch, a bounded group at a time.

The env renders final images only for the envs whose episode ended, and the learner runs the
critic on final observations only for truncated envs. ``map_selected`` does both with a
``lax.while_loop`` over groups of at most ``capacity`` selected rows: no trip when nothing is
selected, one in the common case, more when many rows are selected at once. A while loop (not
``lax.cond``/``switch``) keeps this cheap under ``jax.vmap`` (e.g. over seeds), where a
batched predicate would run every branch: the loop runs only as many trips as the fullest
batch member needs. ``map_selected_differentiable`` is the same with a gradient for the
function's parameters (the update encodes episode inputs at episode starts only with it).
"""

import functools

import jax
import jax.numpy as jnp


def _groups(mask, capacity: int):
    """(group, count, rows): the group size, the number of selected rows and rows(k) ->
    (idx int32[group], valid bool[group]), trip k's row indices (the last group padded by
    repeating one of its own rows; ``valid`` is False at the padding)."""
    n = mask.shape[0]
    group = max(1, min(int(capacity), n))
    order = jnp.nonzero(mask, size=n, fill_value=0)[0]      # the selected rows first
    count = jnp.sum(mask.astype(jnp.int32))

    def rows(k):
        pos = k * group + jnp.arange(group)
        valid = pos < count
        return jnp.where(valid, order[jnp.minimum(pos, n - 1)], order[k * group]), valid

    return group, count, rows


def _trips(group: int, count, trip, init):
    """``trip(k, carry)`` for k = 0, 1, ... while group k holds a selected row."""
    return jax.lax.while_loop(lambda c: c[0] * group < count, lambda c: (c[0] + 1, trip(c[0], c[1])),
                              (jnp.zeros((), jnp.int32), init))[1]


def _gather(tree, idx):
    return jax.tree.map(lambda x: x[idx], tree)


def map_selected(fn, mask, capacity: int, out, *args):
    """``out`` with every row i where ``mask[i]`` replaced by row i of ``fn(*args)``.

    ``fn`` maps pytrees whose leaves have a leading axis of G = min(capacity, N) rows to a
    pytree shaped like ``out`` with leading axis G; ``args`` are pytrees with leading axis N.
    ``fn`` is evaluated on ceil(mask.sum() / G) groups of gathered rows (the last group padded
    by repeating one of its own rows, whose duplicate writes carry the same value)."""
    group, count, rows = _groups(mask, capacity)

    def trip(k, out):
        idx, _ = rows(k)
        computed = fn(*_gather(args, idx))
        return jax.tree.map(lambda o, c: o.at[idx].set(c.astype(o.dtype)), out, computed)

    return _trips(group, count, trip, out)


def map_selected_differentiable(fn, mask, capacity: int, params, *args):
    """Row i of ``fn(params, *args)`` where ``mask[i]``, zeros elsewhere (leading axis N),
    computed as ``map_selected`` does and differentiable in ``params`` (a pytree of floats);
    ``mask`` and ``args`` get no gradient. A while loop has no reverse-mode rule, so this has
    its own: the backward pass runs the same trips, recomputes ``fn`` on each group (as
    ``jax.checkpoint`` would: nothing per group is kept between the passes) and adds up the
    groups' vector-Jacobian products. E.g. the learner encodes each episode's gesture once, at
    its first step, this way."""
    return _map_selected_vjp(fn, int(capacity), params, mask, *args)


@functools.partial(jax.custom_vjp, nondiff_argnums=(0, 1))
def _map_selected_vjp(fn, capacity, params, mask, *args):
    group, _, _ = _groups(mask, capacity)
    shapes = jax.eval_shape(fn, params, *_gather(args, jnp.zeros((group,), jnp.int32)))
    out = jax.tree.map(lambda s: jnp.zeros((mask.shape[0],) + s.shape[1:], s.dtype), shapes)
    return map_selected(lambda *rows: fn(params, *rows), mask, capacity, out, *args)


def _map_selected_fwd(fn, capacity, params, mask, *args):
    return _map_selected_vjp(fn, capacity, params, mask, *args), (params, mask, args)


def _map_selected_bwd(fn, capacity, residuals, cotangent):
    params, mask, args = residuals
    group, count, rows = _groups(mask, capacity)

    def trip(k, grads):
        idx, valid = rows(k)
        picked = jax.tree.map(lambda c: jnp.where(valid.reshape((-1,) + (1,) * (c.ndim - 1)), c[idx], 0),
                              cotangent)
        _, vjp = jax.vjp(lambda p: fn(p, *_gather(args, idx)), params)
        return jax.tree.map(jnp.add, grads, vjp(picked)[0])

    grads = _trips(group, count, trip, jax.tree.map(jnp.zeros_like, params))
    return (grads, None) + (None,) * len(args)


_map_selected_vjp.defvjp(_map_selected_fwd, _map_selected_bwd)
