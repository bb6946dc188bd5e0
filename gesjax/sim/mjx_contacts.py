"""What MJX checks of the agent's contacts: its nearest geoms by true distance, and every
capsule-box contact.

Two shortcomings of MJX's contact detection (``mujoco.mjx._src``, 3.17) let a vertical
capsule walk into furniture; both are corrected without touching the scene files:

* **Broad phase.** MJX checks a fixed list of geom pairs, grouped by collision function.
  Where a group holds more pairs than the model's ``max_geom_pairs`` numeric, it checks only
  the ``max_geom_pairs`` pairs whose key ``|geom_xpos_1 - geom_xpos_2| - (geom_rbound_1 +
  geom_rbound_2)`` is smallest: the gap between the geoms' bounding spheres. A wall's bounding
  sphere is as large as the wall, so that key ranks walls metres away ahead of a box the
  agent is touching, and the box is not checked at all. ``ranked_model`` rewrites, before a
  step, the ``geom_rbound`` of the geoms the agent pairs with in such groups so that each
  pair's key is the signed distance between the agent and that geom (negative when they
  overlap): the broad phase then checks exactly the ``max_geom_pairs`` nearest geoms.
  ``geom_rbound`` enters an MJX step nowhere else (height fields, which never take part in
  that ranking, read their own copy), so nothing but the choice of pairs changes.
* **Capsule-box collider.** MJX's ``capsule_convex`` makes a face contact on the face of
  least penetration only where the capsule's segment, clipped to that face's side planes,
  keeps some part, and an edge contact at the nearest edge only where the contact direction
  is not within 8° of that face's normal (it prefers the face contact then). A capsule just
  past the end of a face, beside a box's vertical edge, gets neither: it can overlap the box
  by several centimetres with no contact. ``step`` runs ``mjx.step`` with ``capsule_box`` in
  MJX's collision table: MJX's collider, and where it finds no contact but the capsule
  overlaps the box, one contact at their closest points.

Distances: the agent is a sphere, or a vertical capsule on the agent's x/y joints (a segment
with a radius); the minimum over a segment of a convex geom's signed distance function is a
convex function of the position along the segment, found by golden-section search. Geoms of
the types in ``SIGNED_DISTANCE`` (boxes at any orientation, spheres, capsules, cylinders) on
a body fixed to the world or on a mocap body are ranked so; a group with any other pair
(another geom type, a moving body, a pair without the agent) keeps MJX's bounding-sphere
ranking. ``AgentContacts`` is static and built once from the template model;
``ranked_model`` and ``step`` are pure JAX (jit / vmap over envs, each with its own scene's
model).
"""

from __future__ import annotations

import contextlib
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gesjax.mjx_import import mjx  # first: MJX imported without its Warp notices
from mujoco.mjx._src import collision_convex, collision_driver, math, support

#: Golden-section steps of a distance search: the bracket shrinks to 0.618**32 (2e-7) of
#: the segment.
SEARCH_ITERATIONS = 32
_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0
#: Test pose of the agent's joints (x, y, yaw) at which its geom must sit on (x, y), upright.
_PROBE_QPOS = (0.3, -0.2, 1.0)
_TOLERANCE = 1e-6
_CAPSULE_BOX = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_BOX)


def _box(p, size):
    q = jnp.abs(p) - size
    return jnp.linalg.norm(jnp.maximum(q, 0.0), axis=-1) + jnp.minimum(jnp.max(q, -1), 0.0)


def _sphere(p, size):
    return jnp.linalg.norm(p, axis=-1) - size[..., 0]


def _capsule(p, size):
    axis = jnp.clip(p[..., 2], -size[..., 1], size[..., 1])
    return jnp.linalg.norm(p.at[..., 2].add(-axis), axis=-1) - size[..., 0]


def _cylinder(p, size):
    q = jnp.stack([jnp.linalg.norm(p[..., :2], axis=-1) - size[..., 0],
                   jnp.abs(p[..., 2]) - size[..., 1]], -1)
    return jnp.linalg.norm(jnp.maximum(q, 0.0), axis=-1) + jnp.minimum(jnp.max(q, -1), 0.0)


#: Signed distance functions (points [..., 3] in the geom's frame, MuJoCo's ``geom_size``
#: [..., 3]) by mjtGeom type.
SIGNED_DISTANCE = {int(mujoco.mjtGeom.mjGEOM_BOX): _box,
                   int(mujoco.mjtGeom.mjGEOM_SPHERE): _sphere,
                   int(mujoco.mjtGeom.mjGEOM_CAPSULE): _capsule,
                   int(mujoco.mjtGeom.mjGEOM_CYLINDER): _cylinder}


def _box_gradient(p, size):
    """The unit gradient [3] of the box's signed distance at ``p`` [3] (its frame): away
    from the nearest box point outside, along the nearest face's normal inside."""
    q = jnp.abs(p) - size
    out = jnp.maximum(q, 0.0)
    length = jnp.linalg.norm(out)
    face = jnp.zeros(3).at[jnp.argmax(q)].set(1.0)
    sign = jnp.where(p >= 0, 1.0, -1.0)
    return sign * jnp.where(length > _TOLERANCE, out / jnp.maximum(length, _TOLERANCE), face)


def segment_minimum(f, shape):
    """(t, f(t)) at the minimum over t in [0, 1] of a function ``f`` convex in t,
    elementwise over ``shape`` (``f`` maps float[shape] to float[shape]): golden-section
    search, the ends compared too."""
    a, b = jnp.zeros(shape), jnp.ones(shape)
    x1, x2 = b - _INV_PHI, a + _INV_PHI

    def shrink(_, c):
        a, b, x1, x2, f1, f2 = c
        left = f1 < f2                                           # the minimum is left of x2
        a, b = jnp.where(left, a, x1), jnp.where(left, x2, b)
        x = jnp.where(left, b - _INV_PHI * (b - a), a + _INV_PHI * (b - a))
        fx = f(x)
        return (a, b, jnp.where(left, x, x2), jnp.where(left, x1, x),
                jnp.where(left, fx, f2), jnp.where(left, f1, fx))

    _, _, x1, x2, f1, f2 = jax.lax.fori_loop(0, SEARCH_ITERATIONS, shrink,
                                             (a, b, x1, x2, f(x1), f(x2)))
    ts = jnp.stack([x1, x2, a, b])
    fs = jnp.stack([f1, f2, f(a), f(b)])
    k = jnp.argmin(fs, axis=0)
    return (jnp.take_along_axis(ts, k[None], 0)[0], jnp.take_along_axis(fs, k[None], 0)[0])


# ----- the agent's pairs ---------------------------------------------------------------------

class AgentContacts(NamedTuple):
    """The agent's geoms whose broad-phase key ``ranked_model`` sets (static; empty where no
    group of its pairs is cut by ``max_geom_pairs``)."""

    agent: int = -1                      # the agent's geom id
    qpos_xy: tuple = ()                  # qpos addresses of the agent's x and y joints
    radius: float = 0.0                  # the agent's radius
    segment: tuple = ()                  # ((x, y, z) lower end, upper end) at x = y = 0
    geom: tuple = ()                     # the ranked geoms' ids
    kind: tuple = ()                     # their mjtGeom types
    mocap: tuple = ()                    # their body's mocap index, -1 for a fixed body
    frame_pos: tuple = ()                # a fixed body's world position (x, y, z) ...
    frame_quat: tuple = ()               # ... and orientation (w, x, y, z)


def _cut_groups(mj_model: mujoco.MjModel) -> list:
    """The pair lists of the collision groups MJX's broad phase cuts to ``max_geom_pairs``."""
    limit = collision_driver._numeric(mj_model, "max_geom_pairs")
    if limit < 0:
        return []
    return [pairs for key, pairs in collision_driver._geom_groups(mj_model).items()
            if len(pairs) > limit and not set(key.types) & collision_driver._GEOM_NO_BROADPHASE]


def _rankable(mj_model: mujoco.MjModel, agent: int, pairs) -> bool:
    """Whether every pair of a group is the agent and a geom ``ranked_model`` can place and
    measure."""
    for g1, g2, _ in pairs:
        if agent not in (g1, g2):
            return False
        g = g2 if g1 == agent else g1
        body = mj_model.geom_bodyid[g]
        placed = mj_model.body_mocapid[body] >= 0 or mj_model.body_weldid[body] == 0
        if int(mj_model.geom_type[g]) not in SIGNED_DISTANCE or not placed:
            return False
    return True


def _ranked_geoms(mj_model: mujoco.MjModel, agent: int) -> list:
    """The agent's partners in the cut groups whose every pair ``_rankable`` accepts. A
    ValueError where such a geom is also in a cut group MJX ranks (its key would be wrong
    there)."""
    ranked, other = [], set()
    for pairs in _cut_groups(mj_model):
        if _rankable(mj_model, agent, pairs):
            ranked += [int(g2 if g1 == agent else g1) for g1, g2, _ in pairs]
        else:
            other |= {int(g) for g1, g2, _ in pairs for g in (g1, g2)} - {agent}
    both = sorted(set(ranked) & other)
    if both:
        name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_GEOM, both[0])
        raise ValueError(f"MJX contacts: geom {name!r} pairs with the agent and with geoms "
                         "MJX ranks by bounding sphere; their pair groups cannot both be ranked")
    return ranked


def _agent_segment(mj_model: mujoco.MjModel, agent: int, qpos: tuple) -> tuple:
    """(radius, (lower end, upper end) at x = y = 0) of the agent's geom; a ValueError unless
    it is a sphere or a capsule that stays upright on the agent's (x, y) in any pose."""
    name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_GEOM, agent)
    capsule = int(mj_model.geom_type[agent]) == mujoco.mjtGeom.mjGEOM_CAPSULE
    if not capsule and int(mj_model.geom_type[agent]) != mujoco.mjtGeom.mjGEOM_SPHERE:
        raise ValueError(f"MJX contacts: the agent geom {name!r} must be a sphere or a capsule "
                         "to rank its contact pairs by distance")
    d = mujoco.MjData(mj_model)
    d.qpos[list(qpos)] = _PROBE_QPOS
    mujoco.mj_kinematics(mj_model, d)
    pos, axis = d.geom_xpos[agent], d.geom_xmat[agent].reshape(3, 3)[:, 2]
    if (np.abs(pos[:2] - _PROBE_QPOS[:2]).max() > _TOLERANCE
            or (capsule and abs(abs(axis[2]) - 1) > _TOLERANCE)):
        raise ValueError(f"MJX contacts: the agent geom {name!r} must be upright on the "
                         "agent's x/y joints (its centre at their (x, y), its axis vertical)")
    half = float(mj_model.geom_size[agent, 1]) if capsule else 0.0
    z = float(pos[2])
    return float(mj_model.geom_size[agent, 0]), ((0.0, 0.0, z - half), (0.0, 0.0, z + half))


def agent_contacts(mj_model: mujoco.MjModel, agent: int, qpos: tuple) -> AgentContacts:
    """The pairs to rank for the agent's geom ``agent`` on joints with qpos addresses
    ``qpos`` (x, y, yaw) of the template model."""
    ranked = _ranked_geoms(mj_model, agent)
    if not ranked:
        return AgentContacts()
    radius, segment = _agent_segment(mj_model, agent, qpos)
    d = mujoco.MjData(mj_model)
    mujoco.mj_kinematics(mj_model, d)
    body = mj_model.geom_bodyid[ranked]
    return AgentContacts(
        agent=int(agent), qpos_xy=tuple(int(a) for a in qpos[:2]), radius=radius,
        segment=segment, geom=tuple(ranked),
        kind=tuple(int(mj_model.geom_type[g]) for g in ranked),
        mocap=tuple(int(mj_model.body_mocapid[b]) for b in body),
        frame_pos=tuple(map(tuple, d.xpos[body].tolist())),
        frame_quat=tuple(map(tuple, d.xquat[body].tolist())))


def _poses(c: AgentContacts, m: mjx.Model, d: mjx.Data):
    """(geom_xpos [C, 3], geom_xmat [C, 3, 3]) of the ranked geoms, as MJX's kinematics
    places them: a fixed body's frame from the template, a mocap body's from ``d``."""
    ids = np.asarray(c.geom)
    pos, quat = jnp.asarray(c.frame_pos, jnp.float32), jnp.asarray(c.frame_quat, jnp.float32)
    on = np.nonzero(np.asarray(c.mocap) >= 0)[0]
    if len(on):
        k = np.asarray(c.mocap)[on]
        pos = pos.at[on].set(d.mocap_pos[k])
        quat = quat.at[on].set(d.mocap_quat[k] / jnp.linalg.norm(d.mocap_quat[k], axis=-1,
                                                                  keepdims=True))
    xpos, xmat = jax.vmap(support.local_to_global)(pos, quat, m.geom_pos[ids], m.geom_quat[ids])
    return xpos, xmat.reshape(-1, 3, 3)


def _signed_distance(kinds: np.ndarray, p, size):
    """Each geom's signed distance function at its point ``p`` [C, 3] (its frame)."""
    out = jnp.zeros(p.shape[:-1], p.dtype)
    for kind, fn in SIGNED_DISTANCE.items():
        if (kinds == kind).any():
            out = jnp.where(kinds == kind, fn(p, size), out)
    return out


def segment_distance(kinds: np.ndarray, lo, hi, xpos, xmat, size):
    """float[C]: the minimum over the segment ``lo``-``hi`` (world, [3]) of each geom's
    signed distance function (geoms of mjtGeom types ``kinds`` [C] at ``xpos`` [C, 3],
    ``xmat`` [C, 3, 3], of MuJoCo sizes ``size`` [C, 3])."""
    start = jnp.einsum("cji,cj->ci", xmat, lo - xpos)               # the segment in geom frames
    along = jnp.einsum("cji,j->ci", xmat, hi - lo)
    return segment_minimum(
        lambda t: _signed_distance(kinds, start + t[:, None] * along, size), (len(kinds),))[1]


def _measure(c: AgentContacts, m: mjx.Model, d: mjx.Data):
    """(the agent geom's centre [3], the ranked geoms' centres [C, 3], their signed distances
    to the agent [C]) with the agent posed by ``d`` in the scene of ``m``."""
    shift = jnp.zeros(3, d.qpos.dtype).at[:2].set(d.qpos[np.asarray(c.qpos_xy)])
    lo, hi = jnp.asarray(c.segment, d.qpos.dtype) + shift
    xpos, xmat = _poses(c, m, d)
    ids = np.asarray(c.geom)
    gap = segment_distance(np.asarray(c.kind), lo, hi, xpos, xmat, m.geom_size[ids]) - c.radius
    return 0.5 * (lo + hi), xpos, gap


def ranked_model(c: AgentContacts, m: mjx.Model, d: mjx.Data) -> mjx.Model:
    """``m`` whose broad phase, stepping ``d``, checks the agent's nearest geoms: each ranked
    geom's ``geom_rbound`` set so that its pair's key is the agent-geom signed distance."""
    if not c.geom:
        return m
    centre, xpos, gap = _measure(c, m, d)
    rbound = jnp.linalg.norm(xpos - centre, axis=-1) - m.geom_rbound[c.agent] - gap
    return m.replace(geom_rbound=m.geom_rbound.at[np.asarray(c.geom)].set(rbound))


# ----- the capsule-box collider --------------------------------------------------------------

def _closest_contact(cap, box):
    """(signed distance, contact position [3], normal [3]), in the world, of a capsule and a
    box at their closest points (the normal points from the capsule into the box, as MJX's
    capsule-box contacts do)."""
    axis = cap.mat[:, 2] * cap.size[1]
    start = box.mat.T @ (cap.pos - axis - box.pos)
    along = box.mat.T @ (2.0 * axis)
    t, sd = segment_minimum(lambda t: _box(start + t * along, box.size), ())
    p = start + t * along
    grad = _box_gradient(p, box.size)
    pos = box.pos + box.mat @ (p - 0.5 * (cap.size[0] + sd) * grad)
    return sd - cap.size[0], pos, -(box.mat @ grad)


@collision_convex.collider(ncon=2)
def capsule_box(cap, box):
    """MJX's ``capsule_convex`` for a capsule and a box, with the contact it misses: where
    it finds none but the two overlap, one contact at their closest points (the second
    slot stays empty)."""
    dist, pos, n = collision_convex._capsule_convex(cap, box)
    gap, at, normal = _closest_contact(cap, box)
    missed = (dist > 0).all() & (gap < 0)
    dist = jnp.where(missed, dist.at[0].set(gap), dist)
    pos = jnp.where(missed, pos.at[0].set(at), pos)
    n = jnp.where(missed, n.at[0].set(normal), n)
    return dist, pos, jax.vmap(math.make_frame)(n)


@contextlib.contextmanager
def _capsule_box_collider():
    """MJX's collision table with ``capsule_box`` for capsule-box pairs, while in the block
    (MJX reads the table when it traces a step)."""
    table = collision_driver._COLLISION_FUNC
    key = tuple(collision_driver.GeomType(int(t)) for t in _CAPSULE_BOX)
    original = table[key]
    table[key] = capsule_box
    try:
        yield
    finally:
        table[key] = original


def step(c: AgentContacts, m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """``mjx.step`` of ``d`` in the model ``m`` (one scene's) with the agent's nearest geoms
    checked (``ranked_model``) and every capsule-box contact found (``capsule_box``)."""
    with _capsule_box_collider():
        return mjx.step(ranked_model(c, m, d), d)
