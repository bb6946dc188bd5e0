"""Scenes: the committed set, its statistics, navigation, determinism, errors, batching."""

import json
import shutil
from collections import Counter

import mujoco
import numpy as np
import pytest

from gesjax import SCENES_DIR
from gesjax.scenes import (CATEGORIES, CELL_SIZE, ROOM_TYPES, SPLITS, UNREACHABLE, SceneError,
                           load_scenes)
from gesjax.scenes import navfile, sight
from gesjax.scenes.build import MANIFEST, all_scene_names, build_all
from gesjax.scenes.catalog import SUCCESS_DISTANCE
from gesjax.scenes.loader import world_boxes
from gesjax.scenes.mjcf import PARK_Z
from gesjax.scenes.starts import MIN_START_GEODESIC


@pytest.fixture(scope="module")
def batch():
    return load_scenes(names=all_scene_names())


@pytest.fixture(scope="module")
def manifest():
    return json.loads((SCENES_DIR / MANIFEST).read_text())


def test_committed_set_counts_and_splits(manifest):
    scenes = manifest["scenes"]
    assert len(scenes) == 120
    files = sorted(p.name for p in SCENES_DIR.glob("*.xml"))
    assert files == sorted(f"{n}.xml" for n in all_scene_names())
    for rt in ROOM_TYPES:
        mine = [s for s in scenes if s["room_type"] == rt]
        assert len(mine) == 30
        split_counts = Counter(s["split"] for s in mine)
        assert split_counts == {"train": 20, "val": 5, "test": 5}
        for s in mine:
            number = int(s["name"].rsplit("_", 1)[1])
            want = "train" if number <= 20 else "val" if number <= 25 else "test"
            assert s["split"] == want
    for split in SPLITS:
        b = load_scenes(split, "bathroom")
        assert len(b.names) == (20 if split == "train" else 5)
        assert set(b.room_type) == {ROOM_TYPES.index("bathroom")}


def test_all_scenes_load_into_one_batch(batch):
    S = len(batch.names)
    assert S == 120 and len(set(batch.names)) == 120
    G = batch.mj_model.ngeom
    for name, arr in batch.geom_fields.items():
        assert arr.shape[:2] == (S, G) and arr.dtype == np.float32, name
    assert batch.geom_category.shape == batch.geom_instance.shape == (S, G)
    I = batch.target_category.shape[1]
    GH, GW = batch.navigable.shape[1:]
    assert batch.success_mask.shape == batch.geodesic.shape == (S, I, GH, GW)
    assert batch.target_pos.shape == batch.target_extent.shape == (S, I, 3)
    assert batch.grid_origin.shape == (S, 2)
    # padding conventions
    assert (batch.target_category[~batch.target_valid] == -1).all()
    assert (batch.target_geom[~batch.target_valid] == -1).all()
    assert (batch.geodesic[~batch.target_valid] == UNREACHABLE).all()
    # each instance's geom is marked with its category and instance index
    for s in range(S):
        for k in np.flatnonzero(batch.target_valid[s]):
            g = batch.target_geom[s, k]
            assert batch.geom_instance[s, g] == k
            assert batch.geom_category[s, g] == batch.target_category[s, k]


def test_category_statistics(batch):
    valid = batch.target_valid
    assert set(batch.target_category[valid]) == set(range(len(CATEGORIES)))
    for r, rt in enumerate(ROOM_TYPES):
        sel = batch.room_type == r
        cats = set(batch.target_category[sel][valid[sel]])
        assert len(cats) >= 6, rt
    multi = [max(Counter(batch.target_category[s][valid[s]]).values()) >= 2
             for s in range(len(batch.names))]
    assert np.mean(multi) >= 0.25


def test_room_sizes_like_ithor(manifest):
    side = {rt: [max(s["size"]) for s in manifest["scenes"] if s["room_type"] == rt]
            for rt in ROOM_TYPES}
    assert max(side["bathroom"]) <= 4.0 and min(min(s["size"]) for s in manifest["scenes"]
                                                 if s["room_type"] == "bathroom") >= 2.5
    assert np.mean(side["living_room"]) > np.mean(side["kitchen"]) > np.mean(side["bathroom"])
    assert np.mean(side["living_room"]) > np.mean(side["bedroom"])
    for s in manifest["scenes"]:
        assert all(abs(v / CELL_SIZE - round(v / CELL_SIZE)) < 1e-9 for v in s["size"])


def test_success_sets_nonempty_and_reachable_from_every_start(batch):
    for s in range(len(batch.names)):
        start = batch.start_mask[s]
        assert start.sum() >= 10, batch.names[s]
        assert (start <= batch.navigable[s]).all()
        for k in np.flatnonzero(batch.target_valid[s]):
            succ = batch.success_mask[s, k]
            geo = batch.geodesic[s, k]
            assert (succ <= batch.navigable[s]).all()
            assert (geo[start] < UNREACHABLE).all()
            assert (geo[succ] == 0).all() and (geo[batch.navigable[s] & ~succ] > 0).all()
            # every instance can host an honest episode (gesjax.scenes.starts)
            assert (geo[start] >= MIN_START_GEODESIC).any(), (batch.names[s], k)


def test_success_cells_are_near_and_targets_within_reach_heights(batch):
    for s in range(0, len(batch.names), 7):
        origin = batch.grid_origin[s]
        for k in np.flatnonzero(batch.target_valid[s]):
            lo = batch.target_pos[s, k] - batch.target_extent[s, k]
            hi = batch.target_pos[s, k] + batch.target_extent[s, k]
            assert 0.0 <= lo[2] and hi[2] <= 2.6
            ij = np.argwhere(batch.success_mask[s, k])
            xy = origin + ij[:, ::-1] * CELL_SIZE
            d = np.hypot(*np.maximum(np.maximum(lo[:2] - xy, xy - hi[:2]), 0).T)
            assert (d <= SUCCESS_DISTANCE + 1e-5).all()


def test_any_angle_geodesics_follow_straight_lines_and_bend_round_walls():
    """On an open fine grid the geodesic from one node is the straight-line distance within
    the steps' 0.8% (never shorter); a wall in the way makes it longer than the line."""
    free = np.ones((81, 81), bool)
    src = np.zeros((1, 81, 81), bool)
    src[0, 40, 40] = True
    d = sight.geodesic_nodes(free, src)[0]
    a, b = np.meshgrid(np.arange(81), np.arange(81), indexing="ij")
    line = sight.NODE * np.hypot(a - 40, b - 40)
    assert (d >= line - 1e-4).all() and (d <= line * 1.008 + 1e-4).all()
    assert np.abs(d - line).max() > 1e-3          # not exact everywhere: directions are finite
    wall = free.copy()
    wall[20, 10:71] = False                       # a wall between the source and row 0
    dw = sight.geodesic_nodes(wall, src)[0]
    assert dw[0, 40] > line[0, 40] + 0.3 and (dw[~wall] == UNREACHABLE).all()
    assert dw[0, 40] < line[0, 40] + 2 * sight.NODE * 40


def test_navigable_cells_clear_every_solid_geom(batch):
    for s in (0, 45, 119):
        m = mujoco.MjModel.from_xml_path(str(SCENES_DIR / f"{batch.names[s]}.xml"))
        lo, hi = world_boxes(m)
        solid = (m.geom_bodyid == 0) & (m.geom_conaffinity > 0) & (m.geom_pos[:, 2] > PARK_Z + 1)
        ij = np.argwhere(batch.navigable[s])
        xy = batch.grid_origin[s] + ij[:, ::-1] * CELL_SIZE
        dx = np.maximum(np.maximum(lo[solid, None, 0] - xy[:, 0], xy[:, 0] - hi[solid, None, 0]), 0)
        dy = np.maximum(np.maximum(lo[solid, None, 1] - xy[:, 1], xy[:, 1] - hi[solid, None, 1]), 0)
        assert np.hypot(dx, dy).min() > 0.2


def test_scene_files_have_the_template_and_shared_structure(batch):
    m = batch.mj_model
    allowed = {int(t) for t in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE,
                                mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_ELLIPSOID)}
    assert {int(t) for t in np.unique(m.geom_type)} == allowed
    assert m.nmat >= 1 and m.nlight >= 1
    assert m.opt.timestep == pytest.approx(0.05)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_CG and m.opt.iterations == 4
    for key in ("max_geom_pairs", "max_contact_points"):
        assert m.numeric(key).data[0] > 0
    agent = m.body("agent")
    assert [m.jnt_type[j] for j in range(agent.jntadr[0], agent.jntadr[0] + 3)] == [
        mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE]
    np.testing.assert_allclose(m.jnt_axis[m.joint("agent_x").id], [1, 0, 0])
    np.testing.assert_allclose(m.jnt_axis[m.joint("agent_y").id], [0, 1, 0])
    np.testing.assert_allclose(m.jnt_axis[m.joint("agent_yaw").id], [0, 0, 1])
    g = m.geom("agent_geom")
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE and g.condim[0] == 1
    np.testing.assert_allclose(g.size[:2], [0.2, 0.7])
    np.testing.assert_allclose(g.pos, [0, 0, 0.9])
    for a in ("agent_vx", "agent_vy", "agent_wz"):
        act = m.actuator(a)
        assert act.biasprm[2] == -act.gainprm[0] < 0          # velocity servo
        assert act.ctrlrange[0] < 0 < act.ctrlrange[1]
    human = m.body("human")
    assert human.mocapid[0] >= 0
    hg = [m.geom(i) for i in range(m.ngeom) if m.geom_bodyid[i] == human.id]
    assert all(x.name.startswith("human_") for x in hg) and len(hg) >= 6
    # world geoms: every one coloured; solid ones collide with the agent, others with nothing
    world = m.geom_bodyid == 0
    a = m.geom("agent_geom").id
    for i in np.flatnonzero(world):
        hits_agent = bool(m.geom_contype[a] & m.geom_conaffinity[i]) or bool(
            m.geom_contype[i] & m.geom_conaffinity[a])
        assert hits_agent == (m.geom_conaffinity[i] > 0)
    live = world & (batch.geom_fields["geom_pos"][:, :, 2] > PARK_Z + 1)
    assert (batch.geom_fields["geom_rgba"][live][:, 3] > 0).all()
    # human collides with the agent, never with the world
    hc = [i for i in range(m.ngeom) if m.geom_bodyid[i] == human.id and m.geom_conaffinity[i]]
    assert hc and all(m.geom_contype[a] & m.geom_conaffinity[i] for i in hc)
    assert all(not (m.geom_contype[i] & m.geom_conaffinity[j]) for i in hc
               for j in np.flatnonzero(world))
    # walls are short segments (cheap contact culling)
    walls = [i for i in range(m.ngeom) if m.geom(i).name.startswith("wall_")]
    sizes = batch.geom_fields["geom_size"][:, walls, :2].max(axis=-1)
    assert sizes.max() <= 0.5 + 1e-6


def _same_set(built, names):
    """Assert the scene files, sidecars and manifest entries of ``names`` in ``built`` are the
    committed ones, byte for byte."""
    for n in names:
        assert (built / f"{n}.xml").read_bytes() == (SCENES_DIR / f"{n}.xml").read_bytes(), n
        assert (navfile.sidecar_path(built, n).read_bytes()
                == navfile.sidecar_path(SCENES_DIR, n).read_bytes()), n
    committed = {e["name"]: e for e in json.loads((SCENES_DIR / MANIFEST).read_text())["scenes"]}
    for e in json.loads((built / MANIFEST).read_text())["scenes"]:
        assert e == committed[e["name"]], e["name"]


def test_regeneration_of_one_scene_per_room_type_is_byte_identical(tmp_path):
    names = ("kitchen_07", "living_room_22", "bedroom_28", "bathroom_13")
    for n in names:
        rt, number = n.rsplit("_", 1)
        build_all(tmp_path / n, seed=0, room_types=(rt,), numbers=(int(number),))
        _same_set(tmp_path / n, [n])


@pytest.mark.slow
def test_regeneration_is_byte_identical(tmp_path):
    """`python -m gesjax.scenes build` rebuilds every committed file byte for byte."""
    from gesjax.scenes.__main__ import main
    out = tmp_path / "set"
    assert main(["build", "--out", str(out), "--seed", "0", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in SCENES_DIR.iterdir())
    assert (out / MANIFEST).read_bytes() == (SCENES_DIR / MANIFEST).read_bytes()
    _same_set(out, all_scene_names())
    other = build_all(tmp_path / "seed1", seed=1, room_types=("bathroom",), numbers=(2,))
    assert (tmp_path / "seed1" / "bathroom_02.xml").read_bytes() != (
        SCENES_DIR / "bathroom_02.xml").read_bytes()
    assert other["seed"] == 1 and len(other["scenes"]) == 1


def test_sidecars_hold_what_the_loader_would_compute(tmp_path):
    names = ["kitchen_03", "bathroom_24"]
    d = _copy_scenes(tmp_path, names)
    assert not (d / navfile.NAVIGATION_DIR).exists()
    computed = load_scenes(names=names, scenes_dir=d)
    stored = load_scenes(names=names)
    for field in ("navigable", "start_mask", "success_mask", "geodesic", "start_weight"):
        np.testing.assert_array_equal(getattr(computed, field), getattr(stored, field), field)
    # a sidecar of other MJCF text is ignored
    (d / navfile.NAVIGATION_DIR).mkdir()
    shutil.copy(navfile.sidecar_path(SCENES_DIR, "kitchen_04"), navfile.sidecar_path(d, "kitchen_03"))
    assert navfile.read_sidecar(navfile.sidecar_path(d, "kitchen_03"),
                                (d / "kitchen_03.xml").read_bytes()) is None


def test_build_refuses_to_damage_what_is_there(tmp_path, monkeypatch, capsys):
    from gesjax.errors import run
    from gesjax.scenes import build
    from gesjax.scenes.__main__ import main
    target = tmp_path / "set"
    build_all(target, seed=0, room_types=("bathroom",), numbers=(2,))
    before = {p.relative_to(target): p.read_bytes() for p in target.rglob("*") if p.is_file()}

    def unchanged():
        return {p.relative_to(target): p.read_bytes() for p in target.rglob("*")
                if p.is_file()} == before

    # another seed over a scene set: refused in one line, nothing touched
    assert run(main, ["build", "--out", str(target), "--seed", "3", "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "seed 0" in err and "--force" in err and len(err.splitlines()) == 1 and unchanged()
    # a build that fails half way leaves the target as it was, and no temporary folder
    calls = []

    def failing(*a):
        calls.append(a)
        if len(calls) == 2:
            raise RuntimeError("generator failed")
        return real(*a)

    real = build.build_scene
    monkeypatch.setattr(build, "build_scene", failing)
    with pytest.raises(RuntimeError, match="generator failed"):
        build_all(target, seed=0, room_types=("bathroom",), numbers=(2, 3))
    assert unchanged() and sorted(p.name for p in tmp_path.iterdir()) == ["set"]
    monkeypatch.undo()
    # a folder that holds other files is refused
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("keep me")
    assert run(main, ["build", "--out", str(tmp_path / "notes"), "-q"]) == 2
    assert "todo.txt" in capsys.readouterr().err
    # --force replaces a set of another seed, whole
    build_all(target, seed=5, room_types=("bathroom",), numbers=(2,), force=True)
    assert json.loads((target / MANIFEST).read_text())["seed"] == 5 and not unchanged()


def _copy_scenes(tmp_path, names):
    data = json.loads((SCENES_DIR / MANIFEST).read_text())
    data["scenes"] = [s for s in data["scenes"] if s["name"] in names]
    for n in names:
        shutil.copy(SCENES_DIR / f"{n}.xml", tmp_path / f"{n}.xml")
    (tmp_path / MANIFEST).write_text(json.dumps(data))
    return tmp_path


def test_bad_requests_give_clear_errors():
    with pytest.raises(SceneError, match="unknown scene.*kitchen_99"):
        load_scenes(names=["kitchen_01", "kitchen_99"])
    with pytest.raises(SceneError, match="unknown room type 'garage'"):
        load_scenes("train", "garage")
    with pytest.raises(SceneError, match="unknown split 'dev'"):
        load_scenes("dev", "all")


def test_missing_corrupt_or_mismatched_files_name_the_file(tmp_path):
    d = _copy_scenes(tmp_path, ["kitchen_01", "kitchen_02"])
    assert load_scenes(names=["kitchen_01", "kitchen_02"], scenes_dir=d).names == (
        "kitchen_01", "kitchen_02")
    # a scene that breaks the shared slot structure
    text = (d / "kitchen_02.xml").read_text()
    broken = text.replace('<geom name="sphere_05" type="sphere"', '<geom name="sphere_05" '
                          'type="ellipsoid"', 1).replace(
        'name="sphere_05" type="ellipsoid" pos="0 0 -50" size="0.01"',
        'name="sphere_05" type="ellipsoid" pos="0 0 -50" size="0.01 0.01 0.01"')
    assert broken != text
    (d / "kitchen_02.xml").write_text(broken)
    with pytest.raises(SceneError, match=r"kitchen_02\.xml: world geom \d+ is 'sphere_05' "
                       r"\(ellipsoid\); the slot structure has 'sphere_05' \(sphere\)"):
        load_scenes(names=["kitchen_01", "kitchen_02"], scenes_dir=d)
    # a slot that collides differently from the first scene's
    (d / "kitchen_02.xml").write_text(text.replace('<geom name="sphere_05" type="sphere"',
                                                   '<geom name="sphere_05" contype="1" type="sphere"', 1))
    with pytest.raises(SceneError, match=r"kitchen_02\.xml: model field '\w+' differs from kitchen_01"):
        load_scenes(names=["kitchen_01", "kitchen_02"], scenes_dir=d)
    # corrupt MJCF
    (d / "kitchen_02.xml").write_text(text[: len(text) // 2])
    with pytest.raises(SceneError, match=r"kitchen_02\.xml: cannot compile MJCF"):
        load_scenes(names=["kitchen_02"], scenes_dir=d)
    # missing MJCF
    (d / "kitchen_02.xml").unlink()
    with pytest.raises(SceneError, match=r"kitchen_02\.xml: scene file not found"):
        load_scenes(names=["kitchen_02"], scenes_dir=d)
    # manifest that disagrees with the file
    data = json.loads((d / MANIFEST).read_text())
    data["scenes"][0]["targets"][0]["position"][0] += 0.5
    (d / MANIFEST).write_text(json.dumps(data))
    with pytest.raises(SceneError, match=r"manifest\.json: scene kitchen_01 target 0.*position"):
        load_scenes(names=["kitchen_01"], scenes_dir=d)
    (d / MANIFEST).write_text("{not json")
    with pytest.raises(SceneError, match=r"manifest\.json: corrupt scene manifest"):
        load_scenes(names=["kitchen_01"], scenes_dir=d)
    with pytest.raises(SceneError, match="manifest not found"):
        load_scenes(names=["kitchen_01"], scenes_dir=tmp_path / "nowhere")


def test_a_scene_that_breaks_the_catalog_slots_is_named_even_alone(tmp_path):
    d = _copy_scenes(tmp_path, ["bathroom_02"])
    text = (d / "bathroom_02.xml").read_text()
    wall = text.replace('name="wall_00" class="solid" type="box"',
                        'name="wall_00" class="solid" type="cylinder"', 1)
    assert wall != text
    (d / "bathroom_02.xml").write_text(wall)
    with pytest.raises(SceneError, match=r"bathroom_02\.xml: geom 'wall_00' is a cylinder"):
        load_scenes(names=["bathroom_02"], scenes_dir=d)
    renamed = text.replace('name="solid_00"', 'name="solid_x"', 1)
    (d / "bathroom_02.xml").write_text(renamed)
    with pytest.raises(SceneError, match=r"bathroom_02\.xml: world geom \d+ is 'solid_x'.*'solid_00'"):
        load_scenes(names=["bathroom_02"], scenes_dir=d)


def test_scene_without_template_body_is_rejected(tmp_path):
    d = _copy_scenes(tmp_path, ["bedroom_05"])
    text = (d / "bedroom_05.xml").read_text()
    (d / "bedroom_05.xml").write_text(text.replace('name="agent_wz"', 'name="spin"'))
    with pytest.raises(SceneError, match=r"bedroom_05\.xml: template actuator 'agent_wz'"):
        load_scenes(names=["bedroom_05"], scenes_dir=d)


def test_show_draws_a_map(tmp_path):
    from gesjax.scenes.__main__ import main
    out = tmp_path / "k.png"
    assert main(["show", "kitchen_03", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    from gesjax.errors import run
    assert run(main, ["show", "kitchen_77", "--out", str(out)]) == 2


ISSUE_ORDER = """AlarmClock Apple ArmChair Bed Box Bread ButterKnife Chair CoffeeTable Cup DeskLamp
DiningTable FloorLamp Fork HandTowel HandTowelHolder Knife Laptop Newspaper PaperTowelRoll Plate
Plunger Poster Potato RemoteControl ShowerCurtain ShowerDoor SideTable Sofa Spoon Television
TissueBox ToiletPaper ToiletPaperHanger Tomato Towel TowelHolder Window""".split()


def test_catalog_is_complete_and_plausible():
    from gesjax.scenes.catalog import FURNITURE, TARGETS, room_categories
    assert CATEGORIES == tuple(ISSUE_ORDER)
    assert ROOM_TYPES == ("kitchen", "living_room", "bedroom", "bathroom")
    assert SPLITS == ("train", "val", "test") and CELL_SIZE == 0.25
    from gesjax.scenes.catalog import PALETTES
    for spec in TARGETS.values():
        assert set(spec.placement) <= {"surface", "floor", "wall"} and spec.placement
        assert all(0.005 < v <= 2.2 for _t, dims in spec.variants.values() for v in dims)
        assert set(spec.palettes) | set(spec.accents) <= set(PALETTES)
        assert set(spec.rooms) <= set(ROOM_TYPES)
    for rt in ROOM_TYPES:
        assert len(room_categories(rt)) >= 6
    for name in ("CounterTop", "Cabinet", "Fridge", "Stove", "ShelvingUnit", "Dresser", "Toilet",
                 "Bathtub", "Sink", "Nightstand", "TVStand"):
        assert name in FURNITURE
    # a small target is small, a large one large
    assert max(TARGETS["Apple"].dims) < 0.15 and min(TARGETS["Bed"].dims[:2]) > 1.0
    with pytest.raises(ValueError, match="unknown room type 'garage'"):
        room_categories("garage")


def test_geometry_rules_and_slot_overflow_are_enforced():
    from gesjax.scenes.generator import generate_room
    from gesjax.scenes.layout import Obj, Part
    from gesjax.scenes.mjcf import POOLS, SlotOverflow, assign_slots
    with pytest.raises(ValueError, match="unsupported geom shape 'cylinder'"):
        Part("cylinder", (0, 0, 0), (1, 1, 1), (1, 1, 1, 1))
    with pytest.raises(ValueError, match="only boxes may be solid"):
        Part("sphere", (0, 0, 0), (1, 1, 1), (1, 1, 1, 1), solid=True)
    room = generate_room("bathroom", 4)
    n_spheres = dict((p, n) for p, _s, _so, n in POOLS)["sphere"]
    ball = Part("sphere", (0, 0, 1), (0.05, 0.05, 0.05), (1, 0, 0, 1))
    room.objects.append(Obj("Balls", -1, [ball] * (n_spheres + 1)))
    with pytest.raises(SlotOverflow, match=r"bathroom_04: more than \d+ 'sphere' geoms"):
        assign_slots(room)


def test_a_scene_set_of_another_version_loads_with_its_own_slots(tmp_path):
    """The version-1 set kept in results/v1/ (fewer slots) loads for side-by-side benchmarks;
    a version-1 scene inside a set of this version is refused for breaking its slots."""
    v1_dir = SCENES_DIR.parent / "results" / "v1" / "scenes_mjcf"
    v1 = load_scenes(names=["kitchen_01", "kitchen_02"], scenes_dir=v1_dir)
    v2 = load_scenes(names=["kitchen_01", "kitchen_02"])
    assert v1.mj_model.ngeom < v2.mj_model.ngeom
    d = _copy_scenes(tmp_path, ["kitchen_01", "kitchen_02"])
    shutil.copy(v1_dir / "kitchen_02.xml", d / "kitchen_02.xml")
    with pytest.raises(SceneError, match=r"kitchen_02\.xml: \d+ world geoms, but the slot structure"):
        load_scenes(names=["kitchen_01", "kitchen_02"], scenes_dir=d)
