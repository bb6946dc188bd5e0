"""Checkpoints of a whole training state as one .npz, written atomically and validated on load.

Every array leaf is stored under its pytree path; the run config is stored as JSON under
`__config__`. A save writes a temporary file in the target directory, fsyncs it and
os.replace()s it over the target, so a crash never leaves a half-written checkpoint.
"""

import json
import os
import tempfile

import jax
import numpy as np

from gesjax.errors import UserError

CONFIG_KEY = "__config__"
KEY_IMPL_PREFIX = "__key_impl__"
#: How a save's temporary file is named (beside its target) until it replaces the target.
TMP_PREFIX = ".tmp_ckpt_"


class CheckpointError(ValueError, UserError):
    """A checkpoint file is missing, corrupt, non-finite or does not fit the run."""


def _leaves_with_names(tree):
    flat, treedef = jax.tree_util.tree_flatten_with_path(tree)
    return [(jax.tree_util.keystr(path), leaf) for path, leaf in flat], treedef


def _is_key(x) -> bool:
    return hasattr(x, "dtype") and jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)


def _canonical(config: dict) -> dict:
    return json.loads(json.dumps(config, sort_keys=True, default=str))


def host_array(leaf) -> np.ndarray:
    """The full value of a (possibly multi-host sharded) array on this host."""
    if jax.process_count() > 1 and isinstance(leaf, jax.Array) and not leaf.is_fully_addressable:
        from jax.experimental import multihost_utils
        return np.asarray(multihost_utils.process_allgather(leaf, tiled=True))
    return np.asarray(jax.device_get(leaf))


def save_checkpoint(path: str, state, config: dict, compress: bool = False) -> None:
    """Write `state` (any pytree of arrays) and `config` (JSON-able dict) to `path` atomically
    (`compress`: a deflated npz, which `load_checkpoint` reads the same way).

    In a multi-host run every process must call it (arrays are gathered); process 0 writes."""
    arrays = {}
    for name, leaf in _leaves_with_names(state)[0]:
        if _is_key(leaf):
            arrays[KEY_IMPL_PREFIX + name] = np.frombuffer(str(jax.random.key_impl(leaf)).encode(), np.uint8)
            leaf = jax.random.key_data(leaf)
        arrays[name] = host_array(leaf)
    if jax.process_index() != 0:
        return
    arrays[CONFIG_KEY] = np.frombuffer(json.dumps(_canonical(config), sort_keys=True).encode(), np.uint8)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=".npz", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            (np.savez_compressed if compress else np.savez)(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    dir_fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def remove_stale_saves(directory: str) -> list[str]:
    """Delete the temporary files of saves into ``directory`` that never finished (a process
    killed mid-save leaves one); call it only where no save is running. Returns their paths."""
    if not os.path.isdir(directory):
        return []
    stale = [os.path.join(directory, n) for n in sorted(os.listdir(directory)) if n.startswith(TMP_PREFIX)]
    for path in stale:
        os.unlink(path)
    return stale


def read_config(path: str) -> dict:
    """The config stored in a checkpoint."""
    return json.loads(_open(path)[CONFIG_KEY].tobytes().decode())


def _open(path: str) -> dict:
    if not os.path.exists(path):
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except Exception as e:  # zipfile.BadZipFile, ValueError, EOFError, OSError ...
        raise CheckpointError(f"checkpoint {path} is corrupt or not an .npz file ({type(e).__name__}: {e})") from e
    if CONFIG_KEY not in arrays:
        raise CheckpointError(f"checkpoint {path} has no stored config ({CONFIG_KEY}); not a gesjax checkpoint")
    return arrays


def load_checkpoint(path: str, template, config: dict | None = None, may_differ: tuple[str, ...] = ()):
    """Read `path` into the structure, shapes, dtypes and shardings of `template`.

    Raises CheckpointError naming the file and the problem: missing or corrupt file, a config
    that differs from `config` (when given; keys of ``may_differ``, dotted as ``ppo.total_steps``,
    may differ), a missing array, a shape/dtype mismatch, NaN/Inf.
    """
    arrays = _open(path)
    if config is not None:
        try:
            stored = _without(json.loads(arrays[CONFIG_KEY].tobytes().decode()), may_differ)
        except (UnicodeDecodeError, ValueError) as e:
            raise CheckpointError(f"checkpoint {path}: its stored config is not JSON ({e})") from None
        expected = _without(_canonical(config), may_differ)
        if stored != expected:
            raise CheckpointError(f"checkpoint {path} was written with a different config: "
                                  f"{config_diff(stored, expected)}")
    named, treedef = _leaves_with_names(template)
    leaves = []
    for name, ref in named:
        if name not in arrays:
            raise CheckpointError(f"checkpoint {path} lacks array {name}")
        value = arrays[name]
        ref_data = jax.random.key_data(ref) if _is_key(ref) else ref
        if value.shape != tuple(ref_data.shape) or value.dtype != ref_data.dtype:
            raise CheckpointError(f"checkpoint {path}: array {name} is {value.dtype}{list(value.shape)}, "
                                  f"the run expects {ref_data.dtype}{list(ref_data.shape)}")
        if np.issubdtype(value.dtype, np.inexact) and not np.all(np.isfinite(value)):
            raise CheckpointError(f"checkpoint {path}: array {name} contains NaN or Inf")
        if _is_key(ref):
            leaves.append(jax.random.wrap_key_data(value, impl=jax.random.key_impl(ref)))
        else:
            leaves.append(jax.device_put(value, getattr(ref, "sharding", None)))
    return jax.tree_util.tree_unflatten(treedef, leaves)


def _without(config, keys: tuple[str, ...]):
    """``config`` (a JSON dict) without the dotted ``keys``."""
    if not isinstance(config, dict):
        return config
    out = dict(config)
    for key in keys:
        head, _, rest = key.partition(".")
        if head not in out:
            continue
        if rest:
            out[head] = _without(out[head], (rest,))
        else:
            del out[head]
    return out


def config_diff(stored: dict, expected: dict, against: str = "run", prefix: str = "") -> str:
    """Every key on which a checkpoint's stored config and the expected one differ (nested
    dicts key by key; a key missing on one side is ``<absent>``), as one line."""
    diffs = []
    for k in sorted(set(stored) | set(expected)):
        a, b = stored.get(k, "<absent>"), expected.get(k, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            sub = config_diff(a, b, against, prefix + k + ".")
            if sub:
                diffs.append(sub)
        elif a != b:
            diffs.append(f"{prefix}{k}: checkpoint {a!r} vs {against} {b!r}")
    return "; ".join(diffs)
