"""The human in the scene: where the capsule figure stands, how it faces, its pose as seen
by the agent, and points expressed in its own frame (x forward, y left, z up)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

#: The human stands where this many cells around it (a square of side 2·r+1) are navigable,
#: so it never plugs a corridor; scenes without such a cell fall back to every start cell.
CLEARANCE_CELLS = 2
TURN_RANGE = np.pi / 2           # turned by a random angle in ±90° after facing the target


def human_mask(navigable: np.ndarray, start_mask: np.ndarray) -> np.ndarray:
    """bool[S, GH, GW]: reachable cells with open space around them (host-side, once)."""
    r = CLEARANCE_CELLS
    nav = np.pad(np.asarray(navigable, bool), ((0, 0), (r, r), (r, r)))
    gh, gw = start_mask.shape[1:]
    open_ = np.ones_like(start_mask, bool)
    for di in range(2 * r + 1):
        for dj in range(2 * r + 1):
            open_ &= nav[:, di:di + gh, dj:dj + gw]
    mask = open_ & start_mask
    empty = ~mask.reshape(len(mask), -1).any(axis=1)
    mask[empty] = start_mask[empty]
    return mask


def mocap_index(mj_model: mujoco.MjModel) -> int:
    """The human body's index into ``data.mocap_pos``."""
    body = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "human")
    if body < 0 or mj_model.body_mocapid[body] < 0:
        raise ValueError("scene model has no mocap body named 'human'")
    return int(mj_model.body_mocapid[body])


def geoms_below(mj_model: mujoco.MjModel, body: int) -> np.ndarray:
    """int64[N]: the ids of every geom in the tree of ``body``, a child of the world."""
    return np.nonzero(mj_model.body_rootid[mj_model.geom_bodyid] == body)[0]


def rigid_geoms(mj_model: mujoco.MjModel) -> np.ndarray:
    """int64[N]: the geom ids of the rigid figure (every geom below the mocap body ``human``)."""
    body = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "human")
    if body < 0:
        raise ValueError("scene model has no body named 'human'")
    return geoms_below(mj_model, body)


def bearing(from_xy, to_xy):
    """Heading (radians, counter-clockwise from +x) of the direction from one point to another."""
    d = to_xy - from_xy
    return jnp.arctan2(d[..., 1], d[..., 0])


def facing_yaw(key, human_xy, target_xy):
    """The human's yaw: facing the target, then turned uniformly within ±90°."""
    return bearing(human_xy, target_xy) + jax.random.uniform(
        key, (), minval=-TURN_RANGE, maxval=TURN_RANGE)


def place(data, mocap: int, human_xy, yaw):
    """Data with the human's mocap body at ``human_xy`` on the floor, turned to ``yaw``."""
    pos = jnp.concatenate([human_xy, jnp.zeros(1, human_xy.dtype)])
    quat = jnp.stack([jnp.cos(yaw / 2), 0.0 * yaw, 0.0 * yaw, jnp.sin(yaw / 2)])
    return data.replace(mocap_pos=data.mocap_pos.at[mocap].set(pos),
                        mocap_quat=data.mocap_quat.at[mocap].set(quat))


def to_human_frame(point, human_xy, yaw):
    """A world point [3] in the human's frame (origin on the floor under the pelvis)."""
    dx, dy = point[0] - human_xy[0], point[1] - human_xy[1]
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    return jnp.stack([c * dx + s * dy, -s * dx + c * dy, point[2]])


def pose_in_agent_frame(human_xy, human_yaw, agent_xy, agent_yaw):
    """float32[4]: the human's x, y in the agent's frame (x ahead, y left) and the cos, sin of
    its heading relative to the agent's."""
    dx, dy = human_xy[0] - agent_xy[0], human_xy[1] - agent_xy[1]
    c, s = jnp.cos(agent_yaw), jnp.sin(agent_yaw)
    rel = human_yaw - agent_yaw
    return jnp.stack([c * dx + s * dy, -s * dx + c * dy, jnp.cos(rel), jnp.sin(rel)]
                     ).astype(jnp.float32)
