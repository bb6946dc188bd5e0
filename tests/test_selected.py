"""map_selected: a function computed only on selected rows, in groups of a bounded size."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.selected import map_selected


def square_plus_row(x, row):
    return {"y": x * x + row[:, None]}


@pytest.mark.parametrize("selected", [0, 1, 3, 4, 7, 10])
def test_selected_rows_are_computed_and_the_rest_kept(selected):
    n, cap = 10, 3
    x = jnp.arange(n * 2, dtype=jnp.float32).reshape(n, 2)
    row = jnp.arange(n, dtype=jnp.float32)
    mask = jnp.asarray(np.random.default_rng(selected).permutation(n) < selected)
    out = {"y": jnp.full((n, 2), -1.0)}
    got = jax.jit(lambda m: map_selected(square_plus_row, m, cap, out, x, row))(mask)["y"]
    want = np.where(np.asarray(mask)[:, None], np.asarray(x) ** 2 + np.asarray(row)[:, None], -1.0)
    np.testing.assert_array_equal(np.asarray(got), want)


def test_under_vmap_each_batch_member_gets_its_own_rows():
    n, cap = 8, 2
    x = jnp.arange(n, dtype=jnp.float32)[:, None] + jnp.zeros((3, n, 1))
    masks = jnp.asarray([[True] * n, [False] * n, [i % 3 == 0 for i in range(n)]])
    fn = lambda a: a * 10.0  # noqa: E731
    got = jax.vmap(lambda m, a: map_selected(fn, m, cap, jnp.zeros_like(a), a))(masks, x)
    want = np.where(np.asarray(masks)[..., None], np.asarray(x) * 10.0, 0.0)
    np.testing.assert_array_equal(np.asarray(got), want)


def test_function_sees_groups_of_the_capacity():
    shapes = []
    fn = lambda a: (shapes.append(a.shape), a + 1.0)[1]  # noqa: E731
    map_selected(fn, jnp.ones((10,), bool), 4, jnp.zeros((10,)), jnp.zeros((10,)))
    assert shapes == [(4,)]
