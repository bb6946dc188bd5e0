"""A tiny hand-made scene for learning checks: one small empty room holding two instances of
one target category, placed mirror-symmetrically left and right of the room's centre line, so
that which one is meant cannot be told without a gesture.

``write_twin_scene(out_dir)`` writes the scene file and a manifest that
``load_scenes(None, names=[TWIN_SCENE_NAME], scenes_dir=out_dir)`` reads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .build import scene_files, write_manifest
from .catalog import CELL_SIZE, TARGETS
from .layout import FACINGS, Frame, Room
from .parts import default_look, target_parts
from .placement import RoomBuilder

TWIN_SCENE_NAME = "twin_room"
#: Facing indices (layout.FACINGS) pointing the front of an object towards +x and -x.
_FACE_EAST, _FACE_WEST = FACINGS.index((1.0, 0.0)), FACINGS.index((-1.0, 0.0))


def twin_room(category: str = "ArmChair", room_type: str = "living_room",
              size: tuple[float, float] = (3.75, 3.75),
              offset: tuple[float, float] = (1.25, 0.75)) -> Room:
    """A ``size`` (width along x, depth along y) room with two ``category`` instances standing
    on the floor at (-offset[0], offset[1]) and (offset[0], offset[1]), each facing the centre
    line x = 0. The instance on the west (x < 0) is instance 0."""
    if category not in TARGETS:
        raise ValueError(f"twin_room: unknown category {category!r}")
    width, depth = (float(v) for v in size)
    for name, v in (("width", width), ("depth", depth)):
        if v <= 0 or abs(v / CELL_SIZE - round(v / CELL_SIZE)) > 1e-9:
            raise ValueError(f"twin_room: {name} {v} must be a positive multiple of {CELL_SIZE} m")
    w, d, _h = TARGETS[category].dims
    dx, y = float(offset[0]), float(offset[1])
    half = max(w, d) / 2
    if not (half < dx <= width / 2 - half and abs(y) <= depth / 2 - half):
        raise ValueError(f"twin_room: offset {offset} puts the instances outside the "
                         f"{width} x {depth} m room or onto each other")
    builder = RoomBuilder(room_type, np.random.default_rng(0))
    builder.width, builder.depth = width, depth
    look = default_look(TARGETS[category])
    for x, facing in ((-dx, _FACE_EAST), (dx, _FACE_WEST)):
        parts, main = target_parts(category, Frame(x, y, facing), 0.0, True, look)
        builder.add(builder.instance(category, look, parts, main, note="twin"))
    return builder.shell(TWIN_SCENE_NAME, (0,))


def write_twin_scene(out_dir: Path | str, split: str = "train", **room_kw) -> Path:
    """Write the twin room (``twin_room(**room_kw)``) and its manifest into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    xml, entry = scene_files(twin_room(**room_kw), split)
    (out_dir / entry["file"]).write_text(xml)
    write_manifest(out_dir, [entry])
    return out_dir
