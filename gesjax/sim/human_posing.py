"""Posing the articulated human (``sim.human_body``) by a gesture frame, on MJX.

A muscle pose float[95] (one frame of a gesture) becomes the body tree's qpos: each hinge
takes its muscle's angle in radians (``muscles.to_degrees``; the hinge's ``ref`` holds
skeleton.py's offset), each knee ball the quaternion of its three turns, the shoulder slides
``skeleton.shoulder_position``'s displacement from the shoulder body's rest position, and the
index slide ``INDEX_CURL_SHORTENING * HAND * index_curl``. ``mjx.kinematics`` of that qpos puts every skeleton joint site where
``skeleton.forward_kinematics`` puts the joint (``tests/test_human_body.py``).

``HumanKinematics`` is the same forward kinematics for the human's bodies alone, as a fixed
table unrolled into 3 x 3 algebra: MJX's generic tree scan compiles this tree into a large
program, slow to compile and to run under vmap, the table into a small one. The tests hold
the two to each other.

The human is placed by its root's slide x, slide y and yaw hinge rather than as a mocap body:
``mjx.kinematics`` moves a mocap body but not the bodies below it.

At episode step ``t`` the human shows frame ``t mod NUM_FRAMES`` of the episode's gesture
(``shown_frame``): the clip loops from frame 0 at the episode's first observation.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gesjax.gestures import NUM_FRAMES
from gesjax.gestures import muscles as M
from gesjax.gestures import skeleton as S
from gesjax.mjx_import import mjx
from gesjax.sim.human import to_human_frame
from gesjax.sim.human_body import (MIDLINE_JOINTS, PAIRED_JOINTS, ROOT, SIDE_SUFFIX, HumanBodyError,
                                   body_tree, muscles_read, site_name)


def shown_frame(t):
    """int32 (any shape): the gesture frame shown at episode step ``t`` (``EnvState.t``, 0 at
    the episode's first observation): ``t mod NUM_FRAMES``."""
    return jnp.asarray(t, jnp.int32) % NUM_FRAMES


def pose_at_step(gesture, t):
    """float32[95]: the muscle pose a gesture float[100, 95] shows at episode step ``t`` (vmap
    it over a batch of gestures and steps)."""
    return jnp.take(jnp.asarray(gesture, jnp.float32), shown_frame(t), axis=-2)


def _id(mj_model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, what: str) -> int:
    i = mujoco.mj_name2id(mj_model, kind, name)
    if i < 0:
        raise HumanBodyError(f"the model has no {what} {name!r}, which the articulated human needs "
                             "(build it with human_body.human_mjcf or with_articulated_human)")
    return i


def _quat_mat(quat) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, np.float64))
    return mat.reshape(3, 3)


def _cross_matrix(axis) -> np.ndarray:
    x, y, z = axis
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _subtree(mj_model: mujoco.MjModel, root: int) -> list[int]:
    """Body ids of ``root`` and every body below it, parents first (MuJoCo's body order)."""
    inside = {root}
    for b in range(root + 1, mj_model.nbody):
        if int(mj_model.body_parentid[b]) in inside:
            inside.add(b)
    return sorted(inside)


def _weights(turn) -> np.ndarray:
    """float32[95]: a turn's angle as weights of the muscle angles."""
    w = np.zeros(M.NUM_MUSCLES, np.float32)
    for muscle, weight in turn.muscles:
        w[muscle] += weight
    return w


def _axis_angle_quat(axis, angle):
    """float32[4] (w, x, y, z): the rotation by ``angle`` about the unit ``axis``."""
    return jnp.concatenate([jnp.cos(angle / 2)[None], jnp.sin(angle / 2) * jnp.asarray(axis)])


def _quat_mul(a, b):
    """The quaternion product a b (rotation b in a's frame), as MuJoCo composes joints."""
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return jnp.concatenate([(w1 * w2 - jnp.dot(v1, v2))[None],
                            w1 * v2 + w2 * v1 + jnp.cross(v1, v2)])


def _quat_to_mat(q):
    """float32[3, 3]: the rotation of the quaternion ``q`` (normalised here, as MuJoCo does)."""
    w, x, y, z = q / jnp.sqrt(jnp.sum(q * q))
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
        jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
        jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])])


def _root_placement(mj_model: mujoco.MjModel, root: int) -> tuple[np.ndarray, float]:
    """(xy float32[2], yaw): where the model puts the human's root at zero placement qpos;
    raises HumanBodyError unless the root is only turned about z."""
    w, x, y, z = (float(v) for v in mj_model.body_quat[root])
    if abs(x) > 1e-6 or abs(y) > 1e-6:
        raise HumanBodyError(f"the human's root is tilted (quat {[w, x, y, z]}); it may only turn "
                             "about z")
    return np.asarray(mj_model.body_pos[root][:2], np.float32), float(2.0 * np.arctan2(z, w))


class HumanKinematics:
    """Forward kinematics of one body subtree of a model (hinge, slide and ball joints; its
    root hangs off the world): for a qpos, the world poses of its bodies, geoms and sites, as
    ``mjx.kinematics`` gives them."""

    def __init__(self, mj_model: mujoco.MjModel, root: int):
        if int(mj_model.body_parentid[root]) != 0 or mj_model.body_mocapid[root] >= 0:
            raise HumanBodyError("HumanKinematics: the human's root must be a non-mocap child of "
                                 "the world")
        self.body_ids = np.array(_subtree(mj_model, root))
        row = {int(b): i for i, b in enumerate(self.body_ids)}
        self._bodies = [self._body_entry(mj_model, int(b), row) for b in self.body_ids]
        self.geom_ids = np.nonzero(np.isin(mj_model.geom_bodyid, self.body_ids))[0]
        self.site_ids = np.nonzero(np.isin(mj_model.site_bodyid, self.body_ids))[0]
        self._geom_body = np.array([row[int(b)] for b in mj_model.geom_bodyid[self.geom_ids]])
        self._site_body = np.array([row[int(b)] for b in mj_model.site_bodyid[self.site_ids]])
        self._geom_pos = jnp.asarray(mj_model.geom_pos[self.geom_ids], jnp.float32)
        self._geom_mat = jnp.asarray(np.stack([_quat_mat(q) for q in mj_model.geom_quat[self.geom_ids]]),
                                     jnp.float32)
        self._site_pos = jnp.asarray(mj_model.site_pos[self.site_ids], jnp.float32)

    @staticmethod
    def _body_entry(mj_model, body: int, row: dict) -> tuple:
        """(parent row or -1, pos, rotation, joints) with each joint as (type, axis, anchor,
        qpos address, qpos0, [K], [K²]) -- K the axis's cross-product matrix."""
        joints = []
        for j in np.nonzero(mj_model.jnt_bodyid == body)[0]:
            kind = mujoco.mjtJoint(int(mj_model.jnt_type[j]))
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                raise HumanBodyError(f"HumanKinematics: joint {mj_model.joint(j).name!r} is free; "
                                     "hinges, slides and balls are tabled")
            axis = np.asarray(mj_model.jnt_axis[j], np.float64)
            k = _cross_matrix(axis)
            adr = int(mj_model.jnt_qposadr[j])
            joints.append((kind, jnp.asarray(axis, jnp.float32),
                           jnp.asarray(mj_model.jnt_pos[j], jnp.float32), adr,
                           float(mj_model.qpos0[adr]), jnp.asarray(k, jnp.float32),
                           jnp.asarray(k @ k, jnp.float32)))
        parent = row.get(int(mj_model.body_parentid[body]), -1)
        return (parent, jnp.asarray(mj_model.body_pos[body], jnp.float32),
                jnp.asarray(_quat_mat(mj_model.body_quat[body]), jnp.float32), tuple(joints))

    def bodies(self, qpos):
        """(xpos float32[B, 3], xmat float32[B, 3, 3]) of the subtree's bodies (``body_ids``)."""
        qpos = jnp.asarray(qpos, jnp.float32)
        xs, rs = [], []
        for parent, pos, rot, joints in self._bodies:
            if parent < 0:
                p, r = pos, rot
            else:
                p, r = xs[parent] + rs[parent] @ pos, rs[parent] @ rot
            for kind, axis, anchor, adr, q0, k, k2 in joints:
                if kind == mujoco.mjtJoint.mjJNT_SLIDE:
                    p = p + (r @ axis) * (qpos[adr] - q0)
                    continue
                pivot = p + r @ anchor
                if kind == mujoco.mjtJoint.mjJNT_BALL:
                    r = r @ _quat_to_mat(qpos[adr:adr + 4])
                else:
                    delta = qpos[adr] - q0
                    r = r @ (jnp.eye(3) + jnp.sin(delta) * k + (1.0 - jnp.cos(delta)) * k2)
                p = pivot - r @ anchor
            xs.append(p)
            rs.append(r)
        return jnp.stack(xs), jnp.stack(rs)

    def geoms(self, qpos):
        """(xpos float32[G, 3], xmat float32[G, 3, 3]) of the subtree's geoms (``geom_ids``)."""
        xpos, xmat = self.bodies(qpos)
        r = xmat[self._geom_body]
        return xpos[self._geom_body] + jnp.einsum("gij,gj->gi", r, self._geom_pos), r @ self._geom_mat

    def sites(self, qpos, bodies=None):
        """xpos float32[N, 3] of the subtree's sites (``site_ids``), from ``bodies(qpos)`` when
        given."""
        xpos, xmat = self.bodies(qpos) if bodies is None else bodies
        return xpos[self._site_body] + jnp.einsum("sij,sj->si", xmat[self._site_body], self._site_pos)


class HumanPoser:
    """Poses the articulated human of ``mj_model`` (the standalone ``human_body.human_model()``
    or a scene it is attached to; its names carry ``prefix``) by muscle poses, on MJX or by
    its ``table`` (``HumanKinematics``). Every joint of ``bodies`` (``body_tree()`` by
    default) and every skeleton site must be in the model, or construction fails naming the
    first missing one. The model's other joints stay at qpos0."""

    def __init__(self, mj_model: mujoco.MjModel, prefix: str = "", bodies=None):
        bodies = body_tree() if bodies is None else bodies
        joints = [j for b in bodies for j in b.joints]
        self.reading_joints = tuple(j for j in joints if muscles_read(j))
        self._address_joints(mj_model, prefix, joints)
        body = lambda name: _id(mj_model, mujoco.mjtObj.mjOBJ_BODY, prefix + name, "body")
        self.shoulder_rest = np.stack([mj_model.body_pos[body(f"{ROOT}_shoulder_{x}")]
                                       for x in SIDE_SUFFIX]).astype(np.float32)
        site = lambda label: _id(mj_model, mujoco.mjtObj.mjOBJ_SITE, prefix + site_name(label), "site")
        self.sites = {**{j: site(j) for j in MIDLINE_JOINTS},
                      **{j: np.array([site(f"{j}_{x}") for x in SIDE_SUFFIX]) for j in PAIRED_JOINTS}}
        self.frames = {"gaze": body(f"{ROOT}_head"), "chest_rotation": body(f"{ROOT}_upper_chest")}
        self.qpos0 = jnp.asarray(mj_model.qpos0, jnp.float32)
        #: The human's root body id (its placement slides and yaw hinge).
        self.root = body(ROOT)
        self.root_xy, self.root_yaw = _root_placement(mj_model, self.root)
        self.table = HumanKinematics(mj_model, self.root)
        self._mj_model = mj_model

    def _address_joints(self, mj_model, prefix: str, joints) -> None:
        """The qpos addresses of every role's joints and the muscle hinges' weights."""
        adr = {j.name: int(mj_model.jnt_qposadr[_id(mj_model, mujoco.mjtObj.mjOBJ_JOINT,
                                                    prefix + j.name, "joint")]) for j in joints}
        by_role = lambda role, key=lambda j: 0: sorted((j for j in joints if j.role == role), key=key)
        hinges = [j for j in by_role("muscle") if j.kind == "hinge"]
        self.muscle_adr = np.array([adr[j.name] for j in hinges])
        #: float32[hinges, 95]: each muscle hinge's qpos as weights of the muscle angles.
        self.muscle_weights = np.stack([_weights(j.turns[0]) for j in hinges])
        #: Each muscle ball's qpos address and turns as (axis, weights[95], ref radians).
        self.balls = [(adr[j.name], [(np.asarray(t.axis, np.float32), _weights(t), np.deg2rad(t.ref_deg))
                                     for t in j.turns])
                      for j in by_role("muscle") if j.kind == "ball"]
        self.place_adr = np.array([adr[j.name] for j in by_role("place", lambda j: j.component)])
        shoulder = by_role("shoulder", lambda j: (j.side, j.component))
        self.shoulder_adr = np.array([adr[j.name] for j in shoulder]).reshape(2, 3)
        self.index_adr = np.array([adr[j.name] for j in by_role("index", lambda j: j.side)])

    def check_width(self, pose) -> None:
        """Raises HumanBodyError unless the last axis of ``pose`` holds the 95 muscles, naming
        the first joint that reads a muscle the pose lacks."""
        width = jnp.shape(pose)[-1]
        if width == M.NUM_MUSCLES:
            return
        lacking = [(j.name, m) for j in self.reading_joints for m in muscles_read(j) if m >= width]
        joint, muscle = lacking[0] if lacking else (self.reading_joints[0].name, 0)
        raise HumanBodyError(f"a pose of {width} muscles, not {M.NUM_MUSCLES}: joint {joint!r} "
                             f"reads muscle {muscle} ({M.MUSCLE_NAMES[muscle]})")

    def qpos(self, pose, xy=(0.0, 0.0), yaw=0.0):
        """float32[nq]: the model's qpos with the human standing at ``xy`` facing ``yaw``
        (world), posed by the muscle pose ``pose`` float[95]."""
        self.check_width(pose)
        pose = jnp.asarray(pose, jnp.float32)
        angles = jnp.deg2rad(M.to_degrees(pose, xp=jnp))
        q = self.qpos0.at[self.muscle_adr].set(jnp.asarray(self.muscle_weights) @ angles)
        for adr, turns in self.balls:
            quat = jnp.array([1.0, 0.0, 0.0, 0.0], jnp.float32)
            for axis, weights, ref in turns:
                quat = _quat_mul(quat, _axis_angle_quat(axis, jnp.dot(weights, angles) - ref))
            q = q.at[adr:adr + 4].set(quat)
        for side in (0, 1):
            shoulder = S.shoulder_position(pose, side, jnp.eye(3), jnp.zeros(3))
            q = q.at[self.shoulder_adr[side]].set(shoulder - self.shoulder_rest[side])
            retract = S.INDEX_CURL_SHORTENING * S.HAND * S.index_curl(pose, side)
            q = q.at[self.index_adr[side]].set(retract)
        return q.at[self.place_adr].set(self.placement_qpos(xy, yaw))

    def placement_qpos(self, xy, yaw):
        """float32[3]: the root's slide x, slide y and yaw qpos that stand the human at world
        ``xy`` facing world ``yaw`` (the slides run along the root body's own axes)."""
        point = jnp.stack([jnp.asarray(xy[0], jnp.float32), jnp.asarray(xy[1], jnp.float32),
                           jnp.float32(0.0)])
        local = to_human_frame(point, self.root_xy, self.root_yaw)
        return jnp.stack([local[0], local[1], jnp.asarray(yaw, jnp.float32) - self.root_yaw])

    @functools.cached_property
    def mjx(self):
        """(mjx.Model, mjx.Data) of the model, put on the device at the first ``kinematics``:
        posing in the env reads the table, and only the tests that hold the two to each
        other need MJX's own kinematics."""
        model = mjx.put_model(self._mj_model)
        return model, mjx.make_data(model)

    def kinematics(self, pose, xy=(0.0, 0.0), yaw=0.0):
        """mjx.Data of the model with the human posed (``qpos``) after ``mjx.kinematics``:
        body, geom and site poses filled in."""
        model, data0 = self.mjx
        return mjx.kinematics(model, data0.replace(qpos=self.qpos(pose, xy, yaw)))

    def _skeleton(self, site_xpos, xmat, site_row, body_row) -> S.Skeleton:
        """A Skeleton from site positions and body frames indexed by ``site_row`` /
        ``body_row`` (model id -> row)."""
        fields = {name: site_xpos[site_row(ids)] for name, ids in self.sites.items()}
        return S.Skeleton(**fields, gaze=xmat[body_row(self.frames["gaze"])][:, 0],
                          chest_rotation=xmat[body_row(self.frames["chest_rotation"])])

    def skeleton(self, data) -> S.Skeleton:
        """The human's joints in MJX ``data`` (world frame) as a ``skeleton.Skeleton``:
        positions from the sites, ``gaze`` the head's x axis, ``chest_rotation`` the upper
        chest's frame."""
        same = lambda ids: ids
        return self._skeleton(data.site_xpos, data.xmat, same, same)

    def table_skeleton(self, pose, xy=(0.0, 0.0), yaw=0.0) -> S.Skeleton:
        """``skeleton(kinematics(pose, xy, yaw))`` computed by the table instead of MJX."""
        bodies = self.table.bodies(self.qpos(pose, xy, yaw))
        sites = self.table.sites(None, bodies)
        site_row = lambda ids: np.searchsorted(self.table.site_ids, ids)
        body_row = lambda ids: np.searchsorted(self.table.body_ids, ids)
        return self._skeleton(sites, bodies[1], site_row, body_row)

    def geom_poses(self, pose, xy=(0.0, 0.0), yaw=0.0):
        """(xpos float32[G, 3], xmat float32[G, 3, 3]) of the human's geoms
        (``table.geom_ids``, model order) posed by ``pose`` at ``xy`` facing ``yaw``: what a
        renderer needs of the human each step, without ``mjx.kinematics``."""
        return self.table.geoms(self.qpos(pose, xy, yaw))

    def pose_frames(self, poses, table: bool = False):
        """The ``skeleton`` of every muscle pose float[N, 95], posed at the origin facing +x
        (the human's own frame, where ``skeleton.forward_kinematics`` works): one vmapped
        ``mjx.kinematics``, or the table's when ``table``."""
        self.check_width(poses)
        one = self.table_skeleton if table else (lambda p: self.skeleton(self.kinematics(p)))
        return jax.vmap(one)(jnp.asarray(poses, jnp.float32))
