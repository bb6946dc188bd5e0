"""Load scenes into one ``SceneBatch``: a shared MuJoCo model, stacked fields, nav grids.

Every scene file is compiled with plain MuJoCo; the fields in ``STACKED_FIELDS`` are taken
from each compiled model and stacked, and every other model field must equal the first
scene's (the shared slot structure) or loading fails naming the file and the field.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .. import SCENES_DIR
from . import navfile, sight, starts
from .errors import SceneError
from .build import MANIFEST, MANIFEST_VERSION
from .catalog import CATEGORIES, CATEGORY_ID, ROOM_TYPES, SPLITS, UNREACHABLE
from .mjcf import POOLS, slot_names
from .sight import world_boxes

#: Model fields that may differ between scenes (stacked with a leading scene axis).
STACKED_FIELDS = ("geom_pos", "geom_quat", "geom_size", "geom_rgba", "geom_rbound",
                  "geom_aabb")
TEMPLATE_NAMES = {
    mujoco.mjtObj.mjOBJ_BODY: ("agent", "human"),
    mujoco.mjtObj.mjOBJ_JOINT: ("agent_x", "agent_y", "agent_yaw"),
    mujoco.mjtObj.mjOBJ_GEOM: ("agent_geom", "floor"),
    mujoco.mjtObj.mjOBJ_ACTUATOR: ("agent_vx", "agent_vy", "agent_wz"),
}


@dataclass
class SceneBatch:
    """S scenes batched for one jit (field meanings: docs/interfaces.md)."""

    names: tuple[str, ...]
    room_type: np.ndarray
    mj_model: mujoco.MjModel
    geom_fields: dict[str, np.ndarray]
    geom_category: np.ndarray
    geom_instance: np.ndarray
    target_category: np.ndarray
    target_geom: np.ndarray
    target_pos: np.ndarray
    target_extent: np.ndarray
    target_valid: np.ndarray
    grid_origin: np.ndarray
    navigable: np.ndarray
    start_mask: np.ndarray
    success_mask: np.ndarray
    geodesic: np.ndarray
    start_weight: np.ndarray

    def __repr__(self) -> str:
        S, I = self.target_valid.shape
        GH, GW = self.navigable.shape[1:]
        head = ", ".join(self.names[:3]) + (", ..." if len(self.names) > 3 else "")
        return (f"SceneBatch({S} scenes: {head}; ngeom={self.mj_model.ngeom}, "
                f"instances<={I}, grid={GH}x{GW}, {int(self.target_valid.sum())} targets)")

    def stacked_model(self):
        """(mjx.Model whose ``geom_fields`` have a leading scene axis, matching in_axes)."""
        import jax
        import jax.numpy as jnp
        from gesjax.mjx_import import mjx

        base = mjx.put_model(self.mj_model)
        stacked = {k: jnp.asarray(v) for k, v in self.geom_fields.items()}
        model = base.replace(**stacked)
        in_axes = jax.tree.map(lambda _: None, base).replace(**{k: 0 for k in stacked})
        return model, in_axes


def read_manifest(scenes_dir: Path = SCENES_DIR) -> dict:
    path = Path(scenes_dir) / MANIFEST
    if not path.is_file():
        raise SceneError(f"{path}: scene manifest not found (run `python -m gesjax.scenes build`)")
    try:
        manifest = json.loads(path.read_text())
        scenes = manifest["scenes"]
        for s in scenes:
            for key in ("name", "file", "room_type", "split", "size", "targets"):
                s[key]
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise SceneError(f"{path}: corrupt scene manifest ({type(e).__name__}: {e})") from None
    manifest["_path"] = str(path)
    return manifest


def select_scenes(manifest: dict, split: str | None, room_type: str | None,
                  names=None) -> list[dict]:
    by_name = {s["name"]: s for s in manifest["scenes"]}
    if names is not None:
        names = [names] if isinstance(names, str) else list(names)
        if not names:
            raise SceneError("names=[] selects no scenes")
        unknown = [n for n in names if n not in by_name]
        if unknown:
            raise SceneError(f"unknown scene(s) {unknown}: not in {manifest.get('_path')} "
                             f"({len(by_name)} scenes, e.g. {sorted(by_name)[:3]})")
        return [by_name[n] for n in names]
    if split not in SPLITS:
        raise SceneError(f"unknown split {split!r}; expected one of {SPLITS}")
    if room_type != "all" and room_type not in ROOM_TYPES:
        raise SceneError(f"unknown room type {room_type!r}; expected 'all' or one of {ROOM_TYPES}")
    out = [s for s in manifest["scenes"] if s["split"] == split and
           (room_type == "all" or s["room_type"] == room_type)]
    if not out:
        raise SceneError(f"no scenes for split {split!r}, room type {room_type!r}")
    return out


def compile_scene(path: Path, catalog_slots: bool = True, edit=None) -> mujoco.MjModel:
    """The compiled scene, checked for the template's names and castable geoms, and (with
    ``catalog_slots``) for this version's slot structure (``check_slots``). ``edit``: a
    function that changes the file's ``mujoco.MjSpec`` in place before it compiles (the file
    is not changed), e.g. ``gesjax.sim.human_body.with_articulated_human``."""
    if not path.is_file():
        raise SceneError(f"{path}: scene file not found")
    try:
        if edit is None:
            m = mujoco.MjModel.from_xml_path(str(path))
        else:
            spec = mujoco.MjSpec.from_file(str(path))
            edit(spec)
            m = spec.compile()
    except Exception as e:  # MuJoCo raises ValueError with the parser's message
        raise SceneError(f"{path}: cannot compile MJCF: {e}") from None
    for objtype, names in TEMPLATE_NAMES.items():
        for name in names:
            if mujoco.mj_name2id(m, objtype, name) < 0:
                raise SceneError(f"{path}: template {objtype.name[6:].lower()} {name!r} missing")
    check_slots(m, path, catalog_slots)
    return m


#: The geom types a scene may use: MJX ray casts miss cylinders and height fields.
CASTABLE = {mujoco.mjtGeom.mjGEOM_BOX: "box", mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
            mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule", mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid"}


def check_slots(m: mujoco.MjModel, path, catalog_slots: bool = True) -> None:
    """Raise a SceneError naming the file and the geom unless every geom is a box, sphere,
    capsule or ellipsoid and (``catalog_slots``) the world geoms are the catalog's slots
    (``mjcf.POOLS``): their names in order, each of its pool's shape. A scene set of another
    version has its own slots; its scenes are held to each other (``check_same_structure``)."""
    for g in range(m.ngeom):
        if int(m.geom_type[g]) not in CASTABLE:
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
            kind = mujoco.mjtGeom(int(m.geom_type[g])).name[7:].lower()
            raise SceneError(f"{path}: geom {name!r} is a {kind}; scenes use only "
                             f"{', '.join(CASTABLE.values())} (MJX ray casts miss the rest)")
    if not catalog_slots:
        return
    world = [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0]
    want = [(name, shape) for (_pool, shape, _solid, n), names in
            ((p, slot_names([p])) for p in POOLS) for name in names]
    if len(world) != len(want):
        raise SceneError(f"{path}: {len(world)} world geoms, but the slot structure of every "
                         f"scene has {len(want)} (gesjax.scenes.mjcf.POOLS)")
    for g, (name, shape) in zip(world, want):
        got = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
        if got != name or CASTABLE[int(m.geom_type[g])] != shape:
            raise SceneError(f"{path}: world geom {g} is {got!r} "
                             f"({CASTABLE[int(m.geom_type[g])]}); the slot structure has "
                             f"{name!r} ({shape}) there")


def _model_values(m: mujoco.MjModel):
    """Every model field outside the stack, except MuJoCo's CPU-only bounding volume
    hierarchy (``bvh_*``: derived from the stacked geom poses; mjx.Model has no such field)."""
    for name in dir(m):
        if name.startswith("_") or name in STACKED_FIELDS or name.startswith("bvh_"):
            continue
        v = getattr(m, name)
        if isinstance(v, (np.ndarray, int, float, bool, bytes)):
            yield name, v
        elif isinstance(v, (mujoco.MjOption, mujoco.MjStatistic)):
            for sub in dir(v):
                if not sub.startswith("_"):
                    sv = getattr(v, sub)
                    if isinstance(sv, (np.ndarray, int, float)):
                        yield f"{name}.{sub}", sv


def check_same_structure(ref: mujoco.MjModel, m: mujoco.MjModel, ref_path, path):
    """Raise naming ``path`` and the field if ``m`` differs from ``ref`` outside the stack."""
    ref_vals = dict(_model_values(ref))
    for name, v in _model_values(m):
        r = ref_vals.get(name)
        same = (np.array_equal(r, v, equal_nan=True) if isinstance(v, np.ndarray)
                else r == v)
        if not same:
            raise SceneError(f"{path}: model field {name!r} differs from {Path(ref_path).name}; "
                             "every scene must share one slot structure")


@dataclass
class _Scene:
    entry: dict
    model: mujoco.MjModel
    geom_instance: np.ndarray
    target_geom: np.ndarray
    target_category: np.ndarray
    target_lo: np.ndarray
    target_hi: np.ndarray
    nav: nav.NavResult


def _scene_targets(m, entry, path, manifest_path):
    n = len(entry["targets"])
    geom_instance = np.full(m.ngeom, -1, np.int32)
    target_geom = np.zeros(n, np.int32)
    target_category = np.zeros(n, np.int32)
    for k, t in enumerate(entry["targets"]):
        if t.get("category") not in CATEGORY_ID or CATEGORY_ID[t["category"]] != t.get(
                "category_id", CATEGORY_ID.get(t.get("category"))):
            raise SceneError(f"{manifest_path}: scene {entry['name']} target {k}: "
                             f"bad category {t.get('category')!r}")
        target_category[k] = CATEGORY_ID[t["category"]]
        for g in t["geoms"]:
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)
            if gid < 0 or m.geom_bodyid[gid] != 0:
                raise SceneError(f"{path}: target geom {g!r} of {entry['name']} (manifest "
                                 f"target {k}) is not a world geom of the file")
            geom_instance[gid] = k
        target_geom[k] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, t["geom"])
        if target_geom[k] < 0 or geom_instance[target_geom[k]] != k:
            raise SceneError(f"{manifest_path}: scene {entry['name']} target {k}: main geom "
                             f"{t['geom']!r} is not among its geoms")
    return geom_instance, target_geom, target_category


def load_scene(entry: dict, scenes_dir: Path, ref=None, catalog_slots: bool = True,
               edit=None) -> _Scene:
    """Compile one scene (its spec changed by ``edit`` first, see ``compile_scene``), check it
    against the reference model, read its navigation sidecar (or compute the navigation where
    the sidecar is missing or stale). ``catalog_slots``: hold it to this version's slot
    structure (see ``check_slots``)."""
    scenes_dir = Path(scenes_dir)
    path = scenes_dir / entry["file"]
    manifest_path = scenes_dir / MANIFEST
    m = compile_scene(path, catalog_slots, edit)
    if ref is not None:
        check_same_structure(ref[0], m, ref[1], path)
    geom_instance, target_geom, target_category = _scene_targets(m, entry, path, manifest_path)
    n = len(entry["targets"])
    width, depth = (float(v) for v in entry["size"])
    res = navfile.read_sidecar(navfile.sidecar_path(scenes_dir, entry["name"]), path.read_bytes())
    if res is None:
        res = sight.model_navigation(m, geom_instance, n, width, depth)
    lo, hi = world_boxes(m)
    t_lo = np.array([lo[geom_instance == k].min(0) for k in range(n)]).reshape(-1, 3)
    t_hi = np.array([hi[geom_instance == k].max(0) for k in range(n)]).reshape(-1, 3)
    for k, t in enumerate(entry["targets"]):
        for key, val in (("position", (t_lo[k] + t_hi[k]) / 2), ("extents", (t_hi[k] - t_lo[k]) / 2)):
            if not np.allclose(val, t[key], atol=2e-3):
                raise SceneError(f"{manifest_path}: scene {entry['name']} target {k} "
                                 f"({t['category']}): {key} {t[key]} does not match the MJCF "
                                 f"geoms ({np.round(val, 4).tolist()})")
    return _Scene(entry, m, geom_instance, target_geom, target_category, t_lo, t_hi, res)


def write_sidecars(scenes_dir: Path | str = SCENES_DIR) -> int:
    """Compute and write the navigation sidecar of every scene of a set that lacks a current
    one (e.g. a hand-edited or older set); returns how many were written."""
    scenes_dir = Path(scenes_dir)
    written = 0
    manifest = read_manifest(scenes_dir)
    for e in manifest["scenes"]:
        path = scenes_dir / e["file"]
        xml = path.read_bytes()
        side = navfile.sidecar_path(scenes_dir, e["name"])
        if navfile.read_sidecar(side, xml) is not None:
            continue
        s = load_scene(e, scenes_dir, catalog_slots=is_current(manifest))
        side.parent.mkdir(exist_ok=True)
        navfile.write_sidecar(side, s.nav, xml)
        written += 1
    return written


def is_current(manifest: dict) -> bool:
    """True when a scene set's manifest is of this version (``build.MANIFEST_VERSION``), whose
    scenes have the catalog's slot structure."""
    return manifest.get("version", 1) == MANIFEST_VERSION


def load_scenes(split: str | None = "train", room_type: str = "all", names=None,
                scenes_dir: Path | str = SCENES_DIR, edit=None) -> SceneBatch:
    """Load scenes of a split and room type ("all" for every type), or the given ``names``;
    ``edit`` changes every scene's spec before it compiles (``compile_scene``), the files
    staying as they are."""
    scenes_dir = Path(scenes_dir)
    manifest = read_manifest(scenes_dir)
    entries = select_scenes(manifest, split, room_type, names)
    scenes, ref = [], None
    for e in entries:
        s = load_scene(e, scenes_dir, ref, is_current(manifest), edit)
        if ref is None:
            ref = (s.model, scenes_dir / e["file"])
        scenes.append(s)
    return _stack(scenes)


def _stack(scenes: list[_Scene]) -> SceneBatch:
    S = len(scenes)
    I = max(max(len(s.entry["targets"]) for s in scenes), 1)
    GH = max(s.nav.navigable.shape[0] for s in scenes)
    GW = max(s.nav.navigable.shape[1] for s in scenes)
    G = scenes[0].model.ngeom
    out = dict(
        target_category=np.full((S, I), -1, np.int32), target_geom=np.full((S, I), -1, np.int32),
        target_pos=np.zeros((S, I, 3), np.float32), target_extent=np.zeros((S, I, 3), np.float32),
        target_valid=np.zeros((S, I), bool), grid_origin=np.zeros((S, 2), np.float32),
        navigable=np.zeros((S, GH, GW), bool), start_mask=np.zeros((S, GH, GW), bool),
        success_mask=np.zeros((S, I, GH, GW), bool),
        geodesic=np.full((S, I, GH, GW), UNREACHABLE, np.float32),
        start_weight=np.zeros((S, I, GH, GW), np.float32),
        geom_category=np.full((S, G), -1, np.int32), geom_instance=np.full((S, G), -1, np.int32),
    )
    for i, s in enumerate(scenes):
        n = len(s.target_geom)
        gh, gw = s.nav.navigable.shape
        out["target_category"][i, :n] = s.target_category
        out["target_geom"][i, :n] = s.target_geom
        out["target_pos"][i, :n] = (s.target_lo + s.target_hi) / 2
        out["target_extent"][i, :n] = (s.target_hi - s.target_lo) / 2
        out["target_valid"][i, :n] = True
        out["grid_origin"][i] = s.nav.origin
        out["navigable"][i, :gh, :gw] = s.nav.navigable
        out["start_mask"][i, :gh, :gw] = s.nav.start
        out["success_mask"][i, :n, :gh, :gw] = s.nav.success
        out["geodesic"][i, :n, :gh, :gw] = s.nav.geodesic
        out["start_weight"][i, :n, :gh, :gw] = starts.start_weights(s.nav.start, s.nav.geodesic,
                                                                    s.nav.success)
        out["geom_instance"][i] = s.geom_instance
        inst = s.geom_instance >= 0
        out["geom_category"][i, inst] = s.target_category[s.geom_instance[inst]]
    fields = {f: np.stack([np.asarray(getattr(s.model, f), np.float32) for s in scenes])
              for f in STACKED_FIELDS}
    return SceneBatch(
        names=tuple(s.entry["name"] for s in scenes),
        room_type=np.array([ROOM_TYPES.index(s.entry["room_type"]) for s in scenes], np.int32),
        mj_model=scenes[0].model, geom_fields=fields, **out)


__all__ = ["SceneBatch", "SceneError", "load_scenes", "STACKED_FIELDS", "CATEGORIES"]
