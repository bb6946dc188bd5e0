"""Procedural rooms: room type + seed -> a ``Room`` with furniture, clutter and target
instances, and its navigation (``sight.navigation``: success sets and geodesic fields from the
run-time success test).

Footprints are drawn like iTHOR's (bathrooms small, living rooms large), in multiples of the
grid cell so that the navigation grid tiles the floor exactly. Furniture stands against
walls or free in the room with walkable gaps; small targets stand on furniture tops, large
ones on the floor, flat ones hang on walls (``rooms``). A target instance that no episode
could honestly start from (no start cell ``starts.MIN_START_GEODESIC`` from its success set)
is removed with what stands on it (``prune_unhostable``). A room whose instances too rarely
allow a start ``starts.FAR_START_GEODESIC`` away (``FAR_SHARE``) is drawn again from the same
random stream, so every seed gives one deterministic set of rooms.
"""

from __future__ import annotations

import mujoco
import numpy as np

from . import nav, sight
from .catalog import ROOM_TYPES
from .errors import GenerationError
from .layout import Obj, Room
from .mjcf import room_mjcf
from .placement import RoomBuilder
from .rooms import PLANS
from .starts import far_start_share, honest_starts

#: The least share of a room's target instances that must allow a far start; small
#: bathrooms keep what their size allows.
FAR_SHARE = {"kitchen": 0.85, "living_room": 0.85, "bedroom": 0.85, "bathroom": 0.0}
MIN_CATEGORIES = 4
ATTEMPTS = 60


def scene_name(room_type: str, number: int) -> str:
    return f"{room_type}_{number:02d}"


def generate_scene(room_type: str, number: int, seed: int = 0) -> tuple[Room, nav.NavResult]:
    """Scene ``number`` (1-30) of a room type and its navigation; deterministic in
    (seed, type, number)."""
    if room_type not in ROOM_TYPES:
        raise ValueError(f"unknown room type {room_type!r}; expected one of {ROOM_TYPES}")
    key = (int(seed), ROOM_TYPES.index(room_type), int(number))
    rng = np.random.default_rng(list(key))
    name = scene_name(room_type, number)
    for _attempt in range(ATTEMPTS):
        b = RoomBuilder(room_type, rng)
        PLANS[room_type](b)
        room, res = prune_unhostable(b.shell(name, key))
        if (len({o.category for o in room.targets}) >= MIN_CATEGORIES
                and far_start_share(res) >= FAR_SHARE[room_type]):
            return room, res
    raise GenerationError(f"{name} (seed {seed}): no room with {MIN_CATEGORIES} target "
                          f"categories and far starts in {ATTEMPTS} attempts")


def generate_room(room_type: str, number: int, seed: int = 0) -> Room:
    """The ``Room`` of ``generate_scene``."""
    return generate_scene(room_type, number, seed)[0]


def room_navigation(room: Room) -> nav.NavResult:
    """The navigation of a room as its MJCF file will load (``sight.model_navigation``)."""
    xml, obj_slots = room_mjcf(room)
    m = mujoco.MjModel.from_xml_string(xml)
    geom_instance = np.full(m.ngeom, -1, np.int32)
    for k, i in enumerate(i for i, o in enumerate(room.objects) if o.category >= 0):
        for slot in obj_slots[i]:
            geom_instance[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, slot)] = k
    return sight.model_navigation(m, geom_instance, len(room.targets), room.width, room.depth)


def prune_unhostable(room: Room) -> tuple[Room, nav.NavResult]:
    """Remove target instances (and what stands on them) that no honest episode can start
    for, until every instance left has one; returns the room and its navigation."""
    while True:
        res = room_navigation(room)
        if not room.targets:
            return room, res
        ok = honest_starts(res.start, res.geodesic).reshape(len(room.targets), -1).any(axis=1)
        if ok.all():
            return room, res
        targets = [i for i, o in enumerate(room.objects) if o.category >= 0]
        room = without_objects(room, {targets[k] for k in np.nonzero(~ok)[0]})


def without_objects(room: Room, drop: set[int]) -> Room:
    """The room without objects ``drop`` and everything standing on or hanging from them."""
    drop = set(drop)
    changed = True
    while changed:
        changed = False
        for i, o in enumerate(room.objects):
            if i not in drop and o.parent in drop:
                drop.add(i)
                changed = True
    keep = [i for i in range(len(room.objects)) if i not in drop]
    remap = {old: new for new, old in enumerate(keep)}
    objs = []
    for i in keep:
        o = room.objects[i]
        objs.append(Obj(**{**o.__dict__, "parent": remap.get(o.parent, -1)}))
    return Room(**{**room.__dict__, "objects": objs})
