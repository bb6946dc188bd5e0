"""RGB-D and segmentation images from the renderer."""

import jax
import mujoco
import numpy as np
import pytest

from gesjax.scenes.mjcf import agent_body_lines
from gesjax.sim import raycast, render

RES = 32
AGENT = "\n".join(agent_body_lines(""))
XML = f"""<mujoco>
  <worldbody>
    <geom name="floor" type="box" size="20 20 0.05" pos="0 0 -0.05" rgba="0.5 0.5 0.5 1"/>
    <geom name="wall" type="box" size="0.1 20 1.0" pos="3.1 0 1.0" rgba="0.9 0.2 0.2 1"/>
    <geom name="far_wall" type="box" size="0.1 20 3" pos="-12.1 0 3" rgba="0.2 0.2 0.9 1"/>
    <geom name="cube" type="box" size="0.5 0.5 0.5" pos="0 5 1.5" euler="0 0 45" rgba="1 1 1 1"/>
    <geom name="ball" type="sphere" size="0.4" pos="2 -1 1.5" rgba="0.2 0.9 0.2 1"/>
{AGENT}
  </worldbody>
</mujoco>"""


@pytest.fixture(scope="module")
def world():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ids = {name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
           for name in ("floor", "wall", "far_wall", "cube", "ball", "agent_geom")}
    caster = raycast.Caster(model, exclude_geoms=[ids["agent_geom"]])
    geom = raycast.geometry_from_data(data, model.geom_size, model.geom_rgba)
    draw = jax.jit(lambda g, x, y, yaw: render.render(caster, g, x, y, yaw, RES,
                                                      segmentation=True))
    return model, data, ids, caster, geom, draw


def test_depth_is_planar_clipped_and_normalised(world):
    _, _, ids, _, geom, draw = world
    out = draw(geom, 0.0, 0.0, 0.0)                     # facing the wall 3 m ahead
    seg, depth = np.asarray(out["segmentation"]), np.asarray(out["depth"])[..., 0]
    assert out["depth"].shape == (RES, RES, 1) and out["depth"].dtype == np.float32
    on_wall = seg == ids["wall"]
    assert on_wall.sum() > RES * RES // 4
    np.testing.assert_allclose(depth[on_wall], 0.3, atol=1e-5)   # planar depth 3 m -> 0.3
    assert np.all(depth[seg == -1] == 1.0)               # misses (above the wall) read 1
    assert (seg == -1).sum() > 0
    back = draw(geom, 0.0, 0.0, np.pi)                   # far wall 12 m away: clipped to 1
    back_seg = np.asarray(back["segmentation"])
    assert (back_seg == ids["far_wall"]).sum() > 0
    assert np.all(np.asarray(back["depth"])[..., 0][back_seg == ids["far_wall"]] == 1.0)


def test_rgb_range_and_shading_separates_box_faces(world):
    model, _, ids, caster, geom, draw = world
    pose = (0.0, 2.0, np.pi / 2)                         # a cube corner faces the camera
    out = draw(geom, *pose)
    rgb = np.asarray(out["rgb"])
    assert rgb.shape == (RES, RES, 3) and rgb.dtype == np.float32
    assert rgb.min() >= 0.0 and rgb.max() <= 1.0
    seg = np.asarray(out["segmentation"])
    normals = np.asarray(jax.jit(lambda g: caster.cast(g, *pose, RES))(geom).normal)
    cube = seg == ids["cube"]
    faces = {tuple(np.round(n, 3)) for n in normals[cube]}
    assert len(faces) >= 2                               # two side faces (and maybe the top)
    means = [rgb[cube & np.all(np.abs(normals - f) < 1e-3, -1)].mean() for f in faces]
    assert max(means) - min(means) > 0.03                # faces read apart
    assert np.all(rgb[seg == -1] == 0.0)                 # background
    # Colour follows the geom's rgba: the red wall reads red.
    front = draw(geom, 0.0, 0.0, 0.0)
    red = np.asarray(front["rgb"])[np.asarray(front["segmentation"]) == ids["wall"]]
    assert len(red) and np.all(red[:, 0] > 3 * red[:, 1])


def test_segmentation_ids_match_mj_ray(world):
    model, data, ids, _, geom, draw = world
    pose = (0.0, 0.0, -0.35)                             # ball, wall and floor in view
    seg = np.asarray(draw(geom, *pose)["segmentation"])
    assert {ids["ball"], ids["wall"], ids["floor"], -1} <= set(np.unique(seg).tolist())
    from gesjax.sim import camera
    origin, dirs = camera.camera_rays(*pose, RES)
    body = int(model.geom_bodyid[ids["agent_geom"]])
    ref, out_id = np.zeros((RES, RES), np.int32), np.zeros(1, np.int32)
    for (i, j), vec in np.ndenumerate(np.empty((RES, RES))):
        mujoco.mj_ray(model, data, np.asarray(origin, np.float64),
                      np.asarray(dirs[i, j], np.float64), None, 1, body, out_id)
        ref[i, j] = out_id[0]
    np.testing.assert_array_equal(seg, ref)


def test_segmentation_is_optional(world):
    _, _, _, caster, geom, _ = world
    out = jax.jit(lambda g: render.render(caster, g, 0.0, 0.0, 0.0, RES))(geom)
    assert set(out) == {"rgb", "depth"}
