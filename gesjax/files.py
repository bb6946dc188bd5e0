"""Files that appear whole or not at all (written beside their target, then renamed over it),
and output directories checked for writing before any work is done."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gesjax.errors import OutputError


def jsonable(value: Any) -> Any:
    """``value`` as JSON can hold it: dataclasses and mappings as dicts, tuples as lists, numpy
    and JAX scalars as Python numbers, NaN and infinities as strings."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy / jax scalars
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _write_atomic(path: Path, write) -> None:
    """Call ``write(file)`` on a temporary file beside ``path``, then ``os.replace`` it there:
    a reader never sees half a file, and a failed write leaves the old one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to ``path`` atomically (``_write_atomic``)."""
    write_text_atomic(path, json.dumps(jsonable(obj), indent=2, sort_keys=True) + "\n")


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to ``path`` atomically (``_write_atomic``)."""
    _write_atomic(path, lambda f: f.write(text.encode()))


def write_npz_atomic(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Write a compressed npz of ``arrays`` to ``path`` atomically (``_write_atomic``)."""
    _write_atomic(path, lambda f: np.savez_compressed(f, **arrays))


def make_output_dir(path: Path | str, flag: str) -> Path:
    """Creates ``path`` (and its parents) now, so that a path that cannot be a writable
    directory (a file in the way, no permission) fails naming ``flag`` before any work rather
    than after."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{flag} {path}: cannot create it ({e.strerror}: {e.filename})") from None
    check_writable(path, flag)
    return path


def check_writable(directory: Path | str, flag: str, target: Path | str | None = None) -> None:
    """An OutputError naming ``flag`` (and ``target``, a path to be made in ``directory``)
    unless a file can be created in ``directory``: tried (and removed), since permission bits
    do not tell (a read-only mount, root, ACLs)."""
    try:
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as e:
        where = "" if target is None else f" in {directory}"
        raise OutputError(f"{flag} {target or directory}: cannot write there ({e.strerror}{where})") from None
