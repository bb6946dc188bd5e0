"""Layers against plain numpy references (and the convolutions' gradients against JAX's)."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import nn
from gesjax.nn import layers


def _np_conv2d_same(x, w, b, stride):
    """Direct loop: SAME padding as XLA (pad total = max((out-1)*s + k - n, 0), low = total//2)."""
    n, h, wd, c = x.shape
    k = w.shape[0]
    outs = []
    for size in (h, wd):
        out = -(-size // stride)
        total = max((out - 1) * stride + k - size, 0)
        outs.append((out, total // 2, total - total // 2))
    (oh, ph0, ph1), (ow, pw0, pw1) = outs
    xp = np.pad(x, ((0, 0), (ph0, ph1), (pw0, pw1), (0, 0)))
    y = np.zeros((n, oh, ow, w.shape[-1]))
    for i in range(oh):
        for j in range(ow):
            patch = xp[:, i * stride:i * stride + k, j * stride:j * stride + k, :]
            y[:, i, j, :] = np.einsum("nhwc,hwco->no", patch, w)
    return y + b


def test_orthogonal_is_orthogonal_for_tall_wide_and_conv_shapes():
    key = jax.random.PRNGKey(0)
    tall = np.asarray(nn.orthogonal(key, (50, 20), scale=2.0))
    np.testing.assert_allclose(tall.T @ tall, 4.0 * np.eye(20), atol=1e-5)
    wide = np.asarray(nn.orthogonal(key, (20, 50)))
    np.testing.assert_allclose(wide @ wide.T, np.eye(20), atol=1e-5)
    conv = np.asarray(nn.orthogonal(key, (3, 3, 4, 8))).reshape(36, 8)
    np.testing.assert_allclose(conv.T @ conv, np.eye(8), atol=1e-5)
    assert not np.allclose(tall, np.asarray(nn.orthogonal(jax.random.PRNGKey(1), (50, 20), 2.0)))
    with pytest.raises(ValueError, match="rank >= 2"):
        nn.orthogonal(key, (5,))


def test_dense_matches_numpy():
    p = nn.dense_init(jax.random.PRNGKey(1), 7, 5)
    p["b"] = jnp.arange(5.0)
    x = np.random.default_rng(0).normal(size=(3, 7)).astype(np.float32)
    np.testing.assert_allclose(nn.dense(p, x), x @ np.asarray(p["w"]) + np.arange(5.0), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("stride", [1, 2, 4])
def test_conv2d_matches_direct_loop(stride):
    rng = np.random.default_rng(stride)
    p = nn.conv2d_init(jax.random.PRNGKey(2), 3, 4, 3 if stride < 4 else 8)
    p["b"] = jnp.asarray(rng.normal(size=4), jnp.float32)
    x = rng.normal(size=(2, 11, 9, 3)).astype(np.float32)
    ref = _np_conv2d_same(x, np.asarray(p["w"]), np.asarray(p["b"]), stride)
    np.testing.assert_allclose(nn.conv2d(p, x, stride), ref, rtol=1e-4, atol=1e-5)


def test_conv1d_matches_direct_loop_and_rejects_wrong_rank():
    rng = np.random.default_rng(3)
    p = nn.conv1d_init(jax.random.PRNGKey(3), 6, 5, 5)
    x = rng.normal(size=(2, 17, 6)).astype(np.float32)
    # A 1-D conv is a 2-D conv with a height-1 image and a 1 x k kernel.
    w = np.asarray(p["w"])
    xp = np.pad(x, ((0, 0), (2, 2), (0, 0)))  # SAME, stride 2: out 9, total pad 8*2+5-17 = 4
    ref = np.stack([np.einsum("ntc,tco->no", xp[:, 2 * i:2 * i + 5], w) for i in range(9)], axis=1)
    np.testing.assert_allclose(nn.conv1d(p, x, 2), ref, rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match=r"\[B, T, C\]"):
        nn.conv1d(p, x[0], 2)


def _lax_conv(x, w, stride, padding):
    """The convolution as JAX itself differentiates it."""
    d = x.ndim - 2
    return jax.lax.conv_general_dilated(x, w, (stride,) * d, padding, dimension_numbers=layers.CHANNELS_LAST[d],
                                        preferred_element_type=jnp.float32)


@pytest.mark.parametrize("shape,kernel,stride,padding", [
    ((3, 32, 32, 3), 8, 4, "SAME"),      # the CNN's first layer
    ((2, 13, 11, 5), 4, 2, "SAME"),      # sizes not multiples of the stride
    ((2, 15, 15, 2), 8, 4, "VALID"),     # the last rows cropped from the kernel's gradient
    ((2, 4, 4, 16), 3, 1, "SAME"),
    ((3, 100, 95), 5, 2, "SAME"),        # the temporal gesture encoder's first layer
    ((2, 9, 4), 4, 3, "VALID"),
])
def test_conv_gradients_in_channels_last_form_equal_jax_s(shape, kernel, stride, padding):
    """On the CPU conv2d/conv1d compute their gradients as channels-last convolutions (fast
    inside the update's scans): the same output and the same gradients for x and the kernel."""
    x = jax.random.normal(jax.random.PRNGKey(0), shape)
    w = jax.random.normal(jax.random.PRNGKey(1), (kernel,) * (len(shape) - 2) + (shape[-1], 6))
    ours = lambda x, w: layers._conv_channels_last(x, w, stride, padding, jnp.float32)  # noqa: E731
    y = ours(x, w)
    np.testing.assert_allclose(y, _lax_conv(x, w, stride, padding), rtol=1e-5, atol=1e-4)
    cotangent = jax.random.normal(jax.random.PRNGKey(2), y.shape)
    got = jax.grad(lambda x, w: jnp.sum(ours(x, w) * cotangent), (0, 1))(x, w)
    want = jax.grad(lambda x, w: jnp.sum(_lax_conv(x, w, stride, padding) * cotangent), (0, 1))(x, w)
    for g, r, name in zip(got, want, ("x", "kernel")):
        assert g.shape == r.shape and g.dtype == r.dtype
        np.testing.assert_allclose(g, r, rtol=1e-4, atol=1e-3, err_msg=name)


def test_conv_gradients_inside_a_scan_are_channels_last_convolutions():
    """The optimized CPU program of a kernel gradient inside lax.scan holds only channels-last
    convolutions (the form XLA's CPU backend runs fast in a loop), where JAX's own has others."""
    x = jnp.ones((4, 16, 16, 8))
    p = nn.conv2d_init(jax.random.PRNGKey(0), 8, 8, 3)

    def labels(conv):
        def loop(w):
            step = lambda w, _: (w - 1e-3 * jax.grad(lambda w: jnp.sum(conv(w) ** 2))(w), None)  # noqa: E731
            return jax.lax.scan(step, w, None, length=2)[0]
        text = jax.jit(loop).lower(p["w"]).compile().as_text()
        return set(re.findall(r"dim_labels=(\S+?)[,\s]", text))

    ours = labels(lambda w: nn.conv2d({"w": w, "b": p["b"]}, x))
    assert ours == {"b01f_01io->b01f"}, ours
    assert labels(lambda w: _lax_conv(x, w, 1, "SAME")) - ours   # the form this avoids


def test_embedding_rows_and_absent_ids_give_zeros():
    p = nn.embedding_init(jax.random.PRNGKey(4), 38, 6)
    ids = jnp.array([0, 37, -1, 38, 5])
    out = np.asarray(nn.embed(p, ids))
    table = np.asarray(p["table"])
    np.testing.assert_array_equal(out[[0, 1, 4]], table[[0, 37, 5]])
    np.testing.assert_array_equal(out[[2, 3]], 0.0)


def test_layer_norm_matches_numpy():
    p = nn.layer_norm_init(8)
    p["scale"] = jnp.linspace(0.5, 2.0, 8)
    p["bias"] = jnp.linspace(-1.0, 1.0, 8)
    x = np.random.default_rng(5).normal(3.0, 2.0, size=(4, 8)).astype(np.float32)
    ref = (x - x.mean(-1, keepdims=True)) / np.sqrt(x.var(-1, keepdims=True) + 1e-5)
    ref = ref * np.linspace(0.5, 2.0, 8) + np.linspace(-1.0, 1.0, 8)
    np.testing.assert_allclose(nn.layer_norm(p, x), ref, rtol=1e-4, atol=1e-5)


def test_gru_cell_matches_numpy_equations():
    rng = np.random.default_rng(6)
    p = nn.gru_init(jax.random.PRNGKey(5), 5, 4)
    p = {k: jnp.asarray(rng.normal(size=v.shape) * 0.5, jnp.float32) for k, v in p.items()}
    h = rng.normal(size=(3, 4)).astype(np.float32)
    x = rng.normal(size=(3, 5)).astype(np.float32)
    sig = lambda a: 1 / (1 + np.exp(-a))
    wi, wh, bi, bh = (np.asarray(p[k]) for k in ("w_in", "w_h", "b_in", "b_h"))
    gi, gh = x @ wi + bi, h @ wh + bh
    r = sig(gi[:, :4] + gh[:, :4])
    z = sig(gi[:, 4:8] + gh[:, 4:8])
    n = np.tanh(gi[:, 8:] + r * gh[:, 8:])
    np.testing.assert_allclose(nn.gru_cell(p, h, x), (1 - z) * n + z * h, rtol=1e-5, atol=1e-6)


def test_adaptive_pool_averages_bins_for_uneven_sizes():
    x = np.random.default_rng(7).normal(size=(2, 7, 5, 3)).astype(np.float32)
    out = np.asarray(nn.adaptive_avg_pool2d(jnp.asarray(x), (3, 2)))
    rows = [(0, 3), (2, 5), (4, 7)]
    cols = [(0, 3), (2, 5)]
    for i, (r0, r1) in enumerate(rows):
        for j, (c0, c1) in enumerate(cols):
            np.testing.assert_allclose(out[:, i, j], x[:, r0:r1, c0:c1].mean(axis=(1, 2)), rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="smaller than"):
        nn.adaptive_avg_pool2d(jnp.asarray(x), (8, 2))


def test_bfloat16_compute_is_close_to_float32_and_returns_float32():
    p = nn.dense_init(jax.random.PRNGKey(8), 64, 32)
    x = jax.random.normal(jax.random.PRNGKey(9), (16, 64))
    y32 = nn.dense(p, x)
    y16 = nn.dense(p, x, jnp.bfloat16)
    assert y16.dtype == jnp.float32 and p["w"].dtype == jnp.float32
    err = float(jnp.max(jnp.abs(y16 - y32)) / jnp.max(jnp.abs(y32)))
    assert 0 < err < 2e-2
    with pytest.raises(ValueError, match="unknown compute dtype"):
        nn.compute_dtype("float16")
