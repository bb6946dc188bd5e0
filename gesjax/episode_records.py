"""Per-episode evaluation records: ``episodes.npz`` beside a run's ``results.json``.

A room's SR is an average over scenes and episodes; the records keep what each run did in
each saved episode, so that runs compare scene by scene and episode by episode. The sets are
fixed: row i of a split is the same saved episode in every run evaluated with the same
``episodes_per_scene``, so the rows of two runs (two methods, or two seeds) pair up directly.

Arrays (N episodes, splits one after another in the order evaluated):

    split    str[N]           train / val / test
    scene    str[N]           the scene's name
    success  uint8[N, 4]      success within the first 1, 2, 3 and unlimited stops
    spl      float16[N, 4]    SPL for the same stop limits
    shortest_path, path_length, final_geodesic   float32[N] (metres)
    collisions, stops, steps                     int16[N]
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from gesjax.evaluation import stop_limit_arrays
from gesjax.report import STOP_LIMITS, summarize
from gesjax.files import write_npz_atomic
from gesjax.statistics import paired_difference

FILE_NAME = "episodes.npz"
LENGTHS = ("shortest_path", "path_length", "final_geodesic")
COUNTS = ("collisions", "stops", "steps")
KEYS = ("split", "scene", "success", "spl") + LENGTHS + COUNTS


def from_metrics(metrics_by_split: Mapping[str, Mapping[str, np.ndarray]],
                 scene_names: Sequence[str]) -> dict[str, np.ndarray]:
    """The records of an evaluator's per-episode metrics (``SplitsEvaluator.episode_metrics``:
    ``{split: metrics}``, ``scene`` indexing ``scene_names``)."""
    names = np.asarray(scene_names, dtype=str)
    parts = []
    for split, m in metrics_by_split.items():
        success, spl = stop_limit_arrays(m)
        n = len(success)
        part = {"split": np.full(n, split), "scene": names[np.asarray(m["scene"])],
                "success": success.astype(np.uint8), "spl": spl.astype(np.float16)}
        part.update({k: np.asarray(m[k], np.float32) for k in LENGTHS})
        part.update({k: np.rint(np.asarray(m[k])).astype(np.int16) for k in COUNTS})
        parts.append(part)
    if not parts:
        raise ValueError("no splits to record")
    return {k: np.concatenate([p[k] for p in parts]) for k in KEYS}


def write(path: Path, records: Mapping[str, np.ndarray]) -> None:
    write_npz_atomic(path, {k: records[k] for k in KEYS})


def read(path: Path) -> dict[str, np.ndarray]:
    """The records of ``path``; a file without every array, or of uneven lengths, is refused by name."""
    with np.load(path) as z:
        missing = [k for k in KEYS if k not in z.files]
        if missing:
            raise ValueError(f"{path}: not an episode record file (missing {', '.join(missing)})")
        records = {k: z[k] for k in KEYS}
    if len({len(v) for v in records.values()}) != 1:
        raise ValueError(f"{path}: its arrays hold different numbers of episodes")
    return records


def of_split(records: Mapping[str, np.ndarray], split: str) -> dict[str, np.ndarray]:
    """The rows of one split (order kept); a split that was not evaluated is an error."""
    rows = records["split"] == split
    if not rows.any():
        raise ValueError(f"no episodes of split {split!r} in these records "
                         f"(splits: {', '.join(dict.fromkeys(records['split'].tolist()))})")
    return {k: v[rows] for k, v in records.items()}


def concatenate(parts: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """One record set of several, rows in the order given (e.g. one room's after another)."""
    if not parts:
        raise ValueError("no records to concatenate")
    return {k: np.concatenate([p[k] for p in parts]) for k in KEYS}


def per_scene(records: Mapping[str, np.ndarray], split: str) -> dict:
    """``{scene: {limit: {"SR", "SPL", "episodes"}}}`` of one split (percentages), scenes in
    the order they first appear."""
    rows = of_split(records, split)
    names = list(dict.fromkeys(rows["scene"].tolist()))
    position = {name: i for i, name in enumerate(names)}
    index = np.array([position[name] for name in rows["scene"].tolist()])
    out = summarize(index, rows["success"], rows["spl"].astype(np.float64), names)
    del out["average"]
    return out


def paired(runs: Sequence[Mapping[str, np.ndarray]], references: Sequence[Mapping[str, np.ndarray]],
           split: str, seed: int = 0) -> dict:
    """Paired differences (percentage points, bootstrap 95% CI over episodes) of ``runs`` from
    ``references`` on the same episodes of ``split``: SR@1, SPL@1 and SR@inf. Each list holds
    one record per seed, in the same seed order; an episode's outcome is its mean over the
    seeds, so the difference is the mean over seeds of each seed's paired difference."""
    if not runs or len(runs) != len(references):
        raise ValueError(f"paired needs one reference per run, got {len(runs)} runs and "
                         f"{len(references)} references")
    a = [of_split(r, split) for r in runs]
    b = [of_split(r, split) for r in references]
    for rows in a[1:] + b:
        if not np.array_equal(rows["scene"], a[0]["scene"]):
            raise ValueError(f"the runs were evaluated on different {split} episodes "
                             "(another episodes_per_scene or room?)")
    mean = lambda group, key, k: np.mean([g[key][:, k].astype(np.float64) for g in group], axis=0)
    last = len(STOP_LIMITS) - 1
    return {"SR@1": paired_difference(mean(a, "success", 0), mean(b, "success", 0), seed),
            "SPL@1": paired_difference(mean(a, "spl", 0), mean(b, "spl", 0), seed),
            "SR@inf": paired_difference(mean(a, "success", last), mean(b, "success", last), seed),
            "seeds": len(a)}
