"""Where a Stop succeeds and how far away that is, from the same test that decides success
while an episode runs.

A Stop succeeds (``gesjax.sim.env.GesThorEnv.target_visible``) when the agent stands within
``SUCCESS_DISTANCE`` of the target instance's box footprint and, at its heading, one of the
instance's 9 sample points lies in the 90° view with the first geom that a ray from the camera
meets on its way there belonging to the instance. This module runs that test ahead of time
with MuJoCo's own ray caster (``mj_multiRay`` on the compiled scene: the agent's body
excluded, the human moved out of the room, since it stands elsewhere in every episode) at
every node of a grid ``FINE`` times finer than the navigation cells, over the agent's 24
headings: a node succeeds if some heading does.

Geodesic distances are shortest paths over the free nodes (the agent disk clears every solid
footprint) with any-angle moves: every primitive step of at most ``MAX_STEP`` nodes along
each axis whose segment stays on free nodes. Their directions are never more than 7° apart,
so a path's length is within 0.8% of the straight line it follows, and a successful episode
can rarely have walked less than the shortest path its SPL divides by. The navigation cells
(``gesjax.scenes.nav``) take the values of the nodes at their centres.
"""

from __future__ import annotations

from math import gcd

import mujoco
import numpy as np

from . import nav
from .catalog import AGENT_RADIUS, CAMERA_HEIGHT, CELL_SIZE, SUCCESS_DISTANCE, UNREACHABLE
from .mjcf import PARK_Z

FINE = 4
NODE = CELL_SIZE / FINE
MAX_STEP = 4
NUM_HEADINGS = 24
#: Where the success test looks at a target: its box centre and 8 points at 0.7 of its
#: half-extents (the env's VISIBILITY_SAMPLES).
SAMPLES = np.array([[0, 0, 0]] + [[x, y, z] for x in (-0.7, 0.7) for y in (-0.7, 0.7)
                                  for z in (-0.7, 0.7)], np.float64)
#: The human is moved this far below the floor while the success test is run.
HUMAN_AWAY_Z = -100.0


def node_grid(width: float, depth: float):
    """(origin xy, (NH, NW)) of the fine grid: nodes at (-W/2 + b·NODE, -D/2 + a·NODE), so
    cell (i, j)'s centre is node (FINE·i + FINE/2, FINE·j + FINE/2)."""
    _, (gh, gw) = nav.grid_geometry(width, depth)
    return np.array([-width / 2, -depth / 2]), (FINE * gh + 1, FINE * gw + 1)


def node_xy(origin, shape) -> np.ndarray:
    nh, nw = shape
    b, a = np.meshgrid(np.arange(nw), np.arange(nh))
    return np.stack([origin[0] + b * NODE, origin[1] + a * NODE], axis=-1)


def free_nodes(xy, lo, hi, solid) -> np.ndarray:
    """bool[NH, NW]: the agent disk at the node clears every solid footprint in its height."""
    sel = np.asarray(solid, bool) & (lo[:, 2] < nav.AGENT_HEIGHT) & (hi[:, 2] > 0.0)
    if not sel.any():
        return np.ones(xy.shape[:2], bool)
    return (nav._rect_distance(xy, lo[sel], hi[sel]) > AGENT_RADIUS).all(axis=-1)


def in_view(cams, points) -> np.ndarray:
    """bool[N, H, M]: sample point m in the 90° view of a camera at cams[n] (x, y, z) turned to
    heading h (h·15°, counter-clockwise from +x), as the env's success test has it."""
    yaw = np.arange(NUM_HEADINGS) * np.deg2rad(360.0 / NUM_HEADINGS)
    c, s = np.cos(yaw), np.sin(yaw)
    v = points[None, :, :] - cams[:, None, :]                        # [N, M, 3]
    ahead = v[:, None, :, 0] * c[None, :, None] + v[:, None, :, 1] * s[None, :, None]
    side = v[:, None, :, 0] * s[None, :, None] - v[:, None, :, 1] * c[None, :, None]
    up = np.broadcast_to(v[:, None, :, 2], ahead.shape)
    return (ahead > 0) & (np.abs(side) <= ahead) & (np.abs(up) <= ahead)


class RayScene:
    """A compiled scene posed for the success test's rays (mj_multiRay)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)
        human = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "human")
        if human >= 0 and model.body_mocapid[human] >= 0:
            self.data.mocap_pos[model.body_mocapid[human]] = (0.0, 0.0, HUMAN_AWAY_Z)
        mujoco.mj_kinematics(model, self.data)
        self.agent_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "agent")

    def first_geoms(self, cam, points, cutoff: float = 1e6) -> np.ndarray:
        """int32[M]: the first geom each ray from ``cam`` towards ``points[m]`` meets (-1: none
        within ``cutoff`` metres)."""
        vec = points - cam
        vec = vec / np.linalg.norm(vec, axis=1, keepdims=True)
        n = len(points)
        geomid = np.full(n, -1, np.int32)
        dist = np.zeros(n)
        mujoco.mj_multiRay(self.model, self.data, np.asarray(cam, np.float64),
                           np.ascontiguousarray(vec).reshape(-1), None, True, self.agent_body,
                           geomid, dist, None, n, cutoff)
        return geomid


def success_nodes(rays: RayScene, xy, free, inst_lo, inst_hi, geom_instance) -> np.ndarray:
    """bool[I, NH, NW]: free nodes where a Stop at some heading succeeds for instance k."""
    n = inst_lo.shape[0]
    out = np.zeros((n,) + xy.shape[:2], bool)
    for k in range(n):
        gap = np.maximum(np.maximum(inst_lo[k, :2] - xy, xy - inst_hi[k, :2]), 0.0)
        near = free & (np.hypot(gap[..., 0], gap[..., 1]) <= SUCCESS_DISTANCE)
        idx = np.argwhere(near)
        if idx.size == 0:
            continue
        cams = np.concatenate([xy[idx[:, 0], idx[:, 1]], np.full((len(idx), 1), CAMERA_HEIGHT)],
                              axis=1)
        centre, half = (inst_lo[k] + inst_hi[k]) / 2, (inst_hi[k] - inst_lo[k]) / 2
        points = centre + SAMPLES * half
        view = in_view(cams, points)                                  # [N, H, M]
        looked_at = view.any(axis=1)                                  # [N, M]
        corners = np.stack(np.meshgrid(*zip(inst_lo[k], inst_hi[k]), indexing="ij"), -1)
        corners = corners.reshape(-1, 3)
        hit = np.zeros(looked_at.shape, bool)
        for r in np.nonzero(looked_at.any(axis=1))[0]:
            # A hit on the instance lies inside its box, so nothing beyond the box's farthest
            # corner can come first: those geoms are skipped.
            reach = float(np.linalg.norm(corners - cams[r], axis=1).max()) + 0.01
            m = np.nonzero(looked_at[r])[0]
            g = rays.first_geoms(cams[r], points[m], reach)
            hit[r, m] = (g >= 0) & (geom_instance[np.maximum(g, 0)] == k)
        ok = (view & hit[:, None, :]).any(axis=(1, 2))
        out[k, idx[ok, 0], idx[ok, 1]] = True
    return out


def steps() -> list[tuple[int, int]]:
    """The any-angle moves: primitive (di, dj) with max(|di|, |dj|) <= MAX_STEP."""
    r = range(-MAX_STEP, MAX_STEP + 1)
    return [(di, dj) for di in r for dj in r if (di or dj) and gcd(abs(di), abs(dj)) == 1]


def _step_ok(free, di, dj) -> np.ndarray:
    """bool[NH, NW]: the move (di, dj) from a node stays on free nodes (both ends, and the
    nodes on either side of every point where the segment crosses a grid line)."""
    nh, nw = free.shape
    pad = MAX_STEP + 1
    f = np.zeros((nh + 2 * pad, nw + 2 * pad), bool)
    f[pad:pad + nh, pad:pad + nw] = free

    def at(oi, oj):
        return f[pad + oi:pad + oi + nh, pad + oj:pad + oj + nw]

    ok = free & at(di, dj)
    n = max(abs(di), abs(dj))
    for s in range(1, n):
        ti, tj = di * s / n, dj * s / n
        for oi in {int(np.floor(ti)), int(np.ceil(ti))}:
            for oj in {int(np.floor(tj)), int(np.ceil(tj))}:
                ok &= at(oi, oj)
    return ok


def geodesic_nodes(free, sources) -> np.ndarray:
    """float32[I, NH, NW]: metres from each node to the nearest of its instance's sources over
    the any-angle moves (UNREACHABLE where none can be reached)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    nh, nw = free.shape
    ids = np.arange(nh * nw).reshape(nh, nw)
    rows, cols, lengths = [], [], []
    for di, dj in steps():
        if (di, dj) < (0, 0):                    # each undirected edge once
            continue
        ok = _step_ok(free, di, dj)
        a, b = np.nonzero(ok)
        rows.append(ids[a, b])
        cols.append(ids[a + di, b + dj])
        lengths.append(np.full(len(a), NODE * np.hypot(di, dj)))
    graph = coo_matrix((np.concatenate(lengths), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(nh * nw, nh * nw)).tocsr()
    out = np.full((sources.shape[0], nh, nw), UNREACHABLE, np.float32)
    for k in range(sources.shape[0]):
        src = np.nonzero((sources[k] & free).reshape(-1))[0]
        if src.size == 0:
            continue
        dist = dijkstra(graph, directed=False, indices=src, min_only=True)
        dist = np.where(np.isfinite(dist), dist, UNREACHABLE).reshape(nh, nw)
        out[k] = np.round(dist, 5)
    return out


def at_cells(node_values) -> np.ndarray:
    """[..., GH, GW]: the values of the nodes at the navigation cells' centres."""
    h = FINE // 2
    return node_values[..., h::FINE, h::FINE]


def navigation(model: mujoco.MjModel, width: float, depth: float, lo, hi, solid,
               geom_instance, n_instances: int) -> nav.NavResult:
    """Navigation cells, success sets and geodesic fields of a compiled scene.

    ``lo``, ``hi``, ``solid``: world boxes of the scene's live world geoms (what blocks the
    agent); ``geom_instance[g]``: the target instance of model geom g (-1 for none), so the
    rays' first geoms can be told apart.
    """
    lo = np.round(np.asarray(lo, np.float64), 6)
    hi = np.round(np.asarray(hi, np.float64), 6)
    solid = np.asarray(solid, bool)
    geom_instance = np.asarray(geom_instance)
    origin, shape = nav.grid_geometry(width, depth)
    navigable = nav.navigable_cells(origin, shape, lo, hi, solid)
    n_origin, n_shape = node_grid(width, depth)
    xy = node_xy(n_origin, n_shape)
    free = free_nodes(xy, lo, hi, solid)
    inst_lo, inst_hi = instance_boxes(model, geom_instance, n_instances)
    succ_nodes = success_nodes(RayScene(model), xy, free, inst_lo, inst_hi, geom_instance)
    geodesic = np.where(navigable[None], at_cells(geodesic_nodes(free, succ_nodes)),
                        np.float32(UNREACHABLE))
    success = at_cells(succ_nodes) & navigable[None]
    labels = nav.components(navigable)
    if navigable.any():
        ids, counts = np.unique(labels[navigable], return_counts=True)
        main = labels == ids[np.argmax(counts)]
    else:
        main = navigable.copy()
    reachable = ((geodesic < UNREACHABLE) & main[None]).reshape(n_instances, -1).any(axis=1) \
        if n_instances else np.zeros(0, bool)
    start = navigable & (geodesic < UNREACHABLE).all(axis=0)
    return nav.NavResult(origin, navigable, success, geodesic.astype(np.float32), start, main,
                         reachable)


def model_navigation(m: mujoco.MjModel, geom_instance, n_instances: int, width: float,
                     depth: float) -> nav.NavResult:
    """``navigation`` of a compiled scene model: its live world geoms (not parked below the
    floor) block, those that collide with the agent hold it back."""
    lo, hi = world_boxes(m)
    live = (m.geom_bodyid == 0) & (m.geom_pos[:, 2] > PARK_Z + 1.0)
    solid = live & ((m.geom_conaffinity | m.geom_contype) > 0)
    return navigation(m, width, depth, lo[live], hi[live], solid[live], geom_instance,
                      n_instances)


def instance_boxes(model: mujoco.MjModel, geom_instance, n_instances: int):
    """(lo, hi) float64[I, 3]: each instance's box over its geoms' world boxes."""
    lo, hi = world_boxes(model)
    geom_instance = np.asarray(geom_instance)
    inst_lo = np.array([lo[geom_instance == k].min(axis=0) for k in range(n_instances)])
    inst_hi = np.array([hi[geom_instance == k].max(axis=0) for k in range(n_instances)])
    return inst_lo.reshape(-1, 3), inst_hi.reshape(-1, 3)


def _quat_mats(q):
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def world_boxes(m) -> tuple[np.ndarray, np.ndarray]:
    """World AABBs (lo, hi) of all geoms at their model pose (world-body geoms are static);
    ``m`` needs ``geom_type``, ``geom_pos``, ``geom_quat`` and ``geom_size``."""
    R = np.abs(_quat_mats(m.geom_quat))
    size = m.geom_size
    half = np.einsum("gij,gj->gi", R, size)
    t = m.geom_type
    sph = t == mujoco.mjtGeom.mjGEOM_SPHERE
    half[sph] = size[sph, :1]
    cap = t == mujoco.mjtGeom.mjGEOM_CAPSULE
    half[cap] = R[cap, :, 2] * size[cap, 1:2] + size[cap, 0:1]
    return m.geom_pos - half, m.geom_pos + half
