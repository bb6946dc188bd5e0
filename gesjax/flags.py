"""argparse value types shared by the commands and benchmarks: a bad value fails while the
command line is parsed (one line, through ``errors.ArgumentParser``), before anything runs or
is written."""

from __future__ import annotations

import argparse

from gesjax.scenes import ROOM_TYPES, SPLITS
from gesjax.sim.camera import MAX_RESOLUTION, MIN_RESOLUTION
from gesjax.sim.config import HUMANS, METHODS


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def positive_int(text: str) -> int:
    """An integer >= 1 (a count of envs, steps, repeats)."""
    value = _int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def resolution(text: str) -> int:
    """An image side the camera can render."""
    value = _int(text)
    if not MIN_RESOLUTION <= value <= MAX_RESOLUTION:
        raise argparse.ArgumentTypeError(f"must lie in [{MIN_RESOLUTION}, {MAX_RESOLUTION}], got {value}")
    return value


def _choice(allowed: tuple[str, ...]):
    def check(text: str) -> str:
        if text not in allowed:
            raise argparse.ArgumentTypeError(f"unknown value {text!r}; expected one of {', '.join(allowed)}")
        return text
    return check


#: A room type of the scene set, or ``all``.
room_type = _choice((*ROOM_TYPES, "all"))
#: A room type of the scene set (no ``all``).
one_room_type = _choice(ROOM_TYPES)
split = _choice(SPLITS)
method = _choice(METHODS)
#: The human in the scene (``EnvConfig.human``).
human = _choice(HUMANS)
