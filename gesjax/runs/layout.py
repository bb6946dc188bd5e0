"""The run-directory layout: naming, ``config.json``, checkpoints, the ``metrics.jsonl`` /
``metrics.csv`` logs, and atomic writes of the files in it.

A run directory holds everything one training run writes::

    runs/{room_type}__{method}__{seed}__{YYYYmmdd-HHMMSS}/
        config.json        the full configuration, written once
        metrics.jsonl      one JSON object per logged chunk (the complete record)
        metrics.csv        the same rows with the first row's columns
        checkpoints/latest.npz  the whole training state (``gesjax.ppo.checkpoint``, atomic)
        eval/              the final evaluation tables

An export (``gesjax.runs.export``) holds ``config.json`` and ``checkpoints/params.npz``
(only the policy parameters).

Metric names follow CleanRL's ``charts/...``, ``losses/...`` convention.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Any, Mapping

from gesjax.errors import UserError
from gesjax.files import jsonable

#: Where a run dir keeps its checkpoints (and an export its parameters).
CHECKPOINT_DIR = "checkpoints"
CHECKPOINT_NAME = f"{CHECKPOINT_DIR}/latest.npz"
EXPORT_NAME = f"{CHECKPOINT_DIR}/params.npz"


class RunLoadError(ValueError, UserError):
    """A run directory or export that cannot be read (the message names the file)."""


def stopped_before_first_checkpoint(run_dir: Path) -> bool:
    """True for a run dir that was started (config.json) but holds no checkpoint: it cannot be
    resumed (a run stopped during compile or before its first checkpoint)."""
    return (run_dir / "config.json").is_file() and not (run_dir / CHECKPOINT_NAME).is_file()


def checkpoint_of(run_dir: Path) -> Path:
    """The run's full checkpoint if it has one, else its exported parameters."""
    run_dir = Path(run_dir)
    for name in (CHECKPOINT_NAME, EXPORT_NAME):
        if (run_dir / name).is_file():
            return run_dir / name
    raise RunLoadError(f"{run_dir}: neither {CHECKPOINT_NAME} (a training run) nor {EXPORT_NAME} "
                       "(an export) is there")


def method_slug(method: str) -> str:
    """A method as it appears in file names: '+' becomes '-'."""
    return method.replace("+", "-")


def run_name(room_type: str, method: str, seed: int, when: float | None = None) -> str:
    """``{room_type}__{method}__{seed}__{time}`` (the method as ``method_slug``)."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when if when is not None else time.time()))
    return f"{room_type}__{method_slug(method)}__{seed}__{stamp}"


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
        row = {k: jsonable(v) for k, v in row.items()}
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
