"""Statistics of generated rooms that say how hard they are to read: how well colour alone
names a target's category, how much clutter a room holds, how full its slot pools are."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from .catalog import ROOM_TYPES
from .layout import Obj, Room
from .mjcf import POOLS, pool_of


def instance_colour(obj: Obj) -> np.ndarray:
    """An object's colour: the unweighted mean RGB of its parts."""
    return np.mean([p.rgba[:3] for p in obj.parts], axis=0)


def colour_classifier_accuracy(rooms: list[Room]) -> dict[str, float]:
    """Per room type, the category accuracy of a nearest-mean-colour classifier over the
    target instances of ``rooms`` (``nearest_colour_accuracy``)."""
    objs = [(r.room_type, o) for r in rooms for o in r.targets]
    return nearest_colour_accuracy([rt for rt, _ in objs], [o.category for _, o in objs],
                                   [instance_colour(o) for _, o in objs])


def nearest_colour_accuracy(room_types, categories, colours) -> dict[str, float]:
    """Per room type, the category accuracy of a nearest-mean-colour classifier.

    Fit and scored on the same instances (one row per target instance): each category's mean
    instance colour is its centre; an instance is classified as the category of the nearest
    centre (Euclidean RGB). Chance level is about 1 / (categories present).
    """
    room_types, cats = np.asarray(room_types), np.asarray(categories)
    rgb = np.asarray(colours, np.float64)
    out = {}
    for rt in ROOM_TYPES:
        sel = room_types == rt
        if not sel.any():
            continue
        c, x = cats[sel], rgb[sel]
        labels = np.unique(c)
        centres = np.array([x[c == k].mean(axis=0) for k in labels])
        nearest = labels[np.argmin(((x[:, None] - centres[None]) ** 2).sum(-1), axis=1)]
        out[rt] = float(np.mean(nearest == c))
    return out


def scene_set_summary(scenes_dir, episodes_path=None) -> dict:
    """How a committed scene set reads, per room type, from its files: the colour-classifier
    accuracy (instance colour: the mean RGB of its geoms in the MJCF), targets and clutter per
    scene, and, from a fixed episode set (``episodes_path``, e.g. ``episodes/test.npz``),
    the start geodesic's median, the share of starts within 1 m and 2 m or farther."""
    import mujoco

    from .loader import read_manifest

    scenes_dir = Path(scenes_dir)
    manifest = read_manifest(scenes_dir)
    rts, cats, colours = [], [], []
    per_room = {rt: {"targets": [], "clutter": []} for rt in ROOM_TYPES}
    for e in manifest["scenes"]:
        m = mujoco.MjModel.from_xml_path(str(scenes_dir / e["file"]))
        for t in e["targets"]:
            ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in t["geoms"]]
            rts.append(e["room_type"])
            cats.append(t["category_id"])
            colours.append(m.geom_rgba[ids, :3].mean(axis=0))
        per_room[e["room_type"]]["targets"].append(len(e["targets"]))
        per_room[e["room_type"]]["clutter"].append(e.get("clutter", 0))
    accuracy = nearest_colour_accuracy(rts, cats, colours)
    out = {"version": manifest.get("version", 1), "rooms": {}}
    starts = _start_distances(scenes_dir, manifest, episodes_path)
    for rt in ROOM_TYPES:
        row = {"colour_accuracy": round(accuracy[rt], 3),
               "targets_per_scene": round(float(np.mean(per_room[rt]["targets"])), 1),
               "clutter_per_scene": round(float(np.mean(per_room[rt]["clutter"])), 1),
               "clutter_min": int(min(per_room[rt]["clutter"]))}
        if rt in starts:
            l = starts[rt]
            row.update(start_median=round(float(np.median(l)), 2),
                       start_within_1m=round(float(np.mean(l < 1.0)), 3),
                       start_2m_or_more=round(float(np.mean(l >= 2.0)), 3))
        out["rooms"][rt] = row
    return out


def _start_distances(scenes_dir, manifest, episodes_path) -> dict:
    """{room type: float[N] shortest paths} of a saved episode set (scenes by name)."""
    if episodes_path is None:
        return {}
    room_of = {e["name"]: e["room_type"] for e in manifest["scenes"]}
    with np.load(episodes_path, allow_pickle=False) as data:
        names = data["scene_names"].astype(str)[data["scene"]]
        l = data["shortest_path"]
    rooms = np.array([room_of[n] for n in names])
    return {rt: l[rooms == rt] for rt in ROOM_TYPES if (rooms == rt).any()}


SUMMARY_COLUMNS = (("colour_accuracy", "colour-classifier accuracy"),
                   ("targets_per_scene", "targets / scene"),
                   ("clutter_per_scene", "clutter / scene"), ("clutter_min", "clutter min"),
                   ("start_median", "median start geodesic (m)"),
                   ("start_within_1m", "starts < 1 m"), ("start_2m_or_more", "starts >= 2 m"))


def summary_markdown(summaries: dict[str, dict]) -> str:
    """A markdown table of ``scene_set_summary`` results, one row per (set, room type)."""
    head = "| scene set | version | room | " + " | ".join(t for _, t in SUMMARY_COLUMNS) + " |"
    lines = [head, "|" + "---|" * 3 + "---:|" * len(SUMMARY_COLUMNS)]
    for label, s in summaries.items():
        for rt, row in s["rooms"].items():
            cells = [str(row.get(k, "–")) for k, _ in SUMMARY_COLUMNS]
            lines.append(f"| `{label}` | {s['version']} | {rt} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def pool_usage(room: Room) -> Counter:
    """Slots each pool of ``mjcf.POOLS`` needs for a room (walls included)."""
    used = Counter({pool: 0 for pool, *_ in POOLS})
    used["floor"], used["ceiling"], used["wall"] = 1, 1, len(room.walls)
    for o in room.objects:
        used.update(pool_of(p) for p in o.parts)
    return used
