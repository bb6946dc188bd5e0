"""Statistics of generated rooms that say how hard they are to read: how well colour alone
names a target's category, how much clutter a room holds, how full its slot pools are."""

from __future__ import annotations

from collections import Counter

import numpy as np

from .catalog import ROOM_TYPES
from .layout import Obj, Room
from .mjcf import POOLS, pool_of


def instance_colour(obj: Obj) -> np.ndarray:
    """An object's colour: the unweighted mean RGB of its parts."""
    return np.mean([p.rgba[:3] for p in obj.parts], axis=0)


def colour_classifier_accuracy(rooms: list[Room]) -> dict[str, float]:
    """Per room type, the category accuracy of a nearest-mean-colour classifier.

    Fit and scored on the same instances (all targets of the room type's rooms): each
    category's mean instance colour is its centre; an instance is classified as the category
    of the nearest centre (Euclidean RGB). Chance level is about 1 / (categories present).
    """
    out = {}
    for rt in ROOM_TYPES:
        objs = [o for r in rooms if r.room_type == rt for o in r.targets]
        if not objs:
            continue
        cats = np.array([o.category for o in objs])
        rgb = np.array([instance_colour(o) for o in objs])
        labels = np.unique(cats)
        centres = np.array([rgb[cats == c].mean(axis=0) for c in labels])
        nearest = labels[np.argmin(((rgb[:, None] - centres[None]) ** 2).sum(-1), axis=1)]
        out[rt] = float(np.mean(nearest == cats))
    return out


def pool_usage(room: Room) -> Counter:
    """Slots each pool of ``mjcf.POOLS`` needs for a room (walls included)."""
    used = Counter({pool: 0 for pool, *_ in POOLS})
    used["floor"], used["ceiling"], used["wall"] = 1, 1, len(room.walls)
    for o in room.objects:
        used.update(pool_of(p) for p in o.parts)
    return used
