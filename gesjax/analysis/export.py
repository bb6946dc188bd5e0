"""Compact exports of trained policies: ``config.json`` + ``checkpoints/params.npz`` holding only
the policy parameters as float16 (a full checkpoint also holds Adam moments and env states).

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
from gesjax.runs import read_config, write_json_atomic

#: Stored in the export's config so that a full checkpoint is never mistaken for it.
EXPORT_FORMAT = "gesjax-policy-float16"
STORAGE_DTYPE = np.float16


def export_record(cfg: TrainConfig) -> dict:
    """What an export must agree with: the run's shape-determining config and the format."""
    return {"format": EXPORT_FORMAT, **run_config_record(cfg)}


def to_storage(params, source: str = "params"):
    """The parameters as float16 numpy arrays; refuses NaN/Inf and values float16 cannot hold."""

    def convert(path, leaf):
        name, value = jax.tree_util.keystr(path), np.asarray(jax.device_get(leaf))
        if not np.all(np.isfinite(value)):
            raise CheckpointError(f"{source}: array {name} contains NaN or Inf")
        stored = value.astype(STORAGE_DTYPE)
        if not np.all(np.isfinite(stored)):
            raise CheckpointError(f"{source}: array {name} exceeds the float16 range "
                                  f"(max |value| {np.abs(value).max():.3g})")
        return stored

    return jax.tree_util.tree_map_with_path(convert, params)


def export_params(config: dict, params, out_dir: Path | str) -> Path:
    """Writes ``out_dir/config.json`` (``config``, a run's config.json dict) and
    ``out_dir/checkpoints/params.npz`` (``params`` as float16), both atomically."""
    from gesjax.analysis.loading import EXPORT_NAME

    out_dir = Path(out_dir)
    cfg = config_from_dict(config)
    stored = to_storage(params)
    path = out_dir / EXPORT_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(str(path), stored, export_record(cfg))
    write_json_atomic(out_dir / "config.json", config)
    return path


def export_run(run_dir: Path | str, out_dir: Path | str) -> Path:
    """Exports a run directory's (or another export's) policy to ``out_dir``."""
    from gesjax.analysis.loading import load_policy

    _, _, params, _ = load_policy(run_dir)
    return export_params(read_config(Path(run_dir)), params, out_dir)


def read_exported_params(path: Path | str, cfg: TrainConfig, policy):
    """float32 parameters of an export, checked against ``cfg`` and the policy's shapes."""
    template = jax.eval_shape(policy.init, jax.random.PRNGKey(0))
    stored = jax.tree.map(lambda s: jax.ShapeDtypeStruct(s.shape, STORAGE_DTYPE), template)
    params = load_checkpoint(str(path), stored, export_record(cfg))
    return jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), params)


def file_size_mb(path: Path | str) -> float:
    return Path(path).stat().st_size / 2 ** 20
