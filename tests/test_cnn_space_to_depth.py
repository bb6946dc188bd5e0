"""Strided convolutions as space-to-depth: the same function and gradients as the direct form."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import nn
from gesjax.nn import PolicyConfig, init_policy
from gesjax.nn import policy as policy_mod

pytestmark = pytest.mark.slow  # compiles both CNN forms and their gradients


def _pair(h, w, c, kernel, stride, seed=0):
    p = nn.conv2d_init(jax.random.PRNGKey(seed), c, 5, kernel)
    p["b"] = jnp.linspace(-1.0, 1.0, 5)
    x = jax.random.normal(jax.random.PRNGKey(seed + 1), (2, h, w, c))
    return p, x


def test_space_to_depth_regroups_blocks_in_row_column_channel_order():
    x = jnp.arange(2 * 4 * 6 * 3, dtype=jnp.float32).reshape(2, 4, 6, 3)
    y = nn.space_to_depth(x, 2)
    assert y.shape == (2, 2, 3, 12)
    # Output pixel (1, 2) of image 1 holds input rows 2-3, columns 4-5, all channels.
    np.testing.assert_array_equal(y[1, 1, 2], np.asarray(x[1, 2:4, 4:6, :]).reshape(-1))
    with pytest.raises(ValueError, match="not a multiple of the block 4"):
        nn.space_to_depth(x, 4)


# The policy's first layer (8x8/4) over RGB and depth, its second (4x4/2), sizes that SAME pads
# unevenly (odd, not a multiple of the stride), and a kernel equal to its stride.
@pytest.mark.parametrize("h,w,c,kernel,stride", [(64, 64, 3, 8, 4), (64, 64, 1, 8, 4), (16, 16, 32, 4, 2),
                                                  (65, 70, 3, 8, 4), (33, 31, 5, 4, 2), (12, 12, 2, 4, 4)])
def test_matches_the_direct_strided_convolution_and_its_weight_gradient(h, w, c, kernel, stride):
    p, x = _pair(h, w, c, kernel, stride)
    direct = nn.conv2d(p, x, stride, "SAME")
    blocks = nn.conv2d_space_to_depth(p, x, stride)
    assert blocks.shape == direct.shape == (2, -(-h // stride), -(-w // stride), 5)
    np.testing.assert_allclose(blocks, direct, rtol=1e-5, atol=1e-5)
    # The gradient with respect to the original (unregrouped) kernel and bias agrees too.
    probe = jax.random.normal(jax.random.PRNGKey(9), direct.shape)
    grad = lambda f: jax.grad(lambda q: jnp.sum(f(q) * probe))(p)  # noqa: E731
    g_direct = grad(lambda q: nn.conv2d(q, x, stride, "SAME"))
    g_blocks = grad(lambda q: nn.conv2d_space_to_depth(q, x, stride))
    for name in ("w", "b"):
        np.testing.assert_allclose(g_blocks[name], g_direct[name], rtol=1e-4, atol=1e-4)


def test_kernel_not_a_multiple_of_the_stride_is_refused():
    p, x = _pair(16, 16, 3, 3, 2)
    with pytest.raises(ValueError, match=r"kernel \(3\) to be a multiple of the stride \(2\)"):
        nn.conv2d_space_to_depth(p, x, 2)


def test_policy_computes_the_same_with_either_cnn_impl():
    """One set of parameters, both implementations: equal features, logits and gradients (the
    layer with kernel 3 at stride 1 stays direct in both)."""
    direct = PolicyConfig(cnn_channels=(4, 8, 8), cnn_kernels=(8, 4, 3), cnn_strides=(4, 2, 1), cnn_pool=2,
                          image_dim=16, target_dim=8, gesture_dim=16, pose_dim=8, gru_size=16,
                          cnn_impl="direct")
    blocks = dataclasses.replace(direct, cnn_impl="space_to_depth")
    params = init_policy(jax.random.PRNGKey(0), direct)
    ks = jax.random.split(jax.random.PRNGKey(1), 2)
    obs = {"rgb": jax.random.uniform(ks[0], (3, 64, 64, 3)), "depth": jax.random.uniform(ks[1], (3, 64, 64, 1))}

    def features(cfg):
        return lambda p: jnp.concatenate([policy_mod.encode_branch(p, cfg, obs, n) for n in ("rgb", "depth")], -1)

    f_direct, f_blocks = features(direct)(params["encoder"]), features(blocks)(params["encoder"])
    assert float(jnp.max(f_direct)) > 0.1  # live features, not a trivially equal zero output
    np.testing.assert_allclose(f_blocks, f_direct, rtol=1e-5, atol=1e-5)
    g_direct = jax.grad(lambda p: jnp.sum(features(direct)(p) ** 2))(params["encoder"])
    g_blocks = jax.grad(lambda p: jnp.sum(features(blocks)(p) ** 2))(params["encoder"])
    for a, b in zip(jax.tree.leaves(g_blocks), jax.tree.leaves(g_direct)):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-4)
    with pytest.raises(ValueError, match="cnn_impl must be one of"):
        PolicyConfig(cnn_impl="winograd")


def test_auto_picks_space_to_depth_only_on_a_gpu(monkeypatch):
    assert PolicyConfig().cnn_impl == "auto"
    assert PolicyConfig(cnn_impl="direct").resolved_cnn_impl() == "direct"
    for backend, impl in (("gpu", "space_to_depth"), ("cpu", "direct")):
        monkeypatch.setattr(jax, "default_backend", lambda backend=backend: backend)
        assert PolicyConfig().resolved_cnn_impl() == impl
