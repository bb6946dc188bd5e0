"""Experiment trackers: where a training run's metric rows go besides ``metrics.jsonl``.

``make_tracker(kind, run_dir)`` gives an object with ``log(step, metrics)`` and ``close()``.
"tensorboard" writes TensorBoard event files under ``run_dir/tensorboard/``, one scalar per
numeric metric under the row's own name (CleanRL's ``charts/...`` and ``losses/...``); it
needs the ``track`` extra (tensorboardX). "none" keeps nothing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Protocol

import numpy as np

from gesjax.errors import UserError

TRACKERS = ("none", "tensorboard")
#: Where the TensorBoard tracker writes, inside a run directory.
TENSORBOARD_DIR = "tensorboard"


class Tracker(Protocol):
    def log(self, step: int, metrics: Mapping[str, float]) -> None: ...

    def close(self) -> None: ...


class NoTracker:
    """Keeps nothing (``--track none``)."""

    def log(self, step: int, metrics: Mapping[str, float]) -> None:
        pass

    def close(self) -> None:
        pass


def scalars(metrics: Mapping[str, object]) -> dict[str, float]:
    """The entries of a metrics row that are single numbers (Python, NumPy or JAX scalars;
    bools, strings and arrays left out), as floats; ``step`` too is left out: it is the x
    axis, not a curve."""
    out = {}
    for name, value in metrics.items():
        if name == "step" or isinstance(value, (str, bytes)):
            continue
        array = np.asarray(value)
        if array.ndim == 0 and array.dtype.kind in "fiu":
            out[name] = float(array)
    return out


class TensorBoardTracker:
    """Writes each row's numbers as TensorBoard scalars at ``step`` (env steps)."""

    def __init__(self, run_dir: Path | str):
        try:
            from tensorboardX import SummaryWriter
        except ImportError:
            raise UserError('--track tensorboard needs tensorboardX: pip install "gesjax[track]"') from None
        self.log_dir = Path(run_dir) / TENSORBOARD_DIR
        self.writer = SummaryWriter(logdir=str(self.log_dir))

    def log(self, step: int, metrics: Mapping[str, float]) -> None:
        for name, value in scalars(metrics).items():
            self.writer.add_scalar(name, value, global_step=int(step))
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


def make_tracker(kind: str, run_dir: Path | str) -> Tracker:
    """The tracker ``kind`` (one of TRACKERS) of the run in ``run_dir``."""
    if kind == "none":
        return NoTracker()
    if kind == "tensorboard":
        return TensorBoardTracker(run_dir)
    raise UserError(f"--track: unknown tracker {kind!r}; expected one of {', '.join(TRACKERS)}")
