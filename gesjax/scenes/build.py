"""Write the 120 scene MJCF files, their navigation sidecars and ``manifest.json``
(``python -m gesjax.scenes build``), into a fresh folder beside the target that replaces it
only once complete, so a failed build leaves the target as it was."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from . import navfile
from .errors import BuildError
from .catalog import CATEGORIES, ROOM_TYPES, SCENES_PER_ROOM, SPLIT_SCENES
from .generator import generate_scene, scene_name
from .layout import Room
from .mjcf import fmt, room_mjcf
from .nav import NavResult
from .starts import start_summary

MANIFEST = "manifest.json"
#: 1: one fixed shape and colour per category, box line-of-sight success cells.
#: 2: shape variants, palettes and clutter; success sets and geodesics from the run-time
#: success test (``sight``); honest starts (``starts``).
MANIFEST_VERSION = 2


def split_of(number: int) -> str:
    for split, numbers in SPLIT_SCENES.items():
        if number in numbers:
            return split
    raise ValueError(f"scene number {number} is outside 1..{SCENES_PER_ROOM}")


def build_scene(room_type: str, number: int, seed: int = 0) -> tuple[str, dict, bytes]:
    """(MJCF text, manifest entry, navigation sidecar bytes) of one scene."""
    room, res = generate_scene(room_type, number, seed)
    xml, entry = scene_files(room, split_of(number), res)
    return xml, entry, navfile.sidecar_bytes(res, xml)


def scene_files(room: Room, split: str, res: NavResult | None = None) -> tuple[str, dict]:
    """(MJCF text, manifest entry) of a generated ``Room`` assigned to ``split``; with its
    navigation ``res`` the entry records its start distances."""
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
            "variant": o.variant,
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
        "clutter": len(room.clutter),
    }
    if res is not None:
        entry["start_geodesic"] = start_summary(res)
    return xml, entry


def write_manifest(out_dir: Path, scenes: list[dict], seed: int = 0) -> dict:
    """Write ``manifest.json`` listing the manifest entries ``scenes``; returns it."""
    manifest = {"version": MANIFEST_VERSION, "nav_version": navfile.NAV_VERSION,
                "seed": int(seed), "cell_size": 0.25,
                "categories": list(CATEGORIES), "room_types": list(ROOM_TYPES),
                "scenes": scenes}
    (Path(out_dir) / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def build_all(out_dir: Path, seed: int = 0, room_types=ROOM_TYPES, numbers=None,
              verbose: bool = False, force: bool = False, jobs: int = 1) -> dict:
    """Regenerate scene files into ``out_dir`` (``jobs`` scenes at a time, in processes of
    their own; the files do not depend on it); returns the manifest written there.

    Refuses (``BuildError``) a folder holding anything but a scene set, or a scene set of
    another seed unless ``force``."""
    out_dir = Path(out_dir)
    check_target(out_dir, seed, force)
    numbers = range(1, SCENES_PER_ROOM + 1) if numbers is None else numbers
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.build-", dir=out_dir.parent))
    except OSError as e:
        raise BuildError(f"{out_dir.parent}: cannot write the scene set beside it "
                         f"({e.strerror})") from None
    try:
        (tmp / navfile.NAVIGATION_DIR).mkdir()
        scenes = []
        todo = [(rt, n, seed) for rt in room_types for n in numbers]
        for xml, entry, sidecar in _map(build_scene, todo, jobs):
            (tmp / entry["file"]).write_text(xml)
            navfile.sidecar_path(tmp, entry["name"]).write_bytes(sidecar)
            scenes.append(entry)
            if verbose:
                print(f"{entry['name']}: {entry['size'][0]} x {entry['size'][1]} m, "
                      f"{len(entry['targets'])} targets, start geodesic median "
                      f"{entry['start_geodesic'].get('q50', 0):.2f} m", flush=True)
        manifest = write_manifest(tmp, scenes, seed)
        replace_dir(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return manifest


def _map(fn, args: list[tuple], jobs: int):
    """``fn(*a)`` for every ``a`` in order, ``jobs`` at a time in worker processes."""
    if jobs <= 1 or len(args) <= 1:
        yield from (fn(*a) for a in args)
        return
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing

    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield from pool.map(fn, *zip(*args))


def _scene_set_files(path: Path) -> bool:
    """Whether a folder entry belongs to a scene set."""
    return path.name in (MANIFEST, navfile.NAVIGATION_DIR) or path.suffix == ".xml"


def check_target(out_dir: Path, seed: int, force: bool) -> None:
    """Raise ``BuildError`` if building into ``out_dir`` would lose what is not a scene set, or
    replace a scene set of another seed without ``force``."""
    if not out_dir.exists():
        if not out_dir.parent.is_dir():
            raise BuildError(f"{out_dir.parent}: no such folder to build {out_dir.name} in")
        return
    if not out_dir.is_dir():
        raise BuildError(f"{out_dir}: exists and is not a folder")
    others = sorted(p.name for p in out_dir.iterdir() if not _scene_set_files(p))
    if others:
        raise BuildError(f"{out_dir}: holds files that are not part of a scene set "
                         f"({', '.join(others[:3])}); choose another --out")
    path = out_dir / MANIFEST
    if not path.exists() or force:
        return
    try:
        old_seed = json.loads(path.read_text()).get("seed")
    except (OSError, ValueError, AttributeError):
        raise BuildError(f"{path}: unreadable manifest; pass --force to replace the set") from None
    if old_seed != seed:
        raise BuildError(f"{out_dir}: holds the scene set of seed {old_seed}; building seed "
                         f"{seed} there would replace it (pass --force, or choose another --out)")


def replace_dir(new: Path, target: Path) -> None:
    """Move the complete folder ``new`` to ``target``, replacing what was there."""
    if not target.exists():
        new.rename(target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    old.rmdir()
    target.rename(old)
    try:
        new.rename(target)
    except BaseException:
        old.rename(target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def all_scene_names() -> list[str]:
    return [scene_name(rt, n) for rt in ROOM_TYPES for n in range(1, SCENES_PER_ROOM + 1)]
