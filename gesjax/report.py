"""Success-rate / SPL tables in the layout of the Ges-THOR paper's Tables 1 and 2.

Input: per-episode arrays (from the env's episode metrics on a fixed evaluation set)::

    room_type  int[N]        index into ROOM_TYPES
    success    bool[N, K]    success within the first 1, 2, 3 and unlimited stops
    spl        float[N, K]   SPL for the same stop limits

Table 1: rows = room types (+ Average), columns = train / val / test SR and SPL at 1 stop.
Table 2: rows = room types (+ Average), columns = test SR and SPL at 1, 2, 3, inf stops.
Values are percentages, as the paper prints them.
"""

from __future__ import annotations

import csv
import io
from typing import Iterable, Mapping, Sequence

import numpy as np

STOP_LIMITS = ("1", "2", "3", "inf")
ROOM_LABELS = {
    "kitchen": "Kitchen",
    "living_room": "Living room",
    "bedroom": "Bedroom",
    "bathroom": "Bathroom",
}

# The paper's published test SR@1 per room type (baseline / referencing / intervention),
# and Table 2's averages (its Table 1 "Average" row does not match its own rows).
PAPER_TEST_SR1 = {
    "baseline": {"kitchen": 11.5, "living_room": 3.5, "bedroom": 8.7, "bathroom": 11.9},
    "referencing": {"kitchen": 19.2, "living_room": 2.7, "bedroom": 15.4, "bathroom": 19.9},
    "intervention": {"kitchen": 40.3, "living_room": 9.5, "bedroom": 20.4, "bathroom": 35.0},
}
PAPER_TEST_AVERAGE = {
    "baseline": {"SR": 8.9, "SPL": 6.1},
    "referencing": {"SR": 14.3, "SPL": 8.8},
    "intervention": {"SR": 26.3, "SPL": 16.1},
}


def summarize(room_type: np.ndarray, success: np.ndarray, spl: np.ndarray,
              room_types: Sequence[str]) -> dict:
    """``{room: {limit: {"SR": %, "SPL": %, "episodes": n}}}`` plus ``"average"``.

    The average is the mean over room types present (the paper averages rooms, not episodes).
    """
    room_type = np.asarray(room_type)
    success = np.asarray(success, dtype=np.float64)
    spl = np.asarray(spl, dtype=np.float64)
    if success.ndim != 2 or success.shape[1] != len(STOP_LIMITS) or spl.shape != success.shape:
        raise ValueError(
            f"success and spl must both be [N, {len(STOP_LIMITS)}] (stop limits {STOP_LIMITS}); "
            f"got {success.shape} and {spl.shape}")
    if len(room_type) != len(success):
        raise ValueError(f"room_type has {len(room_type)} episodes, success has {len(success)}")
    if len(success) == 0:
        raise ValueError("no episodes to summarise (empty split?)")
    if np.any(spl > success + 1e-6):
        raise ValueError("an episode has SPL > 0 without success: the metrics are inconsistent")
    out: dict = {}
    for r, name in enumerate(room_types):
        mask = room_type == r
        if not mask.any():
            continue
        out[name] = {
            lim: {"SR": 100.0 * success[mask, k].mean(), "SPL": 100.0 * spl[mask, k].mean(),
                  "episodes": int(mask.sum())}
            for k, lim in enumerate(STOP_LIMITS)
        }
    rooms = [name for name in room_types if name in out]
    out["average"] = {
        lim: {"SR": float(np.mean([out[n][lim]["SR"] for n in rooms])),
              "SPL": float(np.mean([out[n][lim]["SPL"] for n in rooms])),
              "episodes": int(sum(out[n][lim]["episodes"] for n in rooms))}
        for lim in STOP_LIMITS
    }
    return out


def room_label(room: str) -> str:
    return ROOM_LABELS.get(room, "Average" if room == "average" else room)


def _rows(summary_by_split: Mapping[str, dict]) -> list[str]:
    rooms: list[str] = []
    for summary in summary_by_split.values():
        rooms += [r for r in summary if r != "average" and r not in rooms]
    return rooms + ["average"]


def table1(summary_by_split: Mapping[str, dict]) -> list[list[str]]:
    """Rows for Table 1: SR / SPL at 1 stop for each split given (train, val, test)."""
    splits = list(summary_by_split)
    header = ["Room"] + [f"{s} {m}" for s in splits for m in ("SR", "SPL")]
    rows = [header]
    for room in _rows(summary_by_split):
        row = [room_label(room)]
        for s in splits:
            cell = summary_by_split[s].get(room, {}).get("1")
            row += [f"{cell['SR']:.1f}", f"{cell['SPL']:.1f}"] if cell else ["–", "–"]
        rows.append(row)
    return rows


def table2(test_summary: dict) -> list[list[str]]:
    """Rows for Table 2: test SR / SPL within the first 1, 2, 3 and unlimited stops."""
    header = ["Room"] + [f"{m}@{lim}" for lim in STOP_LIMITS for m in ("SR", "SPL")]
    rows = [header]
    for room in _rows({"test": test_summary}):
        row = [room_label(room)]
        for lim in STOP_LIMITS:
            cell = test_summary[room][lim]
            row += [f"{cell['SR']:.1f}", f"{cell['SPL']:.1f}"]
        rows.append(row)
    return rows


def to_markdown(rows: list[list[str]]) -> str:
    """A GitHub markdown table from rows (the first row is the header)."""
    lines = ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(lines) + "\n"


def to_csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def average_label(rooms: Sequence[str]) -> str:
    """The label of an average over ``rooms``: "Average" over all four room types, else one
    that names its rooms (the paper's averages are over all four)."""
    if len(rooms) == len(ROOM_LABELS):
        return "Average"
    return f"Average ({', '.join(room_label(r) for r in rooms)} only)"


def in_room_order(rooms: Iterable[str]) -> list[str]:
    """``rooms`` without repeats, the paper's room types in its order, any other name after."""
    order = list(ROOM_LABELS)
    return sorted(dict.fromkeys(rooms), key=lambda r: order.index(r) if r in order else len(order))


def aggregate_seeds(summaries: Sequence[dict], seeds: Sequence[int] | None = None) -> dict:
    """Mean and standard deviation over seeds: ``{room: {limit: {"SR": (mean, std),
    "SPL": (mean, std), "seeds": n}}}``, rooms in the paper's order.

    ``summaries`` (``summarize`` outputs) may cover different rooms, as one run per room type
    and seed does; ``seeds`` gives each one's training seed (default: each is a seed of its
    own). A room is aggregated over the seeds that evaluated it. ``"average"`` is the paper's
    mean over rooms, taken per seed over the seeds that evaluated every room, then mean ± std
    over those seeds; it is absent when no seed evaluated every room."""
    if not summaries:
        raise ValueError("no runs to aggregate")
    seeds = list(range(len(summaries))) if seeds is None else list(seeds)
    if len(seeds) != len(summaries):
        raise ValueError(f"{len(seeds)} seeds for {len(summaries)} summaries")
    by_seed: dict = {}
    for seed, summary in zip(seeds, summaries):
        rooms = by_seed.setdefault(seed, {})
        for room, cells in summary.items():
            if room == "average":
                continue
            if room in rooms:
                raise ValueError(f"two results for room {room!r} of seed {seed}")
            rooms[room] = cells
    rooms = in_room_order(r for s in by_seed.values() for r in s)
    out = {room: {lim: _seed_cell([s[room][lim] for s in by_seed.values() if room in s])
                  for lim in STOP_LIMITS} for room in rooms}
    complete = [s for s in by_seed.values() if all(r in s for r in rooms)]
    if complete:
        out["average"] = {lim: _seed_cell([{m: np.mean([s[r][lim][m] for r in rooms]) for m in ("SR", "SPL")}
                                           for s in complete]) for lim in STOP_LIMITS}
    return out


def _seed_cell(values: Sequence[dict]) -> dict:
    """{"SR": (mean, std), "SPL": (mean, std), "seeds": n} of one value per seed (std 0 for one)."""
    cell = {"seeds": len(values)}
    for metric in ("SR", "SPL"):
        v = np.array([x[metric] for x in values], np.float64)
        cell[metric] = (float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0)
    return cell


def mean_pm(cell, metric: str) -> str:
    """``mean ± std`` over seeds of an ``aggregate_seeds`` cell; a single seed has no spread
    to show, so just its value."""
    mean, std = cell[metric]
    return f"{mean:.1f}" if cell["seeds"] == 1 else f"{mean:.1f} ± {std:.1f}"


def paper_comparison_table(by_method: Mapping[str, dict], limit: str = "1") -> list[list[str]]:
    """Rows: method × room (+ average) with our test SR/SPL (mean ± std over seeds) at
    ``limit`` stops. At 1 stop they stand beside the paper's published test SR@1 (and Table
    2's average SR/SPL, which is over all four room types: beside an average of fewer rooms it
    would mislead, so that row then names its rooms and shows no paper numbers). The paper
    numbers quoted here are at 1 stop only, so other limits get no paper columns."""
    with_paper = limit == "1"
    rows = [["Method", "Room", f"SR@{limit}", f"SPL@{limit}"]
            + (["paper SR@1", "paper SPL@1"] if with_paper else []) + ["seeds"]]
    for method, agg in by_method.items():
        paper = PAPER_TEST_SR1.get(method, {})
        rooms = [r for r in agg if r != "average"]
        for room in rooms + (["average"] if "average" in agg else []):
            cell = agg[room][limit]
            label = average_label(rooms) if room == "average" else room_label(room)
            if room != "average":
                p_sr, p_spl = paper.get(room), None
            elif label == "Average":  # all four rooms, as the paper's average
                ref = PAPER_TEST_AVERAGE.get(method, {})
                p_sr, p_spl = ref.get("SR"), ref.get("SPL")
            else:
                p_sr = p_spl = None
            published = ["–" if v is None else f"{v:.1f}" for v in (p_sr, p_spl)] if with_paper else []
            rows.append([method, label, mean_pm(cell, "SR"), mean_pm(cell, "SPL")] + published
                        + [str(cell["seeds"])])
    return rows


def per_scene_table(by_method: Mapping[str, Sequence[dict]], limit: str = "1") -> list[list[str]]:
    """Rows: scenes; columns: SR@limit (mean ± std over seeds) of each method, from each
    seed's ``{scene: {limit: {"SR", ...}}}`` (``gesjax.episode_records.per_scene``). Scenes
    in the order they first appear; a method without a scene shows "–"."""
    scenes: list[str] = []
    for summaries in by_method.values():
        for s in summaries:
            scenes += [name for name in s if name not in scenes]
    rows = [["Scene"] + [f"{m} SR@{limit}" for m in by_method] + ["episodes"]]
    for scene in scenes:
        row, episodes = [scene], set()
        for summaries in by_method.values():
            have = [s for s in summaries if scene in s]
            if have:
                row.append(mean_pm(aggregate_seeds([{scene: s[scene]} for s in have])[scene][limit], "SR"))
                episodes |= {s[scene][limit]["episodes"] for s in have}
            else:
                row.append("–")
        rows.append(row + ["/".join(map(str, sorted(episodes)))])
    return rows
