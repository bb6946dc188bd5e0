"""Write the 120 scene MJCF files and ``manifest.json`` (``python -m gesjax.scenes build``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .catalog import CATEGORIES, ROOM_TYPES, SCENES_PER_ROOM, SPLIT_SCENES
from .generator import generate_room, scene_name
from .layout import Room
from .mjcf import fmt, room_mjcf

MANIFEST = "manifest.json"
MANIFEST_VERSION = 1


def split_of(number: int) -> str:
    for split, numbers in SPLIT_SCENES.items():
        if number in numbers:
            return split
    raise ValueError(f"scene number {number} is outside 1..{SCENES_PER_ROOM}")


def build_scene(room_type: str, number: int, seed: int = 0) -> tuple[str, dict]:
    """(MJCF text, manifest entry) of one scene."""
    return scene_files(generate_room(room_type, number, seed), split_of(number))


def scene_files(room: Room, split: str) -> tuple[str, dict]:
    """(MJCF text, manifest entry) of a generated ``Room`` assigned to ``split``."""
    xml, obj_slots = room_mjcf(room)
    targets = []
    for i, o in enumerate(room.objects):
        if o.category < 0:
            continue
        lo = np.min([p.lo for p in o.parts], axis=0)
        hi = np.max([p.hi for p in o.parts], axis=0)
        targets.append({
            "category": CATEGORIES[o.category],
            "category_id": o.category,
            "geom": obj_slots[i][o.main],
            "geoms": obj_slots[i],
            "position": [float(fmt(v)) for v in (lo + hi) / 2],
            "extents": [float(fmt(v)) for v in (hi - lo) / 2],
            "note": o.note,
        })
    entry = {
        "name": room.name,
        "file": f"{room.name}.xml",
        "room_type": room.room_type,
        "split": split,
        "size": [room.width, room.depth],
        "seed": list(room.seed),
        "targets": targets,
    }
    return xml, entry


def write_manifest(out_dir: Path, scenes: list[dict], seed: int = 0) -> dict:
    """Write ``manifest.json`` listing the manifest entries ``scenes``; returns it."""
    manifest = {"version": MANIFEST_VERSION, "seed": int(seed), "cell_size": 0.25,
                "categories": list(CATEGORIES), "room_types": list(ROOM_TYPES),
                "scenes": scenes}
    (Path(out_dir) / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def build_all(out_dir: Path, seed: int = 0, room_types=ROOM_TYPES, numbers=None,
              verbose: bool = False) -> dict:
    """Regenerate scene files into ``out_dir``; returns the manifest written there."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    numbers = range(1, SCENES_PER_ROOM + 1) if numbers is None else numbers
    scenes = []
    for rt in room_types:
        for n in numbers:
            xml, entry = build_scene(rt, n, seed)
            (out_dir / entry["file"]).write_text(xml)
            scenes.append(entry)
            if verbose:
                print(f"{entry['name']}: {entry['size'][0]} x {entry['size'][1]} m, "
                      f"{len(entry['targets'])} targets")
    return write_manifest(out_dir, scenes, seed)


def all_scene_names() -> list[str]:
    return [scene_name(rt, n) for rt in ROOM_TYPES for n in range(1, SCENES_PER_ROOM + 1)]
