"""Planar move-and-slide physics: the MJX MoveAhead (``physics.act``) as 2-D geometry.

The agent is a vertical capsule and moves only in x, y; everything it collides with is a
world box turned about z (``wall_*``, ``solid_*``) or a vertical sphere/capsule of the mocap
human. Seen from above the agent is a disk among rotated rectangles and a few disks. A
MoveAhead is the MJX path's step structure: ``substeps`` equal increments of the 0.25 m move
and one settling step. Each step takes the contacts at its start (signed distance of the
agent disk to every obstacle; those it overlaps are in contact, as MJX's are) and solves
what MJX's constraint solver solves with its one-step contact stiffness: the displacement
nearest to the increment that leaves every overlap along the obstacle's signed-distance
gradient (frictionless: a move at an angle to a wall slides along it, into a corner it
stops). What an increment runs into is pushed out by the next step, as an MJX step sees the
contacts at its start; the settling step ends every action without overlap (but for the
residual ``CONTACT_RESIDUAL``). Rotations and Stop run the same steps with a zero increment
and never count as collisions.

Where an obstacle only reaches part of the agent's height (a geom below the capsule's
cylinder, say a 4 cm floor mat) the capsule's rounded end meets it at a smaller horizontal
distance; each obstacle carries that exact horizontal contact distance (``clearance``,
``reach``), from the same capsule-vs-geom distance MuJoCo's collider uses.

Static data is taken once from the model fields the env already holds
(``scene_footprints(mj_model, geom_fields)``, ``human_shape(mj_model)``); ``move`` is pure
JAX (jit / vmap over envs). The MJX path stays the reference: ``tests/test_planar.py``
compares both.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gesjax.sim import physics

#: The contacts (those a step's increment violates most) whose constraints its solution may
#: rest on (in 2-D at most two of them bind at once).
QP_CONTACTS = 6
#: Projection iterations of a step whose contacts cannot all be met (the agent overlapping
#: obstacles on opposite sides): each onto the most violated contact.
PROJECTION_ITERATIONS = 4
#: A push-out leaves the agent this far (metres) inside what it touches, as MJX's soft
#: contacts leave a residual overlap: the obstacle is still in contact at the next step, which
#: then slides along it instead of moving into it.
CONTACT_RESIDUAL = 1e-5
#: Slack (metres) of the test that a candidate step meets every contact.
_FEASIBLE = 1e-6
#: Contact normals whose cross product is smaller than this are parallel (no corner).
_PARALLEL = 1e-6
#: A world geom's quaternion may deviate from a pure yaw by this much (x, y components).
YAW_TOLERANCE = 1e-4
_TINY = 1e-9


class Footprints(NamedTuple):
    """2-D footprints of the solid world boxes (leading axes: scenes, then K slots)."""

    centre: np.ndarray       # float32[..., K, 2] box centre xy
    half: np.ndarray         # float32[..., K, 2] half-extents along the box's own x, y
    yaw: np.ndarray          # float32[..., K] rotation about z (radians)
    clearance: np.ndarray    # float32[..., K] agent-centre distance from the footprint at contact
    valid: np.ndarray        # bool[..., K] a real obstacle (not padding, parked or out of reach)
    geom: np.ndarray         # int32[..., K] geom id (-1 padding)


class HumanShape(NamedTuple):
    """The human's colliding geoms as disks in its own frame (x forward, y left)."""

    offset: np.ndarray       # float32[H, 2] disk centre in the human frame
    reach: np.ndarray        # float32[H] centre-to-centre distance of agent and disk at contact
    geom: np.ndarray         # int32[H] geom ids


class Disks(NamedTuple):
    """Disk obstacles in the world (the placed human)."""

    centre: jnp.ndarray      # float32[H, 2]
    reach: jnp.ndarray       # float32[H]


class AgentShape(NamedTuple):
    radius: float
    z_lo: float              # the capsule's segment (its cylinder part), world z
    z_hi: float


def _collides_with(mj_model: mujoco.MjModel, geom: int, other) -> np.ndarray:
    """bool[...]: MuJoCo's contype/conaffinity rule between ``geom`` and geoms ``other``."""
    ct, ca = mj_model.geom_contype, mj_model.geom_conaffinity
    return ((ct[geom] & ca[other]) | (ct[other] & ca[geom])) != 0


def _quat_z_axis(q) -> np.ndarray:
    """The rotated z axis [..., 3] of quaternions (w, x, y, z) [..., 4]."""
    w, x, y, z = (q[..., i] for i in range(4))
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1)


def agent_shape(mj_model: mujoco.MjModel) -> AgentShape:
    """The agent capsule's radius and segment heights (it must be a vertical capsule)."""
    g = physics.agent_layout(mj_model, with_contacts=False).geom
    if mj_model.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
        raise ValueError("planar physics: agent_geom must be a capsule")
    if abs(abs(_quat_z_axis(mj_model.geom_quat[g])[2]) - 1) > YAW_TOLERANCE:
        raise ValueError("planar physics: agent_geom must be a vertical capsule")
    r, half_len = (float(v) for v in mj_model.geom_size[g, :2])
    z = float(mj_model.geom_pos[g, 2])
    return AgentShape(r, z - half_len, z + half_len)


def _contact_distance(agent: AgentShape, lo, hi, reach):
    """Horizontal contact distance between the agent's segment and a vertical interval
    [lo, hi] whose shapes touch at 3-D distance ``reach``: sqrt(reach² - dz²), where dz is
    the vertical gap of the two intervals; NaN where they never touch."""
    dz = np.maximum(np.maximum(lo - agent.z_hi, agent.z_lo - hi), 0.0)
    with np.errstate(invalid="ignore"):
        return np.where(dz < reach, np.sqrt(np.maximum(reach ** 2 - dz ** 2, 0.0)), np.nan)


def scene_footprints(mj_model: mujoco.MjModel, geom_fields: dict) -> Footprints:
    """Footprints of every scene (numpy, leading axis S) of the world geoms the agent
    collides with, from the stacked ``geom_pos`` / ``geom_quat`` / ``geom_size`` (and
    ``geom_rbound``, else the model's) fields.

    Only geoms whose z-extent comes within the agent capsule's reach are valid (parked slots
    are not). They must be boxes turned about z only; anything else raises a ValueError
    naming the geom. Valid footprints come first, padded to the largest count over scenes.
    """
    agent = agent_shape(mj_model)
    g_agent = physics.agent_layout(mj_model, with_contacts=False).geom
    ngeom = mj_model.ngeom
    ids = np.nonzero((mj_model.geom_bodyid == 0)
                     & _collides_with(mj_model, g_agent, np.arange(ngeom)))[0]
    pos = np.asarray(geom_fields["geom_pos"], np.float64)[:, ids]
    quat = np.asarray(geom_fields["geom_quat"], np.float64)[:, ids]
    size = np.asarray(geom_fields["geom_size"], np.float64)[:, ids]
    rbound = np.asarray(geom_fields.get("geom_rbound", mj_model.geom_rbound[None]),
                        np.float64)[:, ids]
    is_box = mj_model.geom_type[ids] == mujoco.mjtGeom.mjGEOM_BOX
    # Every geom whose bounding sphere comes within reach must be a box turned about z ...
    near = np.isfinite(_contact_distance(agent, pos[..., 2] - rbound, pos[..., 2] + rbound,
                                         agent.radius))
    for s, k in zip(*np.nonzero(near)):
        name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_GEOM, int(ids[k]))
        if not is_box[k]:
            raise ValueError(f"planar physics: colliding world geom {name!r} is not a box "
                             "(only boxes are supported; use EnvConfig.physics='mjx')")
        q = quat[s, k] / np.linalg.norm(quat[s, k])
        if np.abs(q[1:3]).max() > YAW_TOLERANCE:
            raise ValueError(f"planar physics: world box {name!r} (scene {s}) is rotated about "
                             f"a horizontal axis (quat {np.round(q, 4).tolist()}); only yaw "
                             "rotations are supported (use EnvConfig.physics='mjx')")
    # ... which then spans pos_z ± size_z.
    clearance = _contact_distance(agent, pos[..., 2] - size[..., 2], pos[..., 2] + size[..., 2],
                                  agent.radius)
    live = near & np.isfinite(clearance)
    if np.any(mj_model.geom_margin[ids] != 0) or mj_model.geom_margin[g_agent] != 0:
        raise ValueError("planar physics: contact margins must be 0")
    yaw = 2.0 * np.arctan2(quat[..., 3], quat[..., 0])
    S = pos.shape[0]
    K = max(int(live.sum(1).max()), 1)
    out = Footprints(centre=np.zeros((S, K, 2), np.float32), half=np.zeros((S, K, 2), np.float32),
                     yaw=np.zeros((S, K), np.float32), clearance=np.zeros((S, K), np.float32),
                     valid=np.zeros((S, K), bool), geom=np.full((S, K), -1, np.int32))
    for s in range(S):
        sel = np.nonzero(live[s])[0]
        n = len(sel)
        out.centre[s, :n] = pos[s, sel, :2]
        out.half[s, :n] = size[s, sel, :2]
        out.yaw[s, :n] = yaw[s, sel]
        out.clearance[s, :n] = clearance[s, sel]
        out.valid[s, :n] = True
        out.geom[s, :n] = ids[sel]
    return out


def human_shape(mj_model: mujoco.MjModel) -> HumanShape:
    """The human's geoms that collide with the agent (by the model's collision bits), as
    disks in the human's frame: vertical capsules and spheres only (else a ValueError)."""
    body = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "human")
    if body < 0:
        raise ValueError("scene model has no body named 'human'")
    agent = agent_shape(mj_model)
    g_agent = physics.agent_layout(mj_model, with_contacts=False).geom
    ids = np.nonzero((mj_model.geom_bodyid == body)
                     & _collides_with(mj_model, g_agent, np.arange(mj_model.ngeom)))[0]
    offsets, reaches, kept = [], [], []
    for g in ids:
        name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
        t, (x, y, z) = mj_model.geom_type[g], mj_model.geom_pos[g]
        r = float(mj_model.geom_size[g, 0])
        if t == mujoco.mjtGeom.mjGEOM_SPHERE:
            lo = hi = z
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            if abs(abs(_quat_z_axis(mj_model.geom_quat[g])[2]) - 1) > YAW_TOLERANCE:
                raise ValueError(f"planar physics: human geom {name!r} is not a vertical capsule")
            lo, hi = z - mj_model.geom_size[g, 1], z + mj_model.geom_size[g, 1]
        else:
            raise ValueError(f"planar physics: human geom {name!r} is not a sphere or capsule")
        if mj_model.geom_margin[g] != 0:
            raise ValueError("planar physics: contact margins must be 0")
        reach = _contact_distance(agent, lo, hi, agent.radius + r)
        if np.isfinite(reach):
            offsets.append((x, y))
            reaches.append(float(reach))
            kept.append(int(g))
    return HumanShape(np.asarray(offsets, np.float32).reshape(-1, 2),
                      np.asarray(reaches, np.float32), np.asarray(kept, np.int32))


def human_disks(shape: HumanShape, human_xy, human_yaw) -> Disks:
    """The human's disks in the world, placed as ``human.place`` places its mocap body."""
    c, s = jnp.cos(human_yaw), jnp.sin(human_yaw)
    off = jnp.asarray(shape.offset)
    centre = human_xy + jnp.stack([c * off[:, 0] - s * off[:, 1], s * off[:, 0] + c * off[:, 1]], -1)
    return Disks(centre, jnp.asarray(shape.reach))


def select(footprints: Footprints, scene) -> Footprints:
    """One scene's footprints (a traced index is fine)."""
    return Footprints(*(jnp.asarray(x)[scene] for x in footprints))


def box_distance(fp: Footprints, p):
    """Signed distance [K] from point ``p`` [2] to each footprint rectangle and its unit
    gradient [K, 2] (the direction that leaves the rectangle fastest)."""
    c, s = jnp.cos(fp.yaw), jnp.sin(fp.yaw)
    d = p - fp.centre
    local = jnp.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], -1)
    q = jnp.abs(local) - fp.half
    outside = jnp.maximum(q, 0.0)
    out_len = jnp.sqrt(jnp.sum(outside ** 2, -1))
    inside = jnp.minimum(jnp.max(q, -1), 0.0)
    sign = jnp.where(local >= 0, 1.0, -1.0)
    face = jnp.where((q[:, 0] >= q[:, 1])[:, None], jnp.array([1.0, 0.0]), jnp.array([0.0, 1.0]))
    g = sign * jnp.where((out_len > _TINY)[:, None], outside / jnp.maximum(out_len, _TINY)[:, None],
                         face)
    grad = jnp.stack([c * g[:, 0] - s * g[:, 1], s * g[:, 0] + c * g[:, 1]], -1)
    return out_len + inside, grad


def contacts(footprints: Footprints, disks: Disks, p):
    """(penetration [K + H], push-out direction [K + H, 2]) of the agent centred at ``p``
    against every obstacle (box footprints, then disks); penetration < 0 is a gap (-inf for
    padding)."""
    sd, n_box = box_distance(footprints, p)
    pen_box = jnp.where(footprints.valid, footprints.clearance - sd, -jnp.inf)
    d = p - disks.centre
    dist = jnp.sqrt(jnp.sum(d ** 2, -1))
    n_disk = jnp.where((dist > _TINY)[:, None], d / jnp.maximum(dist, _TINY)[:, None],
                       jnp.array([1.0, 0.0]))
    pen_disk = disks.reach - dist
    return jnp.concatenate([pen_box, pen_disk]), jnp.concatenate([n_box, n_disk])


def _project(pen, normal, active, d, iterations: int):
    """``d`` after ``iterations`` projections onto the most violated contact half-plane."""
    for _ in range(iterations):
        violation = jnp.where(active, pen - normal @ d, -jnp.inf)
        k = jnp.argmax(violation)
        d = d + jnp.maximum(violation[k], 0.0) * normal[k]
    return d


def _nearest_feasible(pen, normal, active, d):
    """(the point nearest to ``d`` [2] of {x: normal_i · x >= pen_i for every active i},
    whether one was found). In 2-D at most two constraints bind at the solution, so it is
    ``d``, ``d`` projected onto one constraint's line, or two lines' intersection, of the
    ``QP_CONTACTS`` constraints ``d`` violates most: the nearest candidate that meets all."""
    m = min(QP_CONTACTS, pen.shape[0])
    _, top = jax.lax.top_k(jnp.where(active, pen - normal @ d, -jnp.inf), m)
    n, b, on = normal[top], pen[top], active[top]
    onto = d + jnp.maximum(b - n @ d, 0.0)[:, None] * n
    i, j = np.triu_indices(m, 1)
    det = n[i, 0] * n[j, 1] - n[i, 1] * n[j, 0]
    apart = jnp.abs(det) > _PARALLEL
    corner = jnp.stack([b[i] * n[j, 1] - b[j] * n[i, 1], n[i, 0] * b[j] - n[j, 0] * b[i]], -1)
    corner = corner / jnp.where(apart, det, 1.0)[:, None]
    cand = jnp.concatenate([d[None], onto, corner])
    usable = jnp.concatenate([jnp.ones(1, bool), on, on[i] & on[j] & apart])
    meets = jnp.all((cand @ normal.T >= pen - _FEASIBLE) | ~active, axis=1)
    cost = jnp.where(usable & meets, jnp.sum((cand - d) ** 2, -1), jnp.inf)
    k = jnp.argmin(cost)
    return cand[k], jnp.isfinite(cost[k])


def solve_step(footprints: Footprints, disks: Disks, p, delta,
               iterations: int = PROJECTION_ITERATIONS):
    """``p`` after one step that wants to move by ``delta`` [2], frictionless, against the
    obstacles the agent overlaps at ``p``.

    Each overlapping contact i (penetration pen_i, push-out direction n_i) asks for
    n_i · d >= pen_i - CONTACT_RESIDUAL: the step leaves the overlap along the obstacle's
    signed-distance gradient and does not move further into it, keeping the motion along it
    (sliding). ``d`` is the displacement nearest to ``delta`` that meets all of them, as MJX's
    constraint solver finds it for contacts that remove their penetration in one step; where
    none does (overlaps on opposite sides), ``iterations`` projections onto the most violated
    one. Obstacles met during the step are handled by the next one, as an MJX step sees the
    contacts at its start."""
    pen, normal = contacts(footprints, disks, p)
    active = pen > 0.0
    pen = pen - CONTACT_RESIDUAL
    d = jnp.asarray(delta, p.dtype)
    nearest, found = _nearest_feasible(pen, normal, active, d)
    return p + jnp.where(found, nearest, _project(pen, normal, active, d, iterations))


def resolve(footprints: Footprints, disks: Disks, p, iterations: int = PROJECTION_ITERATIONS):
    """``p`` pushed out of every overlap (a step with no motion of its own)."""
    return solve_step(footprints, disks, p, jnp.zeros(2, jnp.float32), iterations)


def move(footprints: Footprints, disks: Disks, xy, heading, action, substeps: int,
         iterations: int = PROJECTION_ITERATIONS) -> physics.MoveResult:
    """One action of one env (vmap for a batch), as ``physics.act`` but without MJX:
    ``footprints`` of the env's scene (``select``), the human's ``disks``, the agent at
    ``xy`` facing heading index ``heading``.

    Like the MJX path: ``substeps`` steps of 0.25 m / substeps along the new heading (zero
    unless MoveAhead), each against the contacts at its start, then one settling step that
    pushes out what the last increment ran into. Returns a ``physics.MoveResult`` whose
    ``data`` is None (geom poses come from ``gesjax.sim.posing``)."""
    action = jnp.asarray(action, jnp.int32)
    heading = physics.turn(heading, action)
    yaw = physics.heading_angle(heading)
    start = jnp.asarray(xy, jnp.float32)
    length = jnp.where(action == physics.MOVE_AHEAD, physics.MOVE_DISTANCE / substeps, 0.0)
    step = length * jnp.stack([jnp.cos(yaw), jnp.sin(yaw)])
    p = start
    for _ in range(substeps):
        p = solve_step(footprints, disks, p, step, iterations)
    p = resolve(footprints, disks, p, iterations)
    displacement = jnp.linalg.norm(p - start)
    collided = (action == physics.MOVE_AHEAD) & (
        displacement < physics.MOVE_DISTANCE - physics.COLLISION_TOLERANCE)
    return physics.MoveResult(None, p, heading, displacement, collided)
