"""The stacked MJX model batches different scenes in one jit; nav geometry on a toy room."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax import SCENES_DIR
from gesjax.mjx_import import mjx
from gesjax.scenes import UNREACHABLE, load_scenes
from gesjax.scenes import nav

pytestmark = pytest.mark.slow  # steps MJX physics

NAMES = ["kitchen_03", "bathroom_11", "living_room_30", "bedroom_22"]


@pytest.fixture(scope="module")
def stacked():
    batch = load_scenes(names=NAMES)
    model, in_axes = batch.stacked_model()
    return batch, model, in_axes


def _pick(model, in_axes, idx):
    return jax.tree.map(lambda x, a: x[idx] if a == 0 else x, model, in_axes)


def test_vmapped_forward_matches_each_scenes_own_model(stacked):
    batch, model, in_axes = stacked
    assert set(batch.geom_fields) >= {"geom_pos", "geom_size", "geom_rgba", "geom_rbound"}

    @jax.jit
    @jax.vmap
    def xpos(idx):
        m = _pick(model, in_axes, idx)
        return mjx.forward(m, mjx.make_data(m)).geom_xpos

    order = jnp.array([2, 0, 3, 1, 0])
    out = np.asarray(xpos(order))
    for row, idx in enumerate(np.asarray(order)):
        m = mujoco.MjModel.from_xml_path(str(SCENES_DIR / f"{NAMES[idx]}.xml"))
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(out[row], d.geom_xpos, atol=1e-5)
    # the scenes really differ
    assert np.abs(out[0] - out[1]).max() > 0.5


def test_mjx_step_runs_and_the_agent_moves(stacked):
    batch, model, in_axes = stacked

    @jax.jit
    @jax.vmap
    def run(idx, qpos):
        m = _pick(model, in_axes, idx)
        d = mjx.make_data(m).replace(qpos=qpos, ctrl=jnp.array([0.5, 0.0, 1.0]))
        d = jax.lax.fori_loop(0, 4, lambda _, d: mjx.step(m, d), d)
        return d.qpos

    starts = []
    for s in range(2):
        i, j = np.argwhere(batch.start_mask[s])[0]
        x, y = batch.grid_origin[s] + np.array([j, i]) * 0.25
        starts.append([x, y, 0.0])
    q = np.asarray(run(jnp.arange(2), jnp.array(starts, jnp.float32)))
    assert np.isfinite(q).all()
    assert (q[:, 0] > np.array(starts)[:, 0] + 0.02).all()      # moved along +x
    assert (q[:, 2] > 0.05).all()                               # turned
    np.testing.assert_allclose(q[:, 1], np.array(starts)[:, 1], atol=1e-3)


def _toy(width=4.0, depth=4.0, boxes=()):
    """A walled toy room with extra solid boxes (lo, hi) and one target box."""
    lo, hi, solid, occ, inst = [], [], [], [], []
    W, D = width / 2, depth / 2
    for a, b in (((-W - .1, -D - .1, 0), (W + .1, -D, 2.5)), ((-W - .1, D, 0), (W + .1, D + .1, 2.5)),
                 ((-W - .1, -D, 0), (-W, D, 2.5)), ((W, -D, 0), (W + .1, D, 2.5))):
        lo.append(a), hi.append(b), solid.append(True), occ.append(True), inst.append(-1)
    for a, b in boxes:
        lo.append(a), hi.append(b), solid.append(True), occ.append(True), inst.append(-1)
    # the target: a small box on the floor in the room's west end
    lo.append((-1.6, -0.1, 0.0)), hi.append((-1.4, 0.1, 0.2))
    solid.append(False), occ.append(True), inst.append(0)
    return nav.compute_navigation(width, depth, np.array(lo), np.array(hi), np.array(solid),
                                  np.array(occ), np.array(inst), 1)


def test_nav_toy_room_sight_lines_and_detours():
    open_room = _toy()
    # a tall partition at x = 0 from the south wall up to y = 1.0 (a gap in the north)
    part = [((-0.05, -2.0, 0.0), (0.05, 1.0, 2.5))]
    walled = _toy(boxes=part)
    origin = open_room.origin
    # a cell 1.4 m east of the target, in the open: a success cell
    cell = lambda x, y: (int(round((y - origin[1]) / 0.25)), int(round((x - origin[0]) / 0.25)))
    near = cell(-0.125, -0.125)
    assert open_room.success[0][near]
    # cells east of the partition are out of reach (> 1.5 m) and must walk around it
    far = cell(1.375, -0.875)
    straight = open_room.geodesic[0][far]
    detour = walled.geodesic[0][far]
    assert straight < UNREACHABLE and detour > straight + 1.0
    # the partition's own cells are not navigable; the north gap is
    assert not walled.navigable[cell(-0.125, -0.875)]
    assert walled.navigable[cell(0.125, 1.375)]
    # a wall between camera and target hides it: a low box (0.5 m) does not hide a target
    # seen from 1.5 m, a 2 m one in between does
    low = _toy(boxes=[((-1.0, -0.6, 0.0), (-0.9, 0.6, 0.5))])
    high = _toy(boxes=[((-1.0, -0.6, 0.0), (-0.9, 0.6, 2.0))])
    east = cell(-0.375, 0.125)
    assert low.success[0][east] and not high.success[0][east]


def test_geodesic_hand_computed_and_no_corner_cutting():
    open3 = np.ones((3, 3), bool)
    src = np.zeros((1, 3, 3), bool)
    src[0, 0, 0] = True
    d = nav.geodesic_fields(open3, src)[0]
    r2 = 0.25 * np.sqrt(2)
    np.testing.assert_allclose(d, [[0, .25, .5], [.25, r2, .25 + r2], [.5, .25 + r2, 2 * r2]],
                               atol=1e-6)
    # a diagonal step between two blocked orthogonal neighbours is not allowed
    diag = np.array([[True, False], [False, True]])
    src2 = np.zeros((1, 2, 2), bool)
    src2[0, 0, 0] = True
    d2 = nav.geodesic_fields(diag, src2)[0]
    assert d2[0, 0] == 0 and d2[1, 1] == UNREACHABLE and d2[0, 1] == UNREACHABLE
    # one blocked orthogonal neighbour also forbids the diagonal: go round (0.5 m)
    corner = np.array([[True, True], [False, True]])
    d3 = nav.geodesic_fields(corner, src2)[0]
    np.testing.assert_allclose(d3[1, 1], 0.5)


def test_segment_box_test():
    lo, hi = np.array([[0.0, -1, -1]]), np.array([[1.0, 1, 1]])
    p0 = np.array([[-1.0, 0, 0], [-1.0, 0, 0], [-1.0, 2, 0], [2.0, 0, 0]])
    p1 = np.array([[2.0, 0, 0], [-0.1, 0, 0], [2.0, 2, 0], [1.5, 0.5, 0]])
    np.testing.assert_array_equal(nav.segments_blocked(p0, p1, lo, hi),
                                  [True, False, False, False])
