"""Pure-JAX layers as (init, apply) function pairs over plain dict parameters.

Shapes: dense x[..., in]; conv2d x[B, H, W, C] (NHWC); conv1d x[B, T, C]; embedding ids int;
layer norm over the last axis; GRU cell h[B, H], x[B, in]. Every apply takes `dtype`, the
compute dtype of its matmuls (see `precision`); outputs are float32.
"""

import functools
import math

import jax
import jax.numpy as jnp

from gesjax.nn.init import orthogonal, zeros
from gesjax.nn.precision import matmul

RELU_GAIN = math.sqrt(2.0)


def dense_init(key: jax.Array, in_dim: int, out_dim: int, scale: float = RELU_GAIN) -> dict:
    """Orthogonal weights [in, out] times `scale`, zero bias."""
    return {"w": orthogonal(key, (in_dim, out_dim), scale), "b": zeros((out_dim,))}


def dense(params: dict, x: jax.Array, dtype=jnp.float32) -> jax.Array:
    """x @ w + b over the last axis."""
    return matmul(x, params["w"], dtype) + params["b"]


def conv2d_init(key: jax.Array, in_ch: int, out_ch: int, kernel: int, scale: float = RELU_GAIN) -> dict:
    """Kernel [k, k, in, out] (orthogonal over k*k*in x out), zero bias."""
    return {"w": orthogonal(key, (kernel, kernel, in_ch, out_ch), scale), "b": zeros((out_ch,))}


#: Channels-last dimension numbers by the number of spatial axes.
CHANNELS_LAST = {1: ("NWC", "WIO", "NWC"), 2: ("NHWC", "HWIO", "NHWC")}


def _conv(x, w, strides, pads, lhs_dilation=None, rhs_dilation=None):
    return jax.lax.conv_general_dilated(x, w, strides, pads, lhs_dilation, rhs_dilation,
                                        dimension_numbers=CHANNELS_LAST[x.ndim - 2],
                                        preferred_element_type=jnp.float32)


@functools.partial(jax.custom_vjp, nondiff_argnums=(2, 3))
def conv_channels_last_grads(x: jax.Array, w: jax.Array, strides: tuple, pads: tuple) -> jax.Array:
    """The channels-last convolution ``conv_general_dilated(x, w, strides, pads)`` (x [B, *S, C],
    w [*K, C, O], explicit pads, float32 out), whose gradients are computed as channels-last
    convolutions too: the kernel's with the batch as features and the channels as batch, the
    input's over the dilated output with the flipped kernel (``_conv_grads``).

    XLA's CPU backend runs the gradient convolutions JAX derives (which read the operands in
    other dimension orders) many times slower inside a loop, e.g. the update's scans
    (jax-ml/jax#12868; ``benchmarks/conv_gradients.py`` measures it). The same function and
    gradients; ``conv2d`` and ``conv1d`` use it on the CPU."""
    return _conv(x, w, strides, pads)


def _conv_fwd(x, w, strides, pads):
    return _conv(x, w, strides, pads), (x, w)


def _conv_grads(strides, pads, residuals, dy):
    x, w = residuals
    d = x.ndim - 2
    dy = dy.astype(x.dtype)
    sizes, kernel, out = x.shape[1:-1], w.shape[:d], dy.shape[1:-1]
    # dw[k, c, o] = sum_{b, p} x[b, p*s + k - lo, c] dy[b, p, o]: a convolution of x (channels as
    # batch, batch as features) with dy (batch as input features) dilated by the stride.
    lhs = jnp.moveaxis(x, (0, d + 1), (d + 1, 0))
    w_pads = []
    for axis, (size, k, o, s, (lo, _)) in enumerate(zip(sizes, kernel, out, strides, pads)):
        hi = k - size - lo + (o - 1) * s          # what makes the output k wide; < 0 crops x
        if hi < 0:
            lhs = jax.lax.slice_in_dim(lhs, 0, size + hi, axis=1 + axis)
        w_pads.append((lo, max(hi, 0)))
    dw = _conv(lhs, jnp.moveaxis(dy, 0, d), (1,) * d, w_pads, rhs_dilation=strides)
    dw = jnp.moveaxis(dw, 0, d)                   # [c, *K, o] -> [*K, c, o]
    # dx: dy dilated by the stride, padded to give x's size, with the flipped kernel (in <-> out).
    flipped = jnp.swapaxes(jnp.flip(w, axis=tuple(range(d))), d, d + 1)
    x_pads = [(k - 1 - lo, size - (o - 1) * s + lo - 1)
              for size, k, o, s, (lo, _) in zip(sizes, kernel, out, strides, pads)]
    dx = _conv(dy, flipped, (1,) * d, x_pads, lhs_dilation=strides)
    return dx.astype(x.dtype), dw.astype(w.dtype)


conv_channels_last_grads.defvjp(_conv_fwd, _conv_grads)


def _conv_channels_last(x: jax.Array, w: jax.Array, stride: int, padding, dtype) -> jax.Array:
    """x [B, *S, C] (*) w [*K, C, O] in ``dtype``, float32 out; on the CPU with channels-last
    gradients (``conv_channels_last_grads``)."""
    d = x.ndim - 2
    x, w = x.astype(dtype), w.astype(dtype)
    strides = (stride,) * d
    if jax.default_backend() != "cpu":
        return _conv(x, w, strides, padding)
    pads = padding if not isinstance(padding, str) else jax.lax.padtype_to_pads(x.shape[1:-1], w.shape[:d],
                                                                                strides, padding)
    return conv_channels_last_grads(x, w, strides, tuple(tuple(int(v) for v in p) for p in pads))


def conv2d(params: dict, x: jax.Array, stride: int = 1, padding: str = "SAME", dtype=jnp.float32) -> jax.Array:
    """2-D cross-correlation of NHWC `x` with an HWIO kernel, plus bias."""
    if x.ndim != 4:
        raise ValueError(f"conv2d expects x of shape [B, H, W, C], got {x.shape}")
    return _conv_channels_last(x, params["w"], stride, padding, dtype) + params["b"]


def space_to_depth(x: jax.Array, block: int) -> jax.Array:
    """[B, H, W, C] -> [B, H/block, W/block, block*block*C]: each block x block patch becomes
    one pixel's channels, ordered (row in block, column in block, channel)."""
    b, h, w, c = x.shape
    if h % block or w % block:
        raise ValueError(f"space_to_depth: {h}x{w} is not a multiple of the block {block}")
    x = x.reshape(b, h // block, block, w // block, block, c).transpose(0, 1, 3, 2, 4, 5)
    return x.reshape(b, h // block, w // block, block * block * c)


def conv2d_space_to_depth(params: dict, x: jax.Array, stride: int, dtype=jnp.float32) -> jax.Array:
    """The same result as ``conv2d(params, x, stride, "SAME", dtype)`` for a kernel whose size
    is a multiple of ``stride``, computed as a stride-1 convolution over space-to-depth blocks.

    A k x k kernel at stride s over C channels reads whole s x s blocks, so after padding as
    SAME does and regrouping each block into s*s*C channels it is a (k/s) x (k/s) stride-1
    kernel over the blocks, with the weights regrouped the same way (no weight is changed).
    Few input channels (3 for RGB, 1 for depth) use the GPU's convolution units badly; s*s*C
    channels (48 and 16 for the first 8x8/4 layer) use them far better.
    """
    k, _, c, out = params["w"].shape
    if x.ndim != 4:
        raise ValueError(f"conv2d expects x of shape [B, H, W, C], got {x.shape}")
    if k % stride:
        raise ValueError(f"space-to-depth convolution needs the kernel ({k}) to be a multiple of "
                         f"the stride ({stride})")
    pads = []
    for size in x.shape[1:3]:
        total = max((-(-size // stride) - 1) * stride + k - size, 0)  # SAME's padding
        pads.append((total // 2, total - total // 2))
    x = jnp.pad(x, ((0, 0), pads[0], pads[1], (0, 0)))
    kb = k // stride
    w = params["w"].reshape(kb, stride, kb, stride, c, out).transpose(0, 2, 1, 3, 4, 5)
    w = w.reshape(kb, kb, stride * stride * c, out)
    return conv2d({"w": w, "b": params["b"]}, space_to_depth(x, stride), 1, "VALID", dtype)


def conv1d_init(key: jax.Array, in_ch: int, out_ch: int, kernel: int, scale: float = RELU_GAIN) -> dict:
    """Kernel [k, in, out] (orthogonal over k*in x out), zero bias."""
    return {"w": orthogonal(key, (kernel, in_ch, out_ch), scale), "b": zeros((out_ch,))}


def conv1d(params: dict, x: jax.Array, stride: int = 1, padding: str = "SAME", dtype=jnp.float32) -> jax.Array:
    """1-D cross-correlation over time of `x` [B, T, C] with a kernel [k, in, out], plus bias."""
    if x.ndim != 3:
        raise ValueError(f"conv1d expects x of shape [B, T, C], got {x.shape}")
    return _conv_channels_last(x, params["w"], stride, padding, dtype) + params["b"]


def embedding_init(key: jax.Array, num: int, dim: int) -> dict:
    """A [num, dim] table drawn from N(0, 1)."""
    return {"table": jax.random.normal(key, (num, dim), jnp.float32)}


def embed(params: dict, ids: jax.Array) -> jax.Array:
    """Rows of the table; ids outside [0, num) (e.g. -1 for 'absent') give zero vectors."""
    table = params["table"]
    ids = jnp.asarray(ids, jnp.int32)
    valid = (ids >= 0) & (ids < table.shape[0])
    rows = jnp.take(table, jnp.clip(ids, 0, table.shape[0] - 1), axis=0)
    return jnp.where(valid[..., None], rows, 0.0)


def layer_norm_init(dim: int) -> dict:
    """Unit scale, zero bias."""
    return {"scale": jnp.ones((dim,), jnp.float32), "bias": zeros((dim,))}


def layer_norm(params: dict, x: jax.Array, eps: float = 1e-5) -> jax.Array:
    """Normalise the last axis to zero mean / unit variance, then scale and shift (float32)."""
    x = x.astype(jnp.float32)
    mean = jnp.mean(x, axis=-1, keepdims=True)
    var = jnp.mean(jnp.square(x - mean), axis=-1, keepdims=True)
    return (x - mean) * jax.lax.rsqrt(var + eps) * params["scale"] + params["bias"]


def gru_init(key: jax.Array, in_dim: int, hidden: int) -> dict:
    """GRU weights for gates (reset, update, candidate), each block orthogonal; zero biases."""
    keys = jax.random.split(key, 6)
    w_in = jnp.concatenate([orthogonal(keys[i], (in_dim, hidden)) for i in range(3)], axis=1)
    w_h = jnp.concatenate([orthogonal(keys[3 + i], (hidden, hidden)) for i in range(3)], axis=1)
    return {"w_in": w_in, "w_h": w_h, "b_in": zeros((3 * hidden,)), "b_h": zeros((3 * hidden,))}


def gru_cell(params: dict, h: jax.Array, x: jax.Array, dtype=jnp.float32) -> jax.Array:
    """One GRU step (the PyTorch/cuDNN form, reset gate applied after the hidden matmul).

    r = sigmoid(x Wir + h Whr), z = sigmoid(x Wiz + h Whz), n = tanh(x Win + r * (h Whn)),
    h' = (1 - z) * n + z * h. The carry stays float32.
    """
    return gru_update(params, h, gru_inputs(params, x, dtype), dtype)


def gru_inputs(params: dict, x: jax.Array, dtype=jnp.float32) -> jax.Array:
    """The input half of a GRU step, x [..., F] -> [..., 3H]: it does not depend on the hidden
    state, so a sequence computes it for every step at once (one large matmul)."""
    return matmul(x, params["w_in"], dtype) + params["b_in"]


def gru_update(params: dict, h: jax.Array, gx: jax.Array, dtype=jnp.float32) -> jax.Array:
    """The recurrent half of a GRU step, given the step's ``gru_inputs``."""
    gh = matmul(h, params["w_h"], dtype) + params["b_h"]
    xr, xz, xn = jnp.split(gx, 3, axis=-1)
    hr, hz, hn = jnp.split(gh, 3, axis=-1)
    r = jax.nn.sigmoid(xr + hr)
    z = jax.nn.sigmoid(xz + hz)
    n = jnp.tanh(xn + r * hn)
    return (1.0 - z) * n + z * h.astype(jnp.float32)


def adaptive_avg_pool2d(x: jax.Array, out_hw: tuple[int, int]) -> jax.Array:
    """Average-pool NHWC `x` to a fixed [out_h, out_w] grid, for any input size >= the grid.

    Bin i along an axis of length n covers [floor(i*n/out), ceil((i+1)*n/out)), as in
    PyTorch's AdaptiveAvgPool2d; written as two small averaging matrices.
    """
    _, h, w, _ = x.shape
    oh, ow = out_hw
    if h < oh or w < ow:
        raise ValueError(f"adaptive_avg_pool2d: feature map {h}x{w} is smaller than the {oh}x{ow} output grid")
    return jnp.einsum("oh,bhwc,pw->bopc", _pool_matrix(h, oh), x, _pool_matrix(w, ow))


def _pool_matrix(n: int, out: int) -> jax.Array:
    rows = []
    for i in range(out):
        start, stop = (i * n) // out, -((-(i + 1) * n) // out)
        rows.append([1.0 / (stop - start) if start <= j < stop else 0.0 for j in range(n)])
    return jnp.asarray(rows, jnp.float32)
