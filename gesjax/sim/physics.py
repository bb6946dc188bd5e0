"""Agent motion through MJX physics: MoveAhead 0.25 m, RotateLeft/Right 15°, Stop.

A MoveAhead sets the agent's x/y joint velocity at the start of each of ``substeps`` MJX
steps to the speed that covers 0.25 m in them (free space gives the exact displacement),
then one more step with zero velocity lets the contact solver push any penetration out.
Contacts are frictionless (condim 1), so the agent slides along walls. Contact stiffness is
set so one step removes the normal velocity and the penetration (timeconst 2·dt/dmax,
damping ratio 0.5, dmax 0.9999). The velocity actuators have zero gain: through the
implicit integrator a servo's damping would weaken that push. The Newton solver solves the
contacts on the agent's three joints within its few iterations, where CG can stop short of
the solution when several contacts act at once. Each step checks the agent's nearest geoms
by true distance and every capsule-box contact (``mjx_contacts``), so neither furniture
beside long walls (MJX's ``max_geom_pairs`` budget) nor a box corner is missed. Rotations
set the yaw joint to an exact multiple of 15° (the agent is a vertical capsule: turning
never collides).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gesjax.sim import mjx_contacts

MOVE_AHEAD, ROTATE_LEFT, ROTATE_RIGHT, STOP = 0, 1, 2, 3
ACTION_NAMES = ("MoveAhead", "RotateLeft", "RotateRight", "Stop")
NUM_ACTIONS = 4
MOVE_DISTANCE = 0.25
ROTATION_DEGREES = 15.0
NUM_HEADINGS = 24                     # 360 / 15
COLLISION_TOLERANCE = 0.01            # a move this much short of 0.25 m is a collision
ACTUATOR_KV = 0.0                     # the joint velocity is set; only contacts change it
CONTACT_DMAX = 0.9999                 # MuJoCo's stiffest contact impedance
CONTACT_DAMPRATIO = 0.5


class AgentLayout(NamedTuple):
    """Static indices of the agent's joints, actuators and geom in the template model, and
    the geoms whose contact pairs with it each MJX step picks by distance (None where the
    layout was made without them: planar physics needs none)."""

    qpos: tuple[int, int, int]        # qpos addresses of agent_x, agent_y, agent_yaw
    dof: tuple[int, int, int]         # dof addresses
    actuator: tuple[int, int, int]    # agent_vx, agent_vy, agent_wz
    geom: int                         # agent_geom
    body: int                         # agent
    contacts: mjx_contacts.AgentContacts | None


def agent_layout(mj_model: mujoco.MjModel, with_contacts: bool = True) -> AgentLayout:
    """Looks up the template's agent joints, actuators, geom and body (by name), and with
    ``with_contacts`` the agent's MJX contact candidates (``mjx_contacts.agent_contacts``)."""
    def idx(kind, name):
        i = mujoco.mj_name2id(mj_model, kind, name)
        if i < 0:
            raise ValueError(f"scene model has no {kind.name[6:].lower()} named {name!r}")
        return int(i)
    joints = [idx(mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("agent_x", "agent_y", "agent_yaw")]
    qpos = tuple(int(mj_model.jnt_qposadr[j]) for j in joints)
    geom = idx(mujoco.mjtObj.mjOBJ_GEOM, "agent_geom")
    return AgentLayout(
        qpos=qpos,
        dof=tuple(int(mj_model.jnt_dofadr[j]) for j in joints),
        actuator=tuple(idx(mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                       for n in ("agent_vx", "agent_vy", "agent_wz")),
        geom=geom,
        body=idx(mujoco.mjtObj.mjOBJ_BODY, "agent"),
        contacts=mjx_contacts.agent_contacts(mj_model, geom, qpos) if with_contacts else None)


def tune_model(mj_model: mujoco.MjModel, timestep: float, iterations: int) -> mujoco.MjModel:
    """A copy of the template model with the env's physics settings (all scenes share them):
    time step, Newton solver and its iterations, the one-step contact stiffness and the
    actuator gains."""
    m = mj_model.__copy__()
    m.opt.timestep = timestep
    m.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    m.opt.iterations = iterations
    m.opt.ls_iterations = iterations
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    m.geom_solref[:] = (2.0 * timestep / CONTACT_DMAX, CONTACT_DAMPRATIO)
    m.geom_solimp[:] = (CONTACT_DMAX, CONTACT_DMAX, 0.001, 0.5, 2.0)
    layout = agent_layout(m, with_contacts=False)
    for a in layout.actuator:
        m.actuator_gainprm[a, 0] = ACTUATOR_KV
        m.actuator_biasprm[a, 1:3] = (0.0, -ACTUATOR_KV)
        m.actuator_ctrllimited[a] = 0
    return m


def heading_angle(heading_index):
    """Yaw in radians of a heading index (multiples of 15°, counter-clockwise from +x)."""
    return jnp.asarray(heading_index, jnp.float32) * np.float32(np.deg2rad(ROTATION_DEGREES))


def turn(heading_index, action):
    """Heading index after an action (left +1, right -1, modulo 24)."""
    delta = jnp.where(action == ROTATE_LEFT, 1, jnp.where(action == ROTATE_RIGHT, -1, 0))
    return (heading_index + delta) % NUM_HEADINGS


def set_pose(layout: AgentLayout, data, xy, heading_index):
    """Data with the agent at ``xy`` facing ``heading_index`` and at rest."""
    return set_pose_yaw(layout, data, xy, heading_angle(heading_index))


def set_pose_yaw(layout: AgentLayout, data, xy, yaw):
    """Data with the agent at ``xy`` facing ``yaw`` (radians) and at rest."""
    qpos = data.qpos.at[jnp.array(layout.qpos)].set(jnp.concatenate([xy, yaw[None]]))
    return data.replace(qpos=qpos, qvel=jnp.zeros_like(data.qvel))


def agent_xy(layout: AgentLayout, data):
    return data.qpos[jnp.array(layout.qpos[:2])]


class MoveResult(NamedTuple):
    data: object             # mjx.Data after the action (geom poses of the last step)
    xy: jnp.ndarray          # float32[2] agent position
    heading: jnp.ndarray     # int32 heading index
    displacement: jnp.ndarray  # float32 metres actually moved
    collided: jnp.ndarray    # bool: a MoveAhead fell short of 0.25 m by more than 1 cm


def act(model, layout: AgentLayout, data, heading_index, action, substeps: int) -> MoveResult:
    """Applies one action to one env (``data`` already holds the agent's pose); vmap for a
    batch. Every action runs the same MJX steps (with zero velocity unless MoveAhead)."""
    heading = turn(heading_index, action)
    yaw = heading_angle(heading)
    start = agent_xy(layout, data)
    data = set_pose(layout, data, start, heading)
    speed = jnp.where(action == MOVE_AHEAD, MOVE_DISTANCE / (substeps * model.opt.timestep), 0.0)
    command = jnp.stack([speed * jnp.cos(yaw), speed * jnp.sin(yaw), jnp.zeros_like(yaw)])
    dof, act_ids = jnp.array(layout.dof), jnp.array(layout.actuator)

    def drive(d, cmd):
        d = d.replace(ctrl=d.ctrl.at[act_ids].set(cmd), qvel=d.qvel.at[dof].set(cmd))
        return mjx_contacts.step(layout.contacts, model, d)

    data = jax.lax.fori_loop(0, substeps, lambda _, d: drive(d, command), data)
    data = drive(data, jnp.zeros(3, command.dtype))
    xy = agent_xy(layout, data)
    data = set_pose(layout, data, xy, heading)
    displacement = jnp.linalg.norm(xy - start)
    collided = (action == MOVE_AHEAD) & (displacement < MOVE_DISTANCE - COLLISION_TOLERANCE)
    return MoveResult(data, xy, heading, displacement, collided)


def select_scene(model, in_axes, scene):
    """One scene's model from a stacked model (fields with in_axes 0 indexed by ``scene``)."""
    return jax.tree.map(lambda x, a: x if a is None else x[scene], model, in_axes,
                        is_leaf=lambda x: x is None)
