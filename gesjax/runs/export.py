"""Compact exports of trained policies: ``config.json`` + ``checkpoints/params.npz`` holding only
the policy parameters (a full checkpoint also holds Adam moments and env states), as float16
(``precision="float16"``, the default) or, half that size again, as int8 (``"int8"``: every
matrix and kernel as symmetric int8 with one float32 scale per output column, deflated;
vectors stay float16). Reading an export gives float32 parameters either way; the policy is
read back and exported from run dirs by ``gesjax.runs.policies``.

The npz is written by ``gesjax.ppo.checkpoint.save_checkpoint`` (atomic, each array under its
pytree path, the config under ``__config__``) and read back by ``load_checkpoint``, which
names the file and the array on a missing array, a shape or dtype mismatch or NaN/Inf.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.experiment import TrainConfig, config_from_dict, run_config_record
from gesjax.ppo.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from gesjax.ppo.checkpoint import read_config as read_checkpoint_config
from gesjax.files import write_json_atomic
from gesjax.runs.layout import EXPORT_NAME
from gesjax.staging import check_target, refuse_foreign, staged

#: Stored in the export's config so that a full checkpoint is never mistaken for one.
FORMATS = {"float16": "gesjax-policy-float16", "int8": "gesjax-policy-int8"}
EXPORT_FORMAT = FORMATS["float16"]
STORAGE_DTYPE = np.float16


def export_record(cfg: TrainConfig, precision: str = "float16") -> dict:
    """What an export must agree with: the run's shape-determining config and the format."""
    return {"format": FORMATS[precision], **run_config_record(cfg)}


def is_quantized(shape) -> bool:
    """int8 exports quantize the parameters with two or more axes (matrices, conv kernels)."""
    return len(shape) >= 2


def quantize_int8(value: np.ndarray) -> dict:
    """``{"q": int8 like value, "scale": float32[last axis]}``, value ≈ q * scale, each output
    column (last axis) scaled so that its largest magnitude is 127."""
    flat = value.reshape(-1, value.shape[-1]).astype(np.float32)
    scale = np.abs(flat).max(axis=0) / 127.0
    scale = np.where(scale > 0, scale, 1.0).astype(np.float32)
    q = np.clip(np.round(flat / scale), -127, 127).astype(np.int8)
    return {"q": q.reshape(value.shape), "scale": scale}


def dequantize(stored) -> jax.Array:
    """float32 parameters from a stored leaf: a ``quantize_int8`` dict or a float16 array."""
    if isinstance(stored, dict):
        return jnp.asarray(stored["q"], jnp.float32) * jnp.asarray(stored["scale"])
    return jnp.asarray(stored, jnp.float32)


def to_storage(params, source: str = "params", precision: str = "float16"):
    """The parameters as float16 numpy arrays (``int8``: matrices as ``quantize_int8`` dicts);
    refuses NaN/Inf and values float16 cannot hold."""
    if precision not in FORMATS:
        raise ValueError(f"export precision must be one of {', '.join(FORMATS)}, got {precision!r}")

    def convert(path, leaf):
        name, value = jax.tree_util.keystr(path), np.asarray(jax.device_get(leaf))
        if not np.all(np.isfinite(value)):
            raise CheckpointError(f"{source}: array {name} contains NaN or Inf")
        if precision == "int8" and is_quantized(value.shape):
            return quantize_int8(value)
        with np.errstate(over="ignore"):  # an overflow is the error raised next, not a warning
            stored = value.astype(STORAGE_DTYPE)
        if not np.all(np.isfinite(stored)):
            raise CheckpointError(f"{source}: array {name} exceeds the float16 range "
                                  f"(max |value| {np.abs(value).max():.3g})")
        return stored

    return jax.tree_util.tree_map_with_path(convert, params)


def check_export_dir(out_dir: Path | str, flag: str = "--out") -> Path:
    """``out_dir`` if an export may be written there: new, empty or an earlier export (never
    a training run or anything else), and writable."""
    refuse_foreign(out_dir, {"config.json", EXPORT_NAME}, "an export", flag)
    return check_target(out_dir, flag)


def export_params(config: dict, params, out_dir: Path | str, precision: str = "float16",
                  flag: str = "--out") -> Path:
    """Writes ``out_dir/config.json`` (``config``, a run's config.json dict) and
    ``out_dir/checkpoints/params.npz`` (``params`` at ``precision``), both or neither
    (``staged``); ``out_dir`` must pass ``check_export_dir`` (``flag`` names it)."""
    out_dir = check_export_dir(out_dir, flag)
    cfg = config_from_dict(config)
    stored = to_storage(params, precision=precision)
    with staged(out_dir, flag) as staging:
        save_checkpoint(str(staging / EXPORT_NAME), stored, export_record(cfg, precision),
                        compress=precision == "int8")
        write_json_atomic(staging / "config.json", config)
    return out_dir / EXPORT_NAME


def stored_template(template, precision: str):
    """The shapes and dtypes an export of ``precision`` stores for a policy's ``template``."""
    def leaf(s):
        if precision == "int8" and is_quantized(s.shape):
            return {"q": jax.ShapeDtypeStruct(s.shape, np.int8),
                    "scale": jax.ShapeDtypeStruct(s.shape[-1:], np.float32)}
        return jax.ShapeDtypeStruct(s.shape, STORAGE_DTYPE)
    return jax.tree.map(leaf, template)


def read_exported_params(path: Path | str, cfg: TrainConfig, policy):
    """float32 parameters of an export (either precision), checked against ``cfg`` and the
    policy's shapes."""
    stored_format = read_checkpoint_config(str(path)).get("format")
    precision = next((p for p, f in FORMATS.items() if f == stored_format), None)
    if precision is None:
        raise CheckpointError(f"export {path}: unknown format {stored_format!r}; expected one of "
                              f"{', '.join(FORMATS.values())}")
    template = jax.eval_shape(policy.init, jax.random.PRNGKey(0))
    stored = load_checkpoint(str(path), stored_template(template, precision), export_record(cfg, precision))
    return jax.tree.map(dequantize, stored, is_leaf=lambda x: isinstance(x, dict) and set(x) == {"q", "scale"})


def file_size_mb(path: Path | str) -> float:
    return Path(path).stat().st_size / 2 ** 20
