"""Run directories: naming, ``config.json``, and the ``metrics.jsonl`` / ``metrics.csv`` logs.

A run directory holds everything one training run writes::

    runs/{room_type}__{method}__{seed}__{YYYYmmdd-HHMMSS}/
        config.json        the full configuration, written once
        metrics.jsonl      one JSON object per logged chunk (the complete record)
        metrics.csv        the same rows with the first row's columns
        checkpoints/       written atomically by ``gesjax.ppo.checkpoint``
        eval/              the final evaluation tables

Metric names follow CleanRL's ``charts/...``, ``losses/...`` convention.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gesjax.errors import OutputError


def method_slug(method: str) -> str:
    """A method as it appears in file names: '+' becomes '-'."""
    return method.replace("+", "-")


def run_name(room_type: str, method: str, seed: int, when: float | None = None) -> str:
    """``{room_type}__{method}__{seed}__{time}`` (the method as ``method_slug``)."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when if when is not None else time.time()))
    return f"{room_type}__{method_slug(method)}__{seed}__{stamp}"


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: _jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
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
    write_text_atomic(path, json.dumps(_jsonable(obj), indent=2, sort_keys=True) + "\n")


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


def read_config(run_dir: Path) -> dict:
    """The run's ``config.json`` as a dict, or a clear error."""
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} is not a gesjax run directory: {path} is missing")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not valid JSON: {e}") from e


class MetricsLog:
    """Appends metric rows to ``metrics.jsonl`` and ``metrics.csv`` in a run directory.

    ``truncate_after(step)`` drops rows logged past a checkpoint, so that a resumed run
    does not log the same steps twice.
    """

    def __init__(self, run_dir: Path):
        self.jsonl_path = Path(run_dir) / "metrics.jsonl"
        self.csv_path = Path(run_dir) / "metrics.csv"
        self._columns: list[str] | None = None
        if self.csv_path.is_file():
            with open(self.csv_path, newline="") as f:
                header = next(csv.reader(f), None)
            self._columns = header or None

    def rows(self) -> list[dict]:
        """All rows logged so far (from the jsonl file)."""
        if not self.jsonl_path.is_file():
            return []
        with open(self.jsonl_path) as f:
            return [json.loads(line) for line in f if line.strip()]

    def truncate_after(self, step: int) -> None:
        """Keep only rows with ``row['step'] <= step`` (both files, rewritten atomically)."""
        kept = [r for r in self.rows() if r.get("step", 0) <= step]
        for path in (self.jsonl_path, self.csv_path):
            if path.exists():
                path.unlink()
        self._columns = None
        for row in kept:
            self.append(row)

    def append(self, row: Mapping[str, Any]) -> None:
        row = {k: _jsonable(v) for k, v in row.items()}
        with open(self.jsonl_path, "a") as f:
            f.write(json.dumps(row, sort_keys=True) + "\n")
        new_file = self._columns is None
        if new_file:
            # 'step' first, then the rest by name: the same order before and after a resume.
            self._columns = sorted(row, key=lambda k: (k != "step", k))
        with open(self.csv_path, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self._columns, extrasaction="ignore")
            if new_file:
                writer.writeheader()
            writer.writerow(row)


def format_duration(seconds: float) -> str:
    """``1h02m``, ``3m07s`` or ``12s``."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    if h:
        return f"{h}h{m:02d}m"
    if m:
        return f"{m}m{s:02d}s"
    return f"{s}s"
