"""The fused ray caster against MuJoCo's C mj_ray and mjx.ray, per pixel."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax import machine
from gesjax.scenes.mjcf import agent_body_lines
from gesjax.sim import camera, raycast

RES = 32


def scene_xml(seed: int) -> str:
    """A closed-on-three-sides room with every primitive type, arbitrarily rotated (seeded),
    a transparent sphere, parked boxes below the floor and the agent capsule."""
    rng = np.random.default_rng(seed)

    def euler():
        return " ".join(f"{a:.1f}" for a in rng.uniform(-180, 180, 3))

    geoms = [
        '<geom name="floor" type="box" size="4 4 0.05" pos="0 0 -0.05"/>',
        '<geom name="wall_e" type="box" size="0.1 4 1.5" pos="4 0 1.5"/>',
        '<geom name="wall_n" type="box" size="4 0.1 1.5" pos="0 4 1.5"/>',
        '<geom name="wall_s" type="box" size="4 0.1 1.5" pos="0 -4 1.5" euler="0 0 3"/>',
        '<geom name="roof_e" type="box" size="1 4 0.05" pos="3 0 2.8"/>',
    ]
    for k in range(3):
        geoms.append(f'<geom name="yawbox{k}" type="box" size="0.3 0.2 {0.3 + 0.2 * k}" '
                     f'pos="{1.5 + k * 0.6} {rng.uniform(-2, 2):.2f} {0.3 + 0.2 * k}" '
                     f'euler="0 0 {rng.uniform(-180, 180):.1f}"/>')
    placed = [("box", "0.25 0.15 0.35"), ("box", "0.2 0.3 0.1"), ("sphere", "0.3"),
              ("sphere", "0.15"), ("capsule", "0.12 0.4"), ("capsule", "0.2 0.2"),
              ("ellipsoid", "0.4 0.15 0.25"), ("ellipsoid", "0.2 0.3 0.1")]
    for k, (kind, size) in enumerate(placed):
        x, y, z = 1.6 + 0.25 * k, -2.5 + 0.7 * k, rng.uniform(0.6, 2.2)
        geoms.append(f'<geom name="{kind}{k}" type="{kind}" size="{size}" '
                     f'pos="{x:.2f} {y:.2f} {z:.2f}" euler="{euler()}"/>')
    geoms.append('<geom name="ghost" type="sphere" size="0.4" pos="1.2 0 1.5" rgba="1 1 1 0"/>')
    for k in range(4):
        geoms.append(f'<geom name="parked{k}" type="box" size="0.2 0.2 0.2" '
                     f'pos="{k} 0 -30" euler="0 0 {20 * k}"/>')
    return f"""<mujoco>
  <asset><material name="agent_mat" rgba="1 1 1 1"/></asset>
  <worldbody>
    {chr(10).join(geoms)}
{chr(10).join(agent_body_lines('material="agent_mat"'))}
  </worldbody>
</mujoco>"""


class Scene:
    def __init__(self, seed):
        self.model = mujoco.MjModel.from_xml_string(scene_xml(seed))
        self.data = mujoco.MjData(self.model)
        self.agent = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "agent_geom")

    def place_agent(self, x, y, yaw):
        self.data.qpos[:3] = (x, y, yaw)
        mujoco.mj_forward(self.model, self.data)
        return raycast.geometry_from_data(self.data, self.model.geom_size, self.model.geom_rgba)

    def mj_ray_image(self, x, y, yaw, exclude_agent=True):
        """(t, geom id, normal) per pixel from MuJoCo's C mj_ray, float64."""
        origin, dirs = camera.camera_rays(x, y, yaw, RES)
        origin = np.asarray(origin, np.float64)
        dirs = np.asarray(dirs, np.float64).reshape(-1, 3)
        body = int(self.model.geom_bodyid[self.agent]) if exclude_agent else -1
        t, gid, normal = np.zeros(len(dirs)), np.zeros(len(dirs), np.int32), np.zeros_like(dirs)
        out_id, out_n = np.zeros(1, np.int32), np.zeros(3)
        for i, vec in enumerate(dirs):
            t[i] = mujoco.mj_ray(self.model, self.data, origin, vec, None, 1, body, out_id, out_n)
            gid[i], normal[i] = out_id[0], out_n
        normal *= -np.sign(np.sum(normal * dirs, -1, keepdims=True))   # face the camera
        return t.reshape(RES, RES), gid.reshape(RES, RES), normal.reshape(RES, RES, 3)


# Poses inside the room's free half (x < 1.2 keeps the camera out of every geom).
POSES = [(-1.0, 0.3, 0.2), (0.5, -1.5, 0.9), (-2.5, 2.0, -0.7), (0.8, 1.0, -0.2),
         (-0.5, -0.5, np.pi), (0.0, 2.5, -1.4)]


@pytest.fixture(scope="module")
def scenes():
    return [Scene(seed) for seed in (1, 2)]


@pytest.fixture(scope="module")
def cast_fns(scenes):
    model, agent = scenes[0].model, scenes[0].agent
    fns = {}
    for name, fast, exact_t in (("fast", True, None), ("exact", False, True),
                                ("fast_exact_t", True, True)):
        caster = raycast.Caster(model, exclude_geoms=[agent], fast_math=fast, exact_t=exact_t)
        fns[name] = jax.jit(lambda g, x, y, yaw, c=caster: c.cast(g, x, y, yaw, RES))
    fns[True] = fns["fast"]
    return fns


@pytest.mark.parametrize("variant", ["fast", "exact", "fast_exact_t"])
def test_matches_mj_ray_per_pixel(scenes, cast_fns, variant):
    misses = kinds = 0
    for scene in scenes:
        for pose in POSES:
            hits = cast_fns[variant](scene.place_agent(*pose), *pose)
            ref_t, ref_id, ref_n = scene.mj_ray_image(*pose)
            np.testing.assert_array_equal(np.asarray(hits.geom), ref_id)
            assert np.abs(np.asarray(hits.t) - ref_t).max() < 1e-3
            hit = ref_id >= 0
            assert np.abs(np.asarray(hits.normal)[hit] - ref_n[hit]).max() < 1e-2
            misses += int((~hit).sum())
            kinds |= sum(1 << int(scene.model.geom_type[g]) for g in np.unique(ref_id[hit]))
    assert misses > 0                                   # misses are compared too
    for t in raycast.SUPPORTED_TYPES:                   # every primitive type was seen
        assert kinds & (1 << t)


def test_matches_mjx_ray_reference(scenes, cast_fns):
    from gesjax.mjx_import import mjx

    scene, pose = scenes[0], POSES[0]
    geom = scene.place_agent(*pose)
    mjx_model, mjx_data = mjx.put_model(scene.model), mjx.put_data(scene.model, scene.data)
    body = int(scene.model.geom_bodyid[scene.agent])
    ref_t, ref_id = jax.jit(lambda d: raycast.mjx_reference_cast(
        mjx_model, d, *pose, RES, bodyexclude=body))(mjx_data)
    hits = cast_fns[True](geom, *pose)
    np.testing.assert_array_equal(np.asarray(hits.geom), np.asarray(ref_id))
    assert np.abs(np.asarray(hits.t) - np.asarray(ref_t)).max() < 1e-3


def test_transparent_geom_is_never_hit(scenes, cast_fns):
    scene = scenes[0]
    ghost = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, "ghost")
    pose = (0.0, 0.0, 0.0)                              # looking straight at the ghost
    hits = cast_fns[True](scene.place_agent(*pose), *pose)
    assert not np.any(np.asarray(hits.geom) == ghost)
    geom = scene.place_agent(*pose)
    opaque = geom._replace(rgba=geom.rgba.at[ghost, 3].set(1.0))
    shown = np.asarray(cast_fns[True](opaque, *pose).geom) == ghost
    assert shown[RES // 2, RES // 2] and shown.sum() > 20


def test_agent_geom_excluded(scenes, cast_fns):
    scene = scenes[0]
    pose = (-1.0, 0.3, 0.2)
    geom = scene.place_agent(*pose)
    assert not np.any(np.asarray(cast_fns[True](geom, *pose).geom) == scene.agent)
    caster = raycast.Caster(scene.model, fast_math=False)   # nothing excluded, exact capsules
    gid = np.asarray(jax.jit(lambda g: caster.cast(g, *pose, RES))(geom).geom)
    # The camera sits inside the agent capsule: every ray hits it from inside, like mj_ray.
    assert np.all(gid == scene.agent)
    _, ref_id, _ = scene.mj_ray_image(*pose, exclude_agent=False)
    np.testing.assert_array_equal(gid, ref_id)


def test_plan_drops_parked_geoms_without_changing_the_image(scenes, cast_fns):
    scene = scenes[1]
    caster = raycast.Caster(scene.model, exclude_geoms=[scene.agent])
    geom = scene.place_agent(*POSES[1])
    active = np.asarray(geom.xpos[:, 2] > -10)
    # Scene 0 keeps every geom; scene 1 also drops all ellipsoids (padding repeats a geom).
    second = active & (scene.model.geom_type != raycast.ELLIPSOID)
    plan = caster.plan(np.stack([active, second]))
    assert plan["yaw_box"].shape[1] < len(caster.groups["yaw_box"])
    assert plan["ellipsoid"].shape == (2, 2)
    cast = jax.jit(lambda g, p, x, y, yaw: caster.cast(g, x, y, yaw, RES, p))
    full = cast_fns[True](geom, *POSES[1])
    row0 = cast(geom, {k: v[0] for k, v in plan.items()}, *POSES[1])
    np.testing.assert_array_equal(np.asarray(row0.geom), np.asarray(full.geom))
    np.testing.assert_allclose(np.asarray(row0.t), np.asarray(full.t), atol=1e-6)
    # Dropped ellipsoids vanish from the second scene's image (the first pads the row).
    dropped = set(np.flatnonzero(scene.model.geom_type == raycast.ELLIPSOID)) \
        - set(plan["ellipsoid"][1])
    shown = 0
    for pose in POSES:
        geom = scene.place_agent(*pose)
        full_ids = np.asarray(cast_fns[True](geom, *pose).geom)
        row1 = np.asarray(cast(geom, {k: v[1] for k, v in plan.items()}, *pose).geom)
        shown += np.isin(full_ids, list(dropped)).sum()
        assert not np.isin(row1, list(dropped)).any()
    assert dropped and shown > 0
    with pytest.raises(ValueError, match="active must be bool"):
        caster.plan(active)


def test_batched_cast_matches_single(scenes, cast_fns):
    scene = scenes[0]
    geoms = [scene.place_agent(*p) for p in POSES[:3]]
    stacked = jax.tree.map(lambda *a: jnp.stack(a), *geoms)
    xs, ys, yaws = (jnp.asarray([p[k] for p in POSES[:3]], jnp.float32) for k in range(3))
    caster = raycast.Caster(scene.model, exclude_geoms=[scene.agent])
    batch = jax.jit(jax.vmap(lambda g, x, y, yaw: caster.cast(g, x, y, yaw, RES)))(
        stacked, xs, ys, yaws)
    for k, pose in enumerate(POSES[:3]):
        single = cast_fns[True](geoms[k], *pose)
        np.testing.assert_array_equal(np.asarray(batch.geom[k]), np.asarray(single.geom))
        np.testing.assert_allclose(np.asarray(batch.t[k]), np.asarray(single.t), atol=1e-5)


def test_yaw_box_detection(scenes):
    model = scenes[0].model
    name = lambda g: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)  # noqa: E731
    caster = raycast.Caster(model, exclude_geoms=[scenes[0].agent])
    yaw_names = {name(g) for g in caster.groups["yaw_box"]}
    assert {"floor", "wall_e", "wall_s", "yawbox0", "yawbox2"} <= yaw_names
    assert {"box0", "box1"} & yaw_names == set()        # arbitrarily rotated boxes
    assert {name(g) for g in caster.groups["box"]} == {"box0", "box1"}
    quat = np.tile(model.geom_quat, (2, 1, 1))
    wall = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall_e")
    quat[1, wall] = (np.cos(0.1), np.sin(0.1), 0, 0)     # tilted in the second scene
    tilted = raycast.Caster(model, exclude_geoms=[scenes[0].agent], scene_geom_quat=quat)
    assert wall in tilted.groups["box"] and wall not in tilted.groups["yaw_box"]


def test_bad_input_is_rejected(scenes):
    model = scenes[0].model
    caster = raycast.Caster(model)
    geom = scenes[0].place_agent(0.0, 0.0, 0.0)
    for res in (16, 225):
        with pytest.raises(ValueError, match="resolution must be in"):
            caster.cast(geom, 0.0, 0.0, 0.0, res)
    with pytest.raises(TypeError, match="resolution must be an int"):
        caster.cast(geom, 0.0, 0.0, 0.0, 64.0)
    with pytest.raises(ValueError, match="exclude_geoms"):
        raycast.Caster(model, exclude_geoms=[model.ngeom])
    with pytest.raises(ValueError, match="geometry for"):
        caster.cast(jax.tree.map(lambda a: a[:-1], geom), 0.0, 0.0, 0.0, RES)
    cyl = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom name="drum" type="cylinder" size="0.2 0.3"/></worldbody></mujoco>')
    with pytest.raises(ValueError, match="'drum' has unsupported type mjGEOM_CYLINDER"):
        raycast.Caster(cyl)


def test_camera_rays_convention():
    origin, dirs = camera.camera_rays(1.0, 2.0, np.pi / 2, RES)
    np.testing.assert_allclose(np.asarray(origin), [1.0, 2.0, camera.CAMERA_HEIGHT])
    dirs = np.asarray(dirs)
    # Looking along +y: the forward component of every ray is 1 (t is planar depth).
    np.testing.assert_allclose(dirs[..., 1], 1.0, atol=1e-6)
    assert dirs[0, 0, 2] > 0 > dirs[-1, 0, 2]            # row 0 is the top
    assert dirs[0, 0, 0] < 0 < dirs[0, -1, 0]            # facing +y, +x is to the right
    # 90 degrees horizontal FOV: the outermost pixel centres sit just inside +-45 degrees.
    u, v = camera.pixel_offsets(RES)
    np.testing.assert_allclose(u[-1], 1 - 1 / RES, rtol=1e-6)
    np.testing.assert_allclose(v, -u, rtol=1e-6)


@pytest.mark.gpu
def test_gpu_fast_math_matches_mjx_ray_in_a_batch(scenes):
    """On the device (hardware rsqrt, TF32 matmuls by default), 64x64 images still agree
    with mjx.ray (run at full matmul precision)."""
    from gesjax.mjx_import import mjx

    scene, res = scenes[0], 64
    body = int(scene.model.geom_bodyid[scene.agent])
    caster = raycast.Caster(scene.model, exclude_geoms=[scene.agent])
    assert caster.unroll == machine.default("caster_unroll", "gpu")
    mjx_model = mjx.put_model(scene.model)
    for pose in POSES:
        geom = scene.place_agent(*pose)
        hits = jax.jit(lambda g: caster.cast(g, *pose, res))(geom)
        with jax.default_matmul_precision("highest"):
            ref_t, ref_id = jax.jit(lambda d: raycast.mjx_reference_cast(
                mjx_model, d, *pose, res, bodyexclude=body))(mjx.put_data(scene.model, scene.data))
        same = np.asarray(hits.geom) == np.asarray(ref_id)
        err = np.abs(np.asarray(hits.t) - np.asarray(ref_t))[same]
        assert same.mean() > 0.999, (pose, same.mean())
        assert err.max() < 1e-3, (pose, err.max())


def test_unrolled_running_minimum_matches_the_reduction(scenes, cast_fns):
    scene = scenes[1]
    caster = raycast.Caster(scene.model, exclude_geoms=[scene.agent], unroll=4)
    assert len(caster.groups["yaw_box"]) > 4 >= len(caster.groups["sphere"])  # both code paths
    cast = jax.jit(lambda g, x, y, yaw: caster.cast(g, x, y, yaw, RES))
    for pose in POSES[:2]:
        geom = scene.place_agent(*pose)
        a, b = cast(geom, *pose), cast_fns[True](geom, *pose)
        np.testing.assert_array_equal(np.asarray(a.geom), np.asarray(b.geom))
        np.testing.assert_allclose(np.asarray(a.t), np.asarray(b.t), atol=1e-6)
    with pytest.raises(ValueError, match="unroll must be"):
        raycast.Caster(scene.model, unroll=-1)


def test_real_scenes_of_every_room_type_match_mj_ray():
    """One validation scene per room type, random agent and human poses, the env's plan."""
    import copy

    from gesjax.scenes import CELL_SIZE, ROOM_TYPES, load_scenes

    batch = load_scenes(None, names=[f"{room}_21" for room in ROOM_TYPES])
    template = batch.mj_model
    agent = mujoco.mj_name2id(template, mujoco.mjtObj.mjOBJ_GEOM, "agent_geom")
    human = template.body_mocapid[mujoco.mj_name2id(template, mujoco.mjtObj.mjOBJ_BODY, "human")]
    caster = raycast.Caster(template, exclude_geoms=[agent],
                            scene_geom_quat=batch.geom_fields["geom_quat"])
    parked = (template.geom_bodyid == 0) & (batch.geom_fields["geom_pos"][..., 2] < -10)
    plan = caster.plan(~parked)
    cast = jax.jit(lambda g, p, x, y, yaw: caster.cast(g, x, y, yaw, RES, p))
    rng = np.random.default_rng(7)
    for s in range(len(batch.names)):
        model = copy.copy(template)
        for field, values in batch.geom_fields.items():
            getattr(model, field)[:] = values[s]
        data = mujoco.MjData(model)
        cells = np.argwhere(batch.navigable[s])
        for _ in range(2):
            (x, y), (hx, hy) = batch.grid_origin[s] + cells[rng.integers(0, len(cells), 2)][
                :, ::-1] * CELL_SIZE
            yaw = rng.uniform(-np.pi, np.pi)
            data.qpos[:3] = (x, y, yaw)
            data.mocap_pos[human] = (hx, hy, 0.0)
            mujoco.mj_forward(model, data)
            geom = raycast.geometry_from_data(data, model.geom_size, model.geom_rgba)
            hits = cast(geom, {k: v[s] for k, v in plan.items()}, x, y, yaw)
            origin, dirs = camera.camera_rays(x, y, yaw, RES)
            ref_t = np.zeros(RES * RES)
            ref_id = np.zeros(RES * RES, np.int32)
            ray_id = np.zeros(1, np.int32)
            for i, vec in enumerate(np.asarray(dirs, np.float64).reshape(-1, 3)):
                ref_t[i] = mujoco.mj_ray(model, data, np.asarray(origin, np.float64), vec, None,
                                         1, int(model.geom_bodyid[agent]), ray_id)
                ref_id[i] = ray_id[0]
            assert np.abs(np.asarray(hits.t).ravel() - ref_t).max() < 1e-3, batch.names[s]
            assert (np.asarray(hits.geom).ravel() == ref_id).mean() > 0.99
