"""World poses of every geom for an env state, without ``mjx.kinematics`` in the step.

In a Ges-THOR scene only two bodies move: the agent (slide joints on x and y, a hinge about
z) and the human (a mocap body on the floor, turned about z). Every other geom is fixed in
the world. ``GeomPoser`` therefore runs MuJoCo's C ``mj_kinematics`` once per scene at
construction, with the agent's joints at 0 and the human at the origin facing +x, and a step
only turns and shifts the agent's and the human's geoms by one planar rigid motion each.
This is the same pose ``mjx.kinematics`` gives (``tests/test_env.py`` compares them), at a
fraction of its trace, compile and run time. The constructor refuses a model with any other
moving body.

A scene batch that carries the articulated human (``EnvConfig.human = "articulated"``:
``human_body.with_articulated_human`` with the rigid figure kept) is posed by
``ArticulatedPoser``: fixed and agent geoms as above, the rigid figure parked below the floor
(out of the cameras' and the success test's sight; it stays what the agent collides with),
and the articulated human's geoms from its forward-kinematics table
(``human_posing.HumanKinematics``), posed by a muscle pose where the human stands.
"""

from __future__ import annotations

import jax.numpy as jnp
import mujoco
import numpy as np

from gesjax.scenes.mjcf import PARK_Z
from gesjax.sim.human import rigid_geoms
from gesjax.sim.human_body import ATTACH_PREFIX
from gesjax.sim.human_posing import HumanPoser
from gesjax.sim.physics import AgentLayout


def _rotation_z(yaw):
    """float[3, 3]: rotation by ``yaw`` about the world z axis."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    zero, one = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, -s, zero]), jnp.stack([s, c, zero]),
                      jnp.stack([zero, zero, one])])


def _turn_and_shift(xpos, xmat, ids, centre, to, yaw):
    """``xpos``/``xmat`` with geoms ``ids`` turned by ``yaw`` about ``centre`` (z axis), which
    then moves to ``to``: p -> to + R (p - centre), M -> R M."""
    rot = _rotation_z(yaw)
    pos = to + (xpos[ids] - centre) @ rot.T
    mat = (rot @ xmat[ids].reshape(-1, 3, 3)).reshape(-1, 9)
    return xpos.at[ids].set(pos), xmat.at[ids].set(mat)


def _check_moving_bodies(mj_model: mujoco.MjModel, layout: AgentLayout, human_body: int,
                         articulated: int | None = None):
    """The agent's joint ids (x, y, yaw). Raises ValueError unless they are the model's only
    joints (slide x, slide y, hinge about z) besides those below the articulated human's root
    body ``articulated`` (when given), and every geom hangs off the world, the agent, the
    human or that root."""
    joints = [int(np.nonzero(mj_model.jnt_qposadr == a)[0][0]) for a in layout.qpos]
    found = [(mujoco.mjtJoint(int(mj_model.jnt_type[i])).name[6:].lower(),
              tuple(round(float(x), 6) for x in mj_model.jnt_axis[i])) for i in joints]
    expected = [("slide", (1, 0, 0)), ("slide", (0, 1, 0)), ("hinge", (0, 0, 1))]
    others = int(np.sum(mj_model.body_rootid[mj_model.jnt_bodyid] == articulated)) if articulated else 0
    if mj_model.njnt - others != 3 or found != expected:
        raise ValueError(f"GeomPoser: the model's joints must be exactly the agent's slide x, "
                         f"slide y and hinge z; it has {mj_model.njnt - others} joints, the "
                         f"agent's being (type, axis) {found}")
    roots = set(np.unique(mj_model.body_rootid[mj_model.geom_bodyid]).tolist())
    allowed = {0, layout.body, human_body} | ({articulated} if articulated else set())
    if not roots <= allowed:
        raise ValueError(f"GeomPoser: geoms hang off bodies {sorted(roots)}; only the world (0), "
                         f"the agent ({layout.body}) and the human ({human_body}) may carry geoms")
    return joints


class GeomPoser:
    """Geom world poses of one scene batch: fixed geoms from a table, the agent's and the
    human's moved per state. ``scene_geom_fields`` holds each scene's stacked geom fields
    (``SceneBatch.geom_fields``); only ``geom_pos`` and ``geom_quat`` bear on poses."""

    def __init__(self, mj_model: mujoco.MjModel, scene_geom_fields: dict, layout: AgentLayout,
                 mocap: int, articulated: int | None = None):
        human_body = int(np.nonzero(mj_model.body_mocapid == mocap)[0][0])
        hinge = _check_moving_bodies(mj_model, layout, human_body, articulated)[2]
        root = mj_model.body_rootid[mj_model.geom_bodyid]
        self.agent_geoms = np.nonzero(root == layout.body)[0]
        self.human_geoms = rigid_geoms(mj_model)
        m = mj_model.__copy__()
        d = mujoco.MjData(m)
        d.qpos[:] = 0.0
        d.mocap_pos[mocap] = 0.0
        d.mocap_quat[mocap] = (1.0, 0.0, 0.0, 0.0)
        pos = np.asarray(scene_geom_fields["geom_pos"], np.float64)
        quat = np.asarray(scene_geom_fields["geom_quat"], np.float64)
        xpos, xmat = np.empty_like(pos), np.empty(pos.shape[:2] + (9,))
        for s in range(len(pos)):
            m.geom_pos[:], m.geom_quat[:] = pos[s], quat[s]
            mujoco.mj_kinematics(m, d)
            xpos[s], xmat[s] = d.geom_xpos, d.geom_xmat
        self.agent_pivot = jnp.asarray(d.xanchor[hinge], jnp.float32)  # the same in every scene
        self.xpos = jnp.asarray(xpos, jnp.float32)    # [S, G, 3] at the reference state
        self.xmat = jnp.asarray(xmat, jnp.float32)    # [S, G, 9]

    def agent_posed(self, scene, agent_xy, agent_yaw):
        """(geom_xpos [G, 3], geom_xmat [G, 9]) of ``scene`` with the agent at ``agent_xy``
        facing ``agent_yaw`` and the human's geoms at their reference poses."""
        xpos, xmat = self.xpos[scene], self.xmat[scene]
        shift = jnp.concatenate([jnp.asarray(agent_xy, jnp.float32), jnp.zeros(1, jnp.float32)])
        return _turn_and_shift(xpos, xmat, self.agent_geoms, self.agent_pivot,
                               self.agent_pivot + shift, agent_yaw)

    def pose(self, scene, agent_xy, agent_yaw, human_xy, human_yaw):
        """(geom_xpos float32[G, 3], geom_xmat float32[G, 9]) of one env in ``scene`` with the
        agent at ``agent_xy`` facing ``agent_yaw`` and the human at ``human_xy`` facing
        ``human_yaw`` (the poses ``mjx.kinematics`` gives that state)."""
        xpos, xmat = self.agent_posed(scene, agent_xy, agent_yaw)
        to = jnp.concatenate([jnp.asarray(human_xy, jnp.float32), jnp.zeros(1, jnp.float32)])
        return _turn_and_shift(xpos, xmat, self.human_geoms, jnp.zeros(3, jnp.float32), to,
                               jnp.asarray(human_yaw, jnp.float32))


class ArticulatedPoser(GeomPoser):
    """Geom world poses of a scene batch whose model carries the articulated human (names
    prefixed by ``prefix``) beside the rigid figure: the fixed geoms and the agent's as
    ``GeomPoser``'s, the rigid figure's (``rigid_geoms``) parked at ``PARK_Z`` with the scenes'
    unused slots, and the articulated human's (``human_geoms``) by its FK table
    (``human_posing.HumanPoser.geom_poses``)."""

    def __init__(self, mj_model: mujoco.MjModel, scene_geom_fields: dict, layout: AgentLayout,
                 mocap: int, prefix: str = ATTACH_PREFIX):
        #: Poses the articulated human: muscle pose -> qpos -> its geoms (and MJX kinematics).
        self.human = HumanPoser(mj_model, prefix)
        super().__init__(mj_model, scene_geom_fields, layout, mocap, articulated=self.human.root)
        self.rigid_geoms = self.human_geoms
        self.human_geoms = self.human.table.geom_ids
        parked = jnp.asarray([0.0, 0.0, PARK_Z], jnp.float32)
        self.xpos = self.xpos.at[:, self.rigid_geoms].set(parked)

    def pose(self, scene, agent_xy, agent_yaw, human_xy, human_yaw, muscles):
        """``GeomPoser.pose`` with the articulated human standing at ``human_xy`` facing
        ``human_yaw`` in the muscle pose ``muscles`` float[95] (one gesture frame)."""
        xpos, xmat = self.agent_posed(scene, agent_xy, agent_yaw)
        hxpos, hxmat = self.human.geom_poses(muscles, human_xy, human_yaw)
        ids = self.human_geoms
        return xpos.at[ids].set(hxpos), xmat.at[ids].set(hxmat.reshape(-1, 9))
