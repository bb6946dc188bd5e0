"""Room -> MJCF text with the slot structure that every scene shares.

All scenes have the same geoms in the same order with the same types and collision flags
(so one jit can batch any of them): the floor, the ceiling, ``N_WALL`` wall segments, then
fixed-size pools of solid boxes, visual boxes, spheres, capsules and ellipsoids, then the
template bodies ``agent`` and ``human``. A room fills its pools in object order; unused
slots are parked far below the floor with a tiny size. Only positions, orientations, sizes
and colours differ between scenes.
"""

from __future__ import annotations

import numpy as np

from .catalog import AGENT_HEIGHT, AGENT_RADIUS
from .layout import DECIMALS, Part, Room

#: (pool, shape, solid, slots), in geom order.
POOLS = (
    ("floor", "box", False, 1),
    ("ceiling", "box", False, 1),
    ("wall", "box", True, 34),
    ("solid", "box", True, 26),
    ("box", "box", False, 64),
    ("sphere", "sphere", False, 14),
    ("capsule", "capsule", False, 30),
    ("ellipsoid", "ellipsoid", False, 22),
)
PARK_Z = -50.0
PARK_SIZE = 0.01
#: Collision bits: world solids are hit by the agent only; the human is hit by the agent only.
AGENT_CONTYPE, AGENT_CONAFFINITY = 3, 0
SOLID_CONAFFINITY = 1
HUMAN_CONAFFINITY = 2
AGENT_MASS = 40.0
AGENT_RGBA = (0.95, 0.75, 0.10, 1.0)
HUMAN_RGBA = (0.85, 0.62, 0.48, 1.0)
CLOTHES_RGBA = (0.20, 0.30, 0.55, 1.0)
HUMAN_POS = (1.0, 0.0, 0.0)
CEILING_GROUP = 3                  # hidden in MuJoCo's viewer by default
MAX_GEOM_PAIRS = 8
#: One model name for all scenes (MuJoCo stores it with the names every scene must share).
MODEL_NAME = "gesjax_scene"
MAX_CONTACT_POINTS = 8

# Capsule orientations. Never the identity: MuJoCo flags geoms whose frame matches their
# body's (geom_sameframe), and that flag must be the same in every scene for each slot.
_AXIS_QUAT = {"x": (0.7071068, 0.0, 0.7071068, 0.0), "y": (0.7071068, -0.7071068, 0.0, 0.0),
              "z": (0.7071068, 0.0, 0.0, 0.7071068)}

#: The human figure (own frame: facing +x, y to its left): name, shape, fromto or centre,
#: radius, collides with the agent.
HUMAN_GEOMS = (
    ("human_head", "sphere", (0.0, 0.0, 1.585), 0.105, True),
    ("human_nose", "sphere", (0.095, 0.0, 1.585), 0.025, False),
    ("human_torso", "capsule", (0.0, 0.0, 1.02, 0.0, 0.0, 1.36), 0.16, True),
    ("human_pelvis", "capsule", (0.0, -0.09, 0.9, 0.0, 0.09, 0.9), 0.12, False),
    ("human_leg_l", "capsule", (0.0, 0.1, 0.82, 0.0, 0.1, 0.1), 0.075, True),
    ("human_leg_r", "capsule", (0.0, -0.1, 0.82, 0.0, -0.1, 0.1), 0.075, True),
    ("human_foot_l", "capsule", (-0.02, 0.1, 0.04, 0.14, 0.1, 0.04), 0.04, False),
    ("human_foot_r", "capsule", (-0.02, -0.1, 0.04, 0.14, -0.1, 0.04), 0.04, False),
    ("human_upperarm_l", "capsule", (0.0, 0.22, 1.38, 0.0, 0.25, 1.1), 0.05, False),
    ("human_forearm_l", "capsule", (0.0, 0.25, 1.1, 0.03, 0.26, 0.84), 0.042, False),
    ("human_upperarm_r", "capsule", (0.0, -0.22, 1.38, 0.0, -0.25, 1.1), 0.05, False),
    ("human_forearm_r", "capsule", (0.0, -0.25, 1.1, 0.03, -0.26, 0.84), 0.042, False),
)


class SlotOverflow(ValueError):
    """A room needs more geoms of one kind than the shared slot structure has."""


def fmt(x: float) -> str:
    """Fixed-decimal float text with trailing zeros removed; never '-0'."""
    s = f"{float(x):.{DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _v(xs) -> str:
    return " ".join(fmt(x) for x in xs)


def pool_of(part: Part) -> str:
    if part.shape == "box":
        return "solid" if part.solid else "box"
    return part.shape


def mj_size(part: Part) -> tuple[float, ...]:
    h = part.half
    if part.shape in ("box", "ellipsoid"):
        return h
    if part.shape == "sphere":
        return (h[0],)
    r = min(v for a, v in zip("xyz", h) if a != part.axis)
    length = dict(zip("xyz", h))[part.axis]
    return (r, max(length - r, 1e-4))


def slot_names(pools=POOLS) -> list[str]:
    """Names of the world geom slots of ``pools`` (all of them by default), in geom order."""
    out = []
    for pool, _shape, _solid, n in pools:
        if n == 1:
            out.append(pool)
        else:
            out += [f"{pool}_{k:02d}" for k in range(n)]
    return out


def assign_slots(room: Room) -> tuple[dict[str, tuple[Part, str]], dict[int, list[str]]]:
    """Map slot name -> (part, comment), and object index -> its parts' slot names."""
    used = {pool: 0 for pool, *_ in POOLS}
    cap = {pool: n for pool, _s, _so, n in POOLS}
    slots: dict[str, tuple[Part, str]] = {"floor": (room.floor, "floor"),
                                          "ceiling": (room.ceiling, "ceiling")}
    if len(room.walls) > cap["wall"]:
        raise SlotOverflow(f"{room.name}: {len(room.walls)} wall segments > {cap['wall']} slots")
    for k, w in enumerate(room.walls):
        slots[f"wall_{k:02d}"] = (w, "wall segment")
    obj_slots: dict[int, list[str]] = {}
    counts: dict[int, int] = {}
    for i, o in enumerate(room.objects):
        label = o.name
        if o.category >= 0:
            counts[o.category] = counts.get(o.category, 0) + 1
            label = f"{o.name} #{counts[o.category] - 1}"
        names = []
        for j, p in enumerate(o.parts):
            pool = pool_of(p)
            if used[pool] >= cap[pool]:
                raise SlotOverflow(f"{room.name}: more than {cap[pool]} '{pool}' geoms needed")
            name = f"{pool}_{used[pool]:02d}"
            used[pool] += 1
            main = " (target geom)" if o.category >= 0 and j == o.main else ""
            slots[name] = (p, f"{label}{main}" + (f", {o.note}" if o.note else ""))
            names.append(name)
        obj_slots[i] = names
    return slots, obj_slots


def _geom_line(name: str, shape: str, solid: bool, part: Part | None, comment: str,
               group: int = 0) -> str:
    cls = ' class="solid"' if solid else ""
    grp = f' group="{group}"' if group else ""
    axis = "z" if part is None else part.axis
    quat = f' quat="{_v(_AXIS_QUAT[axis])}"' if shape == "capsule" else ""
    if part is None:
        size = {"box": 3, "ellipsoid": 3, "sphere": 1, "capsule": 2}[shape]
        return (f'    <geom name="{name}"{cls} type="{shape}" pos="0 0 {fmt(PARK_Z)}"{quat} '
                f'size="{_v([PARK_SIZE] * size)}" rgba="0 0 0 0"{grp}/>')
    return (f'    <geom name="{name}"{cls} type="{shape}" pos="{_v(part.center)}"{quat} '
            f'size="{_v(mj_size(part))}" rgba="{_v(part.rgba)}"{grp}/>  <!-- {comment} -->')


def _yaw_quat(yaw: float):
    # never exactly the identity, for the same reason as the capsules (body_sameframe)
    if abs(np.sin(yaw / 2)) < 1e-3:
        yaw = 2e-3
    return (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))


def agent_body_lines(geom_attrs: str) -> list[str]:
    """The agent's MJCF body: a vertical capsule of AGENT_RADIUS from the floor to AGENT_HEIGHT
    on x, y slide joints and a yaw hinge (the names gesjax.sim.physics looks up), its geom
    given `geom_attrs`; for worldbody, 4-space indent."""
    axis = (0.0, 0.0, AGENT_RADIUS, 0.0, 0.0, AGENT_HEIGHT - AGENT_RADIUS)
    return [
        '    <body name="agent" pos="0 0 0">',
        '      <joint name="agent_x" type="slide" axis="1 0 0"/>',
        '      <joint name="agent_y" type="slide" axis="0 1 0"/>',
        '      <joint name="agent_yaw" type="hinge" axis="0 0 1"/>',
        f'      <geom name="agent_geom" type="capsule" fromto="{_v(axis)}" '
        f'size="{fmt(AGENT_RADIUS)}" {geom_attrs}/>',
        "    </body>",
    ]


def room_mjcf(room: Room) -> tuple[str, dict[int, list[str]]]:
    """MJCF text of a room and, per object index, the slot names of its geoms.

    The agent's joints are world x, y and yaw (qpos 0: the room centre); the human's default
    pose is the same in every scene (1 m ahead of the agent, facing it): the env places both
    per episode. Moving the human per scene would change derived fields (light_poscom0).
    """
    slots, obj_slots = assign_slots(room)
    lines = [
        f'<mujoco model="{MODEL_NAME}">',
        f"  <!-- gesjax scene {room.name}: {room.room_type}, {fmt(room.width)} x "
        f"{fmt(room.depth)} m, seed {list(room.seed)}. Generated by "
        "`python -m gesjax.scenes build`; do not edit. -->",
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option timestep="0.05" integrator="implicitfast" iterations="4" ls_iterations="4" '
        'solver="CG"/>',
        '  <statistic center="0 0 1.3" extent="6"/>',
        "  <visual>",
        '    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>',
        '    <map znear="0.01"/>',
        "  </visual>",
        "  <custom>",
        f'    <numeric name="max_geom_pairs" data="{MAX_GEOM_PAIRS}"/>',
        f'    <numeric name="max_contact_points" data="{MAX_CONTACT_POINTS}"/>',
        "  </custom>",
        "  <asset>",
        '    <material name="matte" specular="0.05" shininess="0.05"/>',
        "  </asset>",
        "  <default>",
        '    <geom material="matte" condim="1" contype="0" conaffinity="0"/>',
        '    <default class="solid">',
        f'      <geom conaffinity="{SOLID_CONAFFINITY}"/>',
        "    </default>",
        "  </default>",
        "  <worldbody>",
        '    <light name="room_light" pos="0 0 2.45" dir="0 0 -1" castshadow="false" '
        'diffuse="0.5 0.5 0.5" cutoff="90"/>',
        '    <light name="sky" directional="true" pos="0 0 5" dir="0.3 0.2 -1" castshadow="false" '
        'diffuse="0.25 0.25 0.25"/>',
    ]
    for pool, shape, solid, n in POOLS:
        names = [pool] if n == 1 else [f"{pool}_{k:02d}" for k in range(n)]
        group = CEILING_GROUP if pool == "ceiling" else 0
        for name in names:
            part, comment = slots.get(name, (None, ""))
            lines.append(_geom_line(name, shape, solid, part, comment, group))
    lines += agent_body_lines(f'contype="{AGENT_CONTYPE}" conaffinity="{AGENT_CONAFFINITY}" '
                              f'condim="1" mass="{fmt(AGENT_MASS)}" rgba="{_v(AGENT_RGBA)}"')
    lines += [
        f'    <body name="human" mocap="true" pos="{_v(HUMAN_POS)}" '
        f'quat="{_v(_yaw_quat(np.pi))}">',
    ]
    for name, shape, geo, r, collide in HUMAN_GEOMS:
        where = f'pos="{_v(geo)}"' if shape == "sphere" else f'fromto="{_v(geo)}"'
        aff = f' conaffinity="{HUMAN_CONAFFINITY}"' if collide else ""
        rgba = CLOTHES_RGBA if name in ("human_torso", "human_pelvis", "human_leg_l",
                                        "human_leg_r") else HUMAN_RGBA
        lines.append(f'      <geom name="{name}" type="{shape}" {where} size="{fmt(r)}"{aff} '
                     f'rgba="{_v(rgba)}"/>')
    lines += [
        "    </body>",
        "  </worldbody>",
        "  <actuator>",
        '    <velocity name="agent_vx" joint="agent_x" kv="400" ctrlrange="-2 2"/>',
        '    <velocity name="agent_vy" joint="agent_y" kv="400" ctrlrange="-2 2"/>',
        '    <velocity name="agent_wz" joint="agent_yaw" kv="40" ctrlrange="-4 4"/>',
        "  </actuator>",
    ]
    lines += ["</mujoco>", ""]
    return "\n".join(lines), obj_slots
