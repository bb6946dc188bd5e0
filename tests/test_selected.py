"""map_selected: a function computed only on selected rows, in groups of a bounded size;
map_selected_differentiable: the same with gradients for the function's parameters."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.selected import map_selected, map_selected_differentiable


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


def layer(params, x, scale):
    """A row-wise function of parameters and two row arguments (one of them integer)."""
    return {"y": jnp.tanh(x @ params["w"] + params["b"]) * scale[:, None].astype(jnp.float32)}


def _layer_case(n=11):
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    params = {"w": jax.random.normal(keys[0], (4, 3)), "b": jnp.linspace(-1.0, 1.0, 3)}
    x = jax.random.normal(keys[1], (n, 4))
    scale = jnp.arange(1, n + 1, dtype=jnp.int32)
    cotangent = jax.random.normal(keys[2], (n, 3))
    return params, x, scale, cotangent


def assert_gradients_close(got, want, err_msg=""):
    """float32 gradients summed in another order: an absolute error scaled by the gradient's
    largest entry (a small entry beside one of ~20 may differ by ~1e-6 on some CPUs)."""
    scale = max(1.0, float(np.abs(np.asarray(want)).max()))
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6 * scale, err_msg=err_msg)


@pytest.mark.parametrize("selected,cap", [(0, 3), (1, 3), (5, 3), (6, 3), (11, 3), (5, 1), (11, 11), (7, 50)])
def test_differentiable_rows_and_gradients_equal_the_masked_whole_batch(selected, cap):
    """Values: fn's rows where selected, zeros elsewhere. Gradients: those of the whole batch
    computed and masked, with the padded rows of a last partial group counted once."""
    params, x, scale, cotangent = _layer_case()
    mask = jnp.asarray(np.random.default_rng(selected).permutation(11) < selected)

    def grouped(p):
        return map_selected_differentiable(layer, mask, cap, p, x, scale)["y"]

    def whole(p):
        return jnp.where(mask[:, None], layer(p, x, scale)["y"], 0.0)

    np.testing.assert_allclose(jax.jit(grouped)(params), whole(params), rtol=1e-5, atol=1e-6)
    got = jax.jit(jax.grad(lambda p: jnp.sum(grouped(p) * cotangent)))(params)
    want = jax.grad(lambda p: jnp.sum(whole(p) * cotangent))(params)
    for k in want:
        assert_gradients_close(got[k], want[k], err_msg=k)
    if selected == 0:
        assert all(not np.asarray(g).any() for g in got.values())
    else:
        assert np.abs(np.asarray(want["w"])).max() > 1e-3   # a gradient that could be wrong


def test_differentiable_under_vmap_gives_each_member_its_own_gradient():
    params, x, scale, cotangent = _layer_case()
    masks = jnp.asarray([[True] * 11, [False] * 11, [i % 4 == 1 for i in range(11)]])

    def loss(p, m):
        return jnp.sum(map_selected_differentiable(layer, m, 2, p, x, scale)["y"] * cotangent)

    got = jax.jit(jax.vmap(jax.grad(loss), in_axes=(None, 0)))(params, masks)
    for i, m in enumerate(masks):
        want = jax.grad(lambda p: jnp.sum(jnp.where(m[:, None], layer(p, x, scale)["y"], 0.0) * cotangent))(params)
        assert_gradients_close(got["w"][i], want["w"])
