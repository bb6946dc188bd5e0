"""The Ges-THOR policy: RGB and depth CNNs, target embedding, gesture encoder, human-pose MLP,
collision input, concatenation, GRU, actor (4 logits) and critic.

``PolicyConfig.image_encoder="rgbd"`` swaps the two image CNNs for one CNN over the four stacked
RGB-D channels (a faster learner, not the original's structure; the GRU input keeps its width).

Every method (baseline, referencing, intervention) uses this one architecture; an input the
method does not have is fed as zeros by the env. Observations are a dict with keys
rgb float[N, H, W, 3], depth float[N, H, W, 1], target int[N], gesture float[N, 100, 95],
human_pose float[N, 4], collision float[N] (after the learner's `expand_obs` hook).
"""

import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp

from gesjax import machine
from gesjax.nn.layers import (adaptive_avg_pool2d, conv1d, conv1d_init, conv2d, conv2d_init,
                              conv2d_space_to_depth, dense, dense_init, embed, embedding_init)
from gesjax.nn.precision import compute_dtype
from gesjax.nn.recurrent import RecurrentPolicy

OBS_KEYS = ("rgb", "depth", "target", "gesture", "human_pose", "collision")
GESTURE_ENCODERS = ("flatten", "temporal")
CNN_IMPLS = ("auto", "direct", "space_to_depth")
IMAGE_ENCODERS = ("separate", "rgbd")


@dataclass(frozen=True)
class PolicyConfig:
    """Sizes of the Ges-THOR policy (defaults: Nature-style CNNs, GRU(512))."""

    num_actions: int = 4
    num_categories: int = 38
    gesture_frames: int = 100
    gesture_channels: int = 95
    cnn_channels: tuple[int, ...] = (32, 64, 64)   # per conv layer, SAME padding, ReLU
    cnn_kernels: tuple[int, ...] = (8, 4, 3)
    cnn_strides: tuple[int, ...] = (4, 2, 1)
    cnn_pool: int = 4                              # adaptive average pool to cnn_pool x cnn_pool
    # How a strided conv layer whose kernel is a multiple of its stride is computed: "direct"
    # (one strided convolution), "space_to_depth" (the same weights over s x s blocks at
    # stride 1, see layers.conv2d_space_to_depth) or "auto" (the faster on the backend, see
    # resolved_cnn_impl); the same function every way.
    cnn_impl: str = "auto"
    image_dim: int = 256                           # each of the RGB and depth features
    # "separate": an RGB CNN and a depth CNN (the original's structure); "rgbd": one CNN over the
    # 4 stacked channels, whose output is 2 * image_dim wide, so the rest of the net is unchanged.
    image_encoder: str = "separate"
    target_dim: int = 32
    gesture_encoder: str = "flatten"               # "flatten" (Linear 9500->gesture_dim) or "temporal"
    gesture_dim: int = 512
    # True: the encoder subtracts a fixed mean gesture (params["encoder"]["gesture"]["mean"],
    # never trained) from every shown gesture and learns the response to "a gesture is shown"
    # as its own vector ("shown"), so Adam's steps on the input weights no longer all push
    # along the pose that every gesture shares (see _gesture).
    centre_gestures: bool = False
    temporal_channels: tuple[int, ...] = (64, 64)  # conv1d layers over time (kernel 5, stride 2)
    temporal_kernel: int = 5
    pose_dim: int = 32
    gru_size: int = 512
    head_hidden: int = 0                           # >0: a ReLU layer of this width in actor and critic
    compute_dtype: str = "float32"                 # "float32" or "bfloat16" (params stay float32)

    def __post_init__(self):
        if self.gesture_encoder not in GESTURE_ENCODERS:
            raise ValueError(f"PolicyConfig.gesture_encoder must be one of {GESTURE_ENCODERS}, "
                             f"got {self.gesture_encoder!r}")
        if not (len(self.cnn_channels) == len(self.cnn_kernels) == len(self.cnn_strides)) or not self.cnn_channels:
            raise ValueError("PolicyConfig: cnn_channels, cnn_kernels and cnn_strides must be non-empty "
                             f"and of equal length, got {self.cnn_channels}, {self.cnn_kernels}, {self.cnn_strides}")
        if self.image_encoder not in IMAGE_ENCODERS:
            raise ValueError(f"PolicyConfig.image_encoder must be one of {IMAGE_ENCODERS}, "
                             f"got {self.image_encoder!r}")
        if self.cnn_impl not in CNN_IMPLS:
            raise ValueError(f"PolicyConfig.cnn_impl must be one of {CNN_IMPLS}, got {self.cnn_impl!r}")
        compute_dtype(self.compute_dtype)

    def resolved_cnn_impl(self) -> str:
        """``cnn_impl``, with "auto" resolved for the default JAX backend
        (``gesjax.machine.DEFAULTS``: space-to-depth on a GPU, direct elsewhere)."""
        if self.cnn_impl != "auto":
            return self.cnn_impl
        return machine.default("cnn_impl")

    @property
    def min_resolution(self) -> int:
        """The smallest image side the CNN accepts (its total stride times the pool grid)."""
        return math.prod(self.cnn_strides) * self.cnn_pool

    @property
    def feature_dim(self) -> int:
        return 2 * self.image_dim + self.target_dim + self.gesture_dim + self.pose_dim + 1


def _init_cnn(key, cfg: PolicyConfig, in_ch: int, out_dim: int) -> dict:
    keys = jax.random.split(key, len(cfg.cnn_channels) + 1)
    chans = (in_ch,) + tuple(cfg.cnn_channels)
    convs = [conv2d_init(k, i, o, kern) for k, i, o, kern in zip(keys, chans[:-1], chans[1:], cfg.cnn_kernels)]
    flat = chans[-1] * cfg.cnn_pool * cfg.cnn_pool
    return {"convs": convs, "out": dense_init(keys[-1], flat, out_dim)}


def _check_image(x: jax.Array, name: str, channels: int) -> None:
    if x.ndim != 4 or x.shape[-1] != channels:
        raise ValueError(f"policy input {name!r} must be [N, H, W, {channels}] (channels-last), got {x.shape}")


def _cnn(params: dict, cfg: PolicyConfig, x: jax.Array, name: str, channels: int) -> jax.Array:
    _check_image(x, name, channels)
    if min(x.shape[1:3]) < cfg.min_resolution:
        raise ValueError(f"policy input {name!r} is {x.shape[1]}x{x.shape[2]}; this CNN needs at least "
                         f"{cfg.min_resolution}x{cfg.min_resolution}")
    dt = compute_dtype(cfg.compute_dtype)
    x = x.astype(jnp.float32)
    blocks = cfg.resolved_cnn_impl() == "space_to_depth"
    for layer, stride, kernel in zip(params["convs"], cfg.cnn_strides, cfg.cnn_kernels):
        if blocks and stride > 1 and kernel % stride == 0:
            x = jax.nn.relu(conv2d_space_to_depth(layer, x, stride, dt))
        else:
            x = jax.nn.relu(conv2d(layer, x, stride, "SAME", dt))
    x = adaptive_avg_pool2d(x, (cfg.cnn_pool, cfg.cnn_pool))
    return jax.nn.relu(dense(params["out"], x.reshape(x.shape[0], -1), dt))


def _init_gesture(key, cfg: PolicyConfig, gesture_mean=None) -> dict:
    if cfg.gesture_encoder == "flatten":
        params = {"out": dense_init(key, cfg.gesture_frames * cfg.gesture_channels, cfg.gesture_dim)}
    else:
        keys = jax.random.split(key, len(cfg.temporal_channels) + 1)
        chans = (cfg.gesture_channels,) + tuple(cfg.temporal_channels)
        convs = [conv1d_init(k, i, o, cfg.temporal_kernel) for k, i, o in zip(keys, chans[:-1], chans[1:])]
        params = {"convs": convs, "out": dense_init(keys[-1], 2 * chans[-1], cfg.gesture_dim)}
    if cfg.centre_gestures:
        shape = (cfg.gesture_frames, cfg.gesture_channels)
        mean = jnp.zeros(shape, jnp.float32) if gesture_mean is None else jnp.asarray(gesture_mean, jnp.float32)
        if mean.shape != shape:
            raise ValueError(f"gesture_mean must be {list(shape)}, got {list(mean.shape)}")
        params.update(mean=mean, shown=jnp.zeros((cfg.gesture_dim,), jnp.float32))
    return params


def _gesture(params: dict, cfg: PolicyConfig, g: jax.Array) -> jax.Array:
    expected = (cfg.gesture_frames, cfg.gesture_channels)
    if g.ndim != 3 or g.shape[1:] != expected:
        raise ValueError(f"policy input 'gesture' must be [N, {expected[0]}, {expected[1]}], got {g.shape}")
    dt = compute_dtype(cfg.compute_dtype)
    g = g.astype(jnp.float32)
    shown = None
    if cfg.centre_gestures:
        # An absent gesture is all zeros and stays so; a shown one loses the shared mean, whose
        # effect is the learned vector "shown" instead of a direction of the input weights.
        shown = jnp.any(g != 0, axis=(1, 2)).astype(jnp.float32)[:, None]
        g = g - shown[:, :, None] * jax.lax.stop_gradient(params["mean"])
    if cfg.gesture_encoder == "flatten":
        z = dense(params["out"], g.reshape(g.shape[0], -1), dt)
    else:
        for layer in params["convs"]:
            g = jax.nn.relu(conv1d(layer, g, 2, "SAME", dt))
        pooled = jnp.concatenate([jnp.mean(g, axis=1), jnp.max(g, axis=1)], axis=-1)
        z = dense(params["out"], pooled, dt)
    if shown is not None:
        z = z + shown * params["shown"].astype(z.dtype)
    return jax.nn.relu(z)


def _init_encoder(key, cfg: PolicyConfig, gesture_mean=None) -> dict:
    k_rgb, k_depth, k_target, k_gesture, k_pose1, k_pose2 = jax.random.split(key, 6)
    if cfg.image_encoder == "rgbd":
        images = {"rgbd": _init_cnn(k_rgb, cfg, 4, 2 * cfg.image_dim)}
    else:
        images = {"rgb": _init_cnn(k_rgb, cfg, 3, cfg.image_dim), "depth": _init_cnn(k_depth, cfg, 1, cfg.image_dim)}
    return {
        **images,
        "target": embedding_init(k_target, cfg.num_categories, cfg.target_dim),
        "gesture": _init_gesture(k_gesture, cfg, gesture_mean),
        "pose": [dense_init(k_pose1, 4, cfg.pose_dim), dense_init(k_pose2, cfg.pose_dim, cfg.pose_dim)],
    }


#: The encoder's input branches, in the order their features are concatenated (the collision
#: flag follows them, as is); each is also the key of its parameters in params["encoder"].
BRANCHES = ("rgb", "depth", "target", "gesture", "pose")
#: The branches with image_encoder="rgbd": one CNN in place of the RGB and depth ones.
RGBD_BRANCHES = ("rgbd", "target", "gesture", "pose")


def branches(cfg: PolicyConfig) -> tuple[str, ...]:
    """The encoder branches of `cfg`, in their concatenation order."""
    return RGBD_BRANCHES if cfg.image_encoder == "rgbd" else BRANCHES


def encode_branch(params: dict, cfg: PolicyConfig, obs: dict, name: str) -> jax.Array:
    """float32[N, d]: one input branch's features, ``params`` the encoder's parameters."""
    if name == "rgb":
        return _cnn(params["rgb"], cfg, obs["rgb"], "rgb", 3)
    if name == "depth":
        return _cnn(params["depth"], cfg, obs["depth"], "depth", 1)
    if name == "rgbd":
        _check_image(obs["rgb"], "rgb", 3)
        _check_image(obs["depth"], "depth", 1)
        stacked = jnp.concatenate([obs["rgb"].astype(jnp.float32), obs["depth"].astype(jnp.float32)], axis=-1)
        return _cnn(params["rgbd"], cfg, stacked, "rgb+depth", 4)
    if name == "target":
        return embed(params["target"], obs["target"])
    if name == "gesture":
        return _gesture(params["gesture"], cfg, obs["gesture"])
    if name == "pose":
        pose = jnp.asarray(obs["human_pose"], jnp.float32)
        if pose.ndim != 2 or pose.shape[1] != 4:
            raise ValueError(f"policy input 'human_pose' must be [N, 4], got {pose.shape}")
        for layer in params["pose"]:
            pose = jax.nn.relu(dense(layer, pose, compute_dtype(cfg.compute_dtype)))
        return pose
    raise ValueError(f"unknown encoder branch {name!r}; expected one of {BRANCHES + RGBD_BRANCHES[:1]}")


#: The observation entries whose branch reads that entry alone (so ``encode_input`` can take it).
PRE_ENCODABLE = ("target", "gesture")


def encode_input(params: dict, cfg: PolicyConfig, name: str, x: jax.Array) -> jax.Array:
    """float32[M, d]: observation entry ``name`` (rows [M, ...]) through its own branch, as
    ``_encode`` would; what it accepts in place of the entry as obs["encoded"][name]."""
    if name not in PRE_ENCODABLE:
        raise ValueError(f"policy input {name!r} cannot be encoded apart; expected one of {PRE_ENCODABLE}")
    return encode_branch(params, cfg, {name: x}, name)


def _encode(params: dict, cfg: PolicyConfig, obs: dict) -> jax.Array:
    encoded = obs.get("encoded", {})
    missing = [k for k in OBS_KEYS if k not in obs and k not in encoded]
    if missing:
        raise KeyError(f"policy observation lacks {missing} (has {sorted(obs)}); did expand_obs run?")
    collision = jnp.asarray(obs["collision"], jnp.float32).reshape(-1, 1)
    features = [encoded[name] if name in encoded else encode_branch(params, cfg, obs, name)
                for name in branches(cfg)]
    return jnp.concatenate(features + [collision], axis=-1)


def make_policy(cfg: PolicyConfig, gesture_mean=None) -> RecurrentPolicy:
    """The Ges-THOR recurrent actor-critic for `cfg`. ``gesture_mean`` float32[100, 95]: the
    mean shown gesture that ``cfg.centre_gestures`` subtracts (its init value; None: zeros,
    as when loading a checkpoint, which holds the mean it trained with)."""
    return RecurrentPolicy(
        init_encoder=lambda key: _init_encoder(key, cfg, gesture_mean),
        encode=lambda params, obs: _encode(params, cfg, obs),
        feature_dim=cfg.feature_dim,
        gru_size=cfg.gru_size,
        num_actions=cfg.num_actions,
        dtype=compute_dtype(cfg.compute_dtype),
        head_hidden=cfg.head_hidden,
        encode_input=lambda params, name, x: encode_input(params, cfg, name, x),
    )


def init_policy(key: jax.Array, cfg: PolicyConfig) -> dict:
    """Fresh Ges-THOR policy parameters (a dict pytree of float32 arrays), built in one jit."""
    return jax.jit(make_policy(cfg).init)(key)


def initial_hidden(batch: int, cfg: PolicyConfig = PolicyConfig()) -> jax.Array:
    """Zero GRU state float32[batch, cfg.gru_size]."""
    return make_policy(cfg).initial_hidden(batch)


def apply_sequence(params: dict, cfg: PolicyConfig, h: jax.Array, obs: dict, resets: jax.Array):
    """(h_last, logits [T, B, 4], values [T, B]) for obs leaves [T, B, ...]; see RecurrentPolicy."""
    return make_policy(cfg).apply_sequence(params, h, obs, resets)


def apply_step(params: dict, cfg: PolicyConfig, h: jax.Array, obs: dict, reset: jax.Array):
    """(h', logits [B, 4], value [B]) for one step of a batch; see RecurrentPolicy."""
    return make_policy(cfg).apply_step(params, h, obs, reset)
