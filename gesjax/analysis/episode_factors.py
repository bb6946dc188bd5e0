"""Which episodes a gesture helps in: SR@1 and each method's paired gain over the baseline,
split by facts of the saved episodes that say what a gesture can tell.

- ``distractor``: another instance of the target's category is in the scene, so finding the
  category is not enough (what pointing at the instance adds);
- ``starts_away``: the agent starts heading more than 90° away from the target, so the
  intervention method shows its rejective gesture from the first step (it shows nothing while
  the agent faces the target).

The facts come from the fixed episode sets (``episodes/{split}.npz``) and the scenes, row for
row with the runs' ``episodes.npz`` records; a record of other episodes is refused.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from gesjax import episode_records
from gesjax.evaluation import first_per_scene
from gesjax.scenes import load_scenes
from gesjax.sim import physics
from gesjax.sim.eval_sets import load_eval_set, path_for
from gesjax.sim.methods import heading_away

FACTORS = {"distractor": "another instance of the target's category in the scene",
           "starts_away": "starts heading more than 90° away from the target"}


def episode_factors(split: str, room_type: str, episodes_per_scene: int) -> dict[str, np.ndarray]:
    """The first ``episodes_per_scene`` saved episodes of each scene of ``room_type`` in
    ``split``, in evaluation order: ``scene`` (names), ``shortest_path`` (metres) and one bool
    array per name of FACTORS."""
    scenes = load_scenes(split, room_type)
    ep = first_per_scene(load_eval_set(path_for(split), scenes), episodes_per_scene)
    scene, instance = np.asarray(ep.scene), np.asarray(ep.instance)
    category = np.asarray(scenes.target_category)
    valid = np.asarray(scenes.target_valid, bool)
    same_category = (category[scene] == category[scene, instance][:, None]) & valid[scene]
    target_xy = np.asarray(scenes.target_pos)[scene, instance, :2]
    yaw = np.asarray(physics.heading_angle(np.asarray(ep.start_heading)))
    away = heading_away(np.asarray(ep.start_xy).T, yaw, target_xy.T)
    return {"scene": np.asarray(scenes.names)[scene], "shortest_path": np.asarray(ep.shortest_path),
            "distractor": same_category.sum(axis=1) > 1, "starts_away": np.asarray(away, bool)}


def check_aligned(factors: Mapping[str, np.ndarray], records: Mapping[str, np.ndarray], split: str) -> None:
    """Raises ValueError unless the records' ``split`` rows are the factors' episodes."""
    rows = episode_records.of_split(records, split)
    if (len(rows["scene"]) != len(factors["scene"]) or not np.array_equal(rows["scene"], factors["scene"])
            or not np.allclose(rows["shortest_path"], factors["shortest_path"], atol=1e-3)):
        raise ValueError(f"the records' {split} episodes are not the saved set's "
                         "(other scenes, episodes per scene or episode files?)")


def select(records: Mapping[str, np.ndarray], split: str, mask: np.ndarray) -> dict[str, np.ndarray]:
    """The records of the ``split`` rows where ``mask`` (one entry per such row) holds."""
    rows = np.nonzero(records["split"] == split)[0][np.asarray(mask, bool)]
    return {k: v[rows] for k, v in records.items()}


def strata(factors: Mapping[str, np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """(label, mask) of every episode, then each factor's yes and no."""
    n = len(factors["scene"])
    out = [("all", np.ones(n, bool))]
    for name in FACTORS:
        out += [(f"{name}: yes", factors[name]), (f"{name}: no", ~factors[name])]
    return out


def stratified_gains(records: Mapping[tuple[str, int], Mapping[str, np.ndarray]],
                     factors: Mapping[str, np.ndarray], split: str) -> list[dict]:
    """One row per stratum: its episodes, the baseline's SR@1 (mean over its seeds) and each
    other method's paired SR@1 gain over the baseline on the stratum's episodes, over the
    seeds both have (``records``: {(method, seed): episode records}, aligned with ``factors``)."""
    for rec in records.values():
        check_aligned(factors, rec, split)
    base = {seed: rec for (m, seed), rec in records.items() if m == "baseline"}
    if not base:
        raise ValueError("no baseline records to compare with")
    methods = list(dict.fromkeys(m for m, _ in records if m != "baseline"))
    rows = []
    for label, mask in strata(factors):
        if not mask.any():
            continue
        sr = [select(r, split, mask)["success"][:, 0].mean() * 100 for r in base.values()]
        row = {"stratum": label, "episodes": int(mask.sum()), "share": float(mask.mean()),
               "baseline_SR@1": float(np.mean(sr)), "gains": {}}
        for method in methods:
            seeds = sorted(s for m, s in records if m == method and s in base)
            if seeds:
                diff = episode_records.paired([select(records[method, s], split, mask) for s in seeds],
                                              [select(base[s], split, mask) for s in seeds], split)
                row["gains"][method] = {"seeds": seeds, **diff["SR@1"]}
        rows.append(row)
    return rows


def gains_markdown(room_label: str, split: str, rows: list[dict]) -> list[str]:
    """A markdown table of ``stratified_gains`` rows under a heading."""
    methods = list(dict.fromkeys(m for r in rows for m in r["gains"]))
    header = ["episodes", "share", "baseline SR@1"] + [f"{m} − baseline" for m in methods]
    out = [f"## {room_label}, {split}", "", "| | " + " | ".join(header) + " |",
           "|---|" + "---:|" * len(header)]
    for r in rows:
        cells = [str(r["episodes"]), f"{100 * r['share']:.0f}%", f"{r['baseline_SR@1']:.1f}"]
        for m in methods:
            g = r["gains"].get(m)
            cells.append(f"{g['mean']:+.1f} ({g['ci95'][0]:+.1f}, {g['ci95'][1]:+.1f})" if g else "–")
        out.append(f"| {r['stratum']} | " + " | ".join(cells) + " |")
    seeds = {m: g["seeds"] for r in rows for m, g in r["gains"].items()}
    out += ["", "Seeds: " + "; ".join(f"{m} {','.join(map(str, s))}" for m, s in seeds.items()) + ".", ""]
    return out
