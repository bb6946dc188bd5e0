"""The articulated human: a MuJoCo body tree whose kinematics are ``gestures.skeleton``'s.

The tree (human frame: x forward, y left, z up, origin on the floor under the pelvis):

    human (slide x, slide y, hinge yaw: where it stands)
    └ pelvis ─ spine ─ chest ─ upper_chest ─ neck ─ head
      │                        └ shoulder_l/r (3 slides) ─ upper_arm ─ forearm ─ hand ─ index
      └ thigh_l/r ─ shank ─ foot

Every body frame is its parent's at zero joint angles, so a hinge's rotation is about a fixed
axis of its parent's frame, and a body's hinges compose in the order they are listed, as
``skeleton.py`` composes its rotations:

- spine, chest, upper chest (``torso_rotation``) and neck, head (``head_rotation``): hinges
  z, y, x, ``Rz(-Twist/Turn) Ry(-Front-Back/Nod) Rx(Left-Right/Tilt)``;
- upper arm (``arm_frame``, left side sign ``s = +1``): ``Rz(s (Arm Front-Back - 30°))``,
  ``Rx(s (Arm Down-Up - 40°))`` and the Arm Twist about the arm (local -y); the arm runs along
  ``s y`` and bends in the plane the twist selects;
- forearm: the elbow ``Rz(s (Forearm Stretch - 80°))``, then the Forearm Twist about the
  forearm; the palm faces local -z, the thumb side is +x;
- hand: Hand In-Out about the palm normal, then Hand Down-Up about the thumb axis, which
  carries the forearm direction to ``arm_frame``'s hand direction;
- index: a slide along the hand that retracts the finger by ``INDEX_CURL_SHORTENING`` of the
  hand per unit of ``index_curl``, the skeleton's shortened index tip;
- shoulder: three slides in the upper chest's frame (``shoulder_position`` moves the shoulder
  joint without turning it);
- legs (``_leg``): the thigh ``Ry(Upper Leg Front-Back - 30°) Rx(s (In-Out - 8°))``; the knee
  bends in the pelvis's sagittal plane whatever the abduction, ``Rx(-s abd) Ry(knee)
  Rx(s abd)``, one ball joint (three hinges would lock when the knee is straight, the
  T-pose); the foot keeps the pelvis's orientation: ``Rx(-s abd)`` and one hinge of
  ``Ry(thigh flex - knee flex)`` (qpos Lower Leg Stretch - Upper Leg Front-Back) undo the
  leg's rotation, then Foot Up-Down turns it about a pivot ``TOE_DROP`` of the foot below
  the ankle.

A hinge's qpos is the angle (radians) of the muscle it takes (the foot's: a difference of
two) and its ``ref`` is that angle's offset in ``skeleton.py`` (e.g. the elbow's 80°), so its
rotation, qpos - ref, is skeleton.py's; the knee ball's qpos is the quaternion of its turns. At qpos = ref (the model's qpos0) the human stands in
a T-pose: arms straight out to the sides, palms down, legs straight. Every skeleton joint point is a site named ``human_<joint>`` (with
``_l``/``_r`` for paired ones). Geoms are capsules, spheres and ellipsoids only (what the ray
casters render), with no collisions. The dimensions come from a skeleton description
(``skeleton_description``: skeleton.py's); one that lacks a joint is refused, naming it.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from gesjax.gestures import muscles as M
from gesjax.gestures import skeleton as S
from gesjax.scenes.mjcf import CLOTHES_RGBA, HUMAN_RGBA
from gesjax.sim.human import geoms_below

ROOT = "human"
MODEL_NAME = "gesjax_human"
#: The humans an env can show (``EnvConfig.human``): the scene file's rigid figure, or this
#: body tree attached beside it.
HUMANS = ("rigid", "articulated")
SIDE_SUFFIX = ("l", "r")
#: The skeleton's joint points, in ``skeleton.Skeleton`` order (the paired ones have a side).
MIDLINE_JOINTS = ("pelvis", "chest", "upper_chest", "neck", "head", "head_top", "eye")
PAIRED_JOINTS = ("shoulder", "elbow", "wrist", "fingertip", "index_tip", "hip", "knee", "ankle", "toe")
REQUIRED_JOINTS = MIDLINE_JOINTS + PAIRED_JOINTS

# Geom sizes (metres) that skeleton.py leaves open: how thick each segment is.
HIPS_HALF = (0.11, 0.16, 0.09)
ABDOMEN_HALF = (0.10, 0.14, 0.09)
CHEST_HALF = (0.11, 0.16, 0.10)
UPPER_CHEST_HALF = (0.115, 0.17, 0.12)
CLAVICLE_RADIUS = 0.05
NECK_RADIUS = 0.05
HEAD_RADIUS, NOSE_RADIUS = 0.105, 0.022
SHOULDER_RADIUS, UPPER_ARM_RADIUS, FOREARM_RADIUS = 0.055, 0.048, 0.038
PALM_HALF = (0.042, 0.055, 0.018)    # thumb side, along the hand, palm normal
KNUCKLE = 0.10                       # wrist -> index knuckle along the hand
INDEX_RADIUS, THUMB_RADIUS = 0.009, 0.011
THIGH_RADIUS, SHANK_RADIUS, FOOT_RADIUS = 0.07, 0.05, 0.03


class HumanBodyError(ValueError):
    """A skeleton description or model the articulated human cannot be built from or posed in;
    the message names the missing joint."""


class Turn(NamedTuple):
    """A rotation about ``axis`` (the joint's body frame) by the weighted sum of muscle angles
    ``muscles`` ((index, weight) pairs) less ``ref_deg``."""
    axis: tuple[float, float, float]
    muscles: tuple[tuple[int, float], ...]
    ref_deg: float = 0.0


class Joint(NamedTuple):
    """One joint of the tree. ``role``: "muscle" (a hinge turned by its one ``turns`` entry,
    whose axis and ``ref`` it takes, or a ball turned by its ``turns`` composed in order),
    "place" (where the human stands: x, y, yaw by ``component``), "shoulder" (slide
    ``component`` of side ``side``'s shoulder) or "index" (side ``side``'s index retraction)."""
    name: str
    kind: str                                   # "hinge", "ball" or "slide"
    axis: tuple[float, float, float]
    role: str
    turns: tuple[Turn, ...] = ()
    side: int = 0
    component: int = 0
    anchor: tuple[float, float, float] = (0.0, 0.0, 0.0)


class Geom(NamedTuple):
    """A geom: a capsule's ``where`` is its fromto (6), a sphere's or ellipsoid's its centre."""
    name: str
    shape: str
    where: tuple
    size: tuple
    rgba: tuple


class Body(NamedTuple):
    """A body at ``pos`` in its parent's frame, with its joints (applied in order), its
    skeleton joint sites (label, position) and its geoms."""
    name: str
    parent: str | None
    pos: tuple
    joints: tuple[Joint, ...] = ()
    sites: tuple[tuple[str, tuple], ...] = ()
    geoms: tuple[Geom, ...] = ()


def muscles_read(joint: Joint) -> tuple[int, ...]:
    """The muscles whose values set ``joint``'s qpos: its turns'; a shoulder slide's
    Shoulder Down-Up and Front-Back (``skeleton.shoulder_position``); an index slide's three
    index Stretched muscles (``skeleton.index_curl``)."""
    side = S.SIDES[joint.side]
    if joint.role == "muscle":
        return tuple(dict.fromkeys(m for turn in joint.turns for m, _ in turn.muscles))
    if joint.role == "shoulder":
        return (M.ARM[side] + M.SHOULDER_DU, M.ARM[side] + M.SHOULDER_FB)
    if joint.role == "index":
        hand = f"{side.capitalize()}Hand.Index"
        return tuple(M.muscle_index(f"{hand}.{k} Stretched") for k in (1, 2, 3))
    return ()


def skeleton_description() -> dict[str, tuple[float, float, float]]:
    """skeleton.py's dimensions: each joint point -> its offset from the joint it hangs off, in
    that joint's frame at zero joint angles (the left side of paired joints; the right is the
    mirror image y -> -y). The pelvis hangs off the floor point under it; arms run along +y
    and legs along -z at zero angles."""
    return {
        "pelvis": (0.0, 0.0, S.PELVIS_HEIGHT), "chest": (0.0, 0.0, S.SPINE_LENGTH),
        "upper_chest": (0.0, 0.0, S.CHEST_LENGTH), "neck": (0.0, 0.0, S.NECK_BASE),
        "head": (0.0, 0.0, S.NECK_LENGTH), "head_top": (0.0, 0.0, S.HEAD_TOP), "eye": S.EYE_OFFSET,
        "shoulder": S.SHOULDER_OFFSET, "elbow": (0.0, S.UPPER_ARM, 0.0),
        "wrist": (0.0, S.FOREARM, 0.0), "fingertip": (0.0, S.HAND, 0.0),
        "index_tip": (0.0, S.HAND, 0.0), "hip": S.HIP_OFFSET, "knee": (0.0, 0.0, -S.THIGH),
        "ankle": (0.0, 0.0, -S.SHANK), "toe": (S.FOOT, 0.0, -S.TOE_DROP * S.FOOT),
    }


def check_description(description: dict) -> dict[str, np.ndarray]:
    """The description's offsets as float64[3] arrays; raises HumanBodyError naming the first
    joint the tree needs that it lacks or gives without three numbers."""
    out = {}
    for joint in REQUIRED_JOINTS:
        if joint not in description:
            raise HumanBodyError(f"skeleton description lacks joint {joint!r}; the articulated "
                                 f"human needs {', '.join(REQUIRED_JOINTS)}")
        offset = np.asarray(description[joint], np.float64)
        if offset.shape != (3,) or not np.isfinite(offset).all():
            raise HumanBodyError(f"skeleton description: joint {joint!r} must be an offset of 3 "
                                 f"finite numbers, got {description[joint]!r}")
        out[joint] = offset
    return out


def _sided(v, s: float) -> tuple:
    return (float(v[0]), s * float(v[1]), float(v[2]))


def _turn(axis, muscles, ref_deg: float = 0.0) -> Turn:
    """A Turn; ``muscles`` is one muscle index (weight 1) or (index, weight) pairs."""
    pairs = ((muscles, 1.0),) if isinstance(muscles, int) else tuple(muscles)
    return Turn(tuple(float(a) for a in axis), pairs, float(ref_deg))


def _hinge(name: str, axis, muscles, ref_deg: float = 0.0, anchor=(0.0, 0.0, 0.0)) -> Joint:
    turn = _turn(axis, muscles, ref_deg)
    return Joint(name, "hinge", turn.axis, "muscle", (turn,), anchor=tuple(float(a) for a in anchor))


def _euler_hinges(part: str, block: int, first: int, second: int, third: int) -> tuple[Joint, ...]:
    """The z, y, x hinges of ``torso_rotation`` / ``head_rotation``: ``Rz(-m[third])
    Ry(-m[second]) Rx(m[first])``, ``m`` the block's muscle angles by offset."""
    return (_hinge(f"{ROOT}_{part}_z", (0, 0, -1), block + third),
            _hinge(f"{ROOT}_{part}_y", (0, -1, 0), block + second),
            _hinge(f"{ROOT}_{part}_x", (1, 0, 0), block + first))


def _capsule(name, a, b, r, rgba) -> Geom:
    return Geom(name, "capsule", tuple(a) + tuple(b), (r,), rgba)


def _torso(d: dict) -> list[Body]:
    z = lambda joint: d[joint][2]
    skin, cloth = HUMAN_RGBA, CLOTHES_RGBA
    head_centre = (0.01, 0.0, 0.45 * z("head_top"))
    nose = (d["eye"][0] + 0.015, 0.0, d["eye"][2] - 0.005)
    return [
        Body(ROOT, None, (0.0, 0.0, 0.0), joints=(
            Joint(f"{ROOT}_x", "slide", (1.0, 0.0, 0.0), "place", component=0),
            Joint(f"{ROOT}_y", "slide", (0.0, 1.0, 0.0), "place", component=1),
            Joint(f"{ROOT}_yaw", "hinge", (0.0, 0.0, 1.0), "place", component=2))),
        Body(f"{ROOT}_pelvis", ROOT, tuple(d["pelvis"]), sites=(("pelvis", (0, 0, 0)),),
             geoms=(Geom(f"{ROOT}_hips", "ellipsoid", (0.0, 0.0, -0.02), HIPS_HALF, cloth),)),
        Body(f"{ROOT}_spine", f"{ROOT}_pelvis", (0.0, 0.0, 0.0),
             joints=_euler_hinges("spine", M.SPINE, M.LEFT_RIGHT, M.FRONT_BACK, M.TWIST),
             geoms=(Geom(f"{ROOT}_abdomen", "ellipsoid", (0.0, 0.0, z("chest") / 2), ABDOMEN_HALF,
                         cloth),)),
        Body(f"{ROOT}_chest", f"{ROOT}_spine", tuple(d["chest"]),
             joints=_euler_hinges("chest", M.CHEST, M.LEFT_RIGHT, M.FRONT_BACK, M.TWIST),
             sites=(("chest", (0, 0, 0)),),
             geoms=(Geom(f"{ROOT}_chest", "ellipsoid", (0.0, 0.0, z("upper_chest") / 2),
                         CHEST_HALF, cloth),)),
        Body(f"{ROOT}_upper_chest", f"{ROOT}_chest", tuple(d["upper_chest"]),
             joints=_euler_hinges("upper_chest", M.UPPER_CHEST, M.LEFT_RIGHT, M.FRONT_BACK, M.TWIST),
             sites=(("upper_chest", (0, 0, 0)),),
             geoms=(Geom(f"{ROOT}_upper_chest", "ellipsoid", (0.0, 0.0, 0.45 * z("neck")),
                         UPPER_CHEST_HALF, cloth),
                    _capsule(f"{ROOT}_clavicles", _sided(d["shoulder"], -0.85),
                             _sided(d["shoulder"], 0.85), CLAVICLE_RADIUS, cloth))),
        Body(f"{ROOT}_neck", f"{ROOT}_upper_chest", tuple(d["neck"]),
             joints=_euler_hinges("neck", M.NECK, M.TILT, M.NOD, M.TURN),
             sites=(("neck", (0, 0, 0)),),
             geoms=(_capsule(f"{ROOT}_neck", (0, 0, 0), d["head"], NECK_RADIUS, skin),)),
        Body(f"{ROOT}_head", f"{ROOT}_neck", tuple(d["head"]),
             joints=_euler_hinges("head", M.HEAD, M.TILT, M.NOD, M.TURN),
             sites=(("head", (0, 0, 0)), ("head_top", tuple(d["head_top"])), ("eye", tuple(d["eye"]))),
             geoms=(Geom(f"{ROOT}_head", "sphere", head_centre, (HEAD_RADIUS,), skin),
                    Geom(f"{ROOT}_nose", "sphere", nose, (NOSE_RADIUS,), skin))),
    ]


def _arm(d: dict, side: int) -> list[Body]:
    s, x = S.SIDE_SIGNS[side], SIDE_SUFFIX[side]
    base = M.ARM[S.SIDES[side]]
    name = lambda part: f"{ROOT}_{part}_{x}"
    along = lambda joint: _sided(d[joint], s)
    skin = HUMAN_RGBA
    index_tip = along("index_tip")
    shoulder_slides = tuple(Joint(name(f"shoulder_{a}"), "slide", tuple(np.eye(3)[k]), "shoulder",
                                  side=side, component=k) for k, a in enumerate("xyz"))
    return [
        Body(name("shoulder"), f"{ROOT}_upper_chest", _sided(d["shoulder"], s), shoulder_slides,
             sites=(("shoulder_" + x, (0, 0, 0)),),
             geoms=(Geom(name("shoulder"), "sphere", (0, 0, 0), (SHOULDER_RADIUS,), CLOTHES_RGBA),)),
        Body(name("upper_arm"), name("shoulder"), (0.0, 0.0, 0.0), joints=(
            _hinge(name("arm_front_back"), (0, 0, s), base + M.ARM_FB, S.ARM_FORWARD_ZERO),
            _hinge(name("arm_down_up"), (s, 0, 0), base + M.ARM_DU, -S.ARM_ELEVATION_ZERO),
            _hinge(name("arm_twist"), (0, -1, 0), base + M.ARM_TWIST)),
            geoms=(_capsule(name("upper_arm"), (0, 0, 0), along("elbow"), UPPER_ARM_RADIUS,
                            CLOTHES_RGBA),)),
        Body(name("forearm"), name("upper_arm"), along("elbow"), joints=(
            _hinge(name("elbow"), (0, 0, s), base + M.FOREARM_STRETCH, S.ELBOW_FLEX_ZERO),
            _hinge(name("forearm_twist"), (0, -1, 0), base + M.FOREARM_TWIST)),
            sites=(("elbow_" + x, (0, 0, 0)),),
            geoms=(_capsule(name("forearm"), (0, 0, 0), along("wrist"), FOREARM_RADIUS, skin),)),
        Body(name("hand"), name("forearm"), along("wrist"), joints=(
            _hinge(name("hand_in_out"), (0, 0, -s), base + M.HAND_IO),
            _hinge(name("hand_down_up"), (s, 0, 0), base + M.HAND_DU)),
            sites=(("wrist_" + x, (0, 0, 0)), ("fingertip_" + x, along("fingertip"))),
            geoms=(Geom(name("palm"), "ellipsoid", (0.0, s * PALM_HALF[1], 0.0), PALM_HALF, skin),
                   _capsule(name("thumb"), (0.03, s * 0.03, -0.01), (0.055, s * 0.07, -0.015),
                            THUMB_RADIUS, skin))),
        Body(name("index"), name("hand"), (0.0, 0.0, 0.0),
             joints=(Joint(name("index_curl"), "slide", (0.0, -s, 0.0), "index", side=side),),
             sites=(("index_tip_" + x, index_tip),),
             geoms=(_capsule(name("index"), (0.0, s * KNUCKLE, 0.0),
                             (0.0, index_tip[1] - s * INDEX_RADIUS, 0.0), INDEX_RADIUS, skin),)),
    ]


def _leg(d: dict, side: int) -> list[Body]:
    s, x = S.SIDE_SIGNS[side], SIDE_SUFFIX[side]
    base = M.LEG[S.SIDES[side]]
    name = lambda part: f"{ROOT}_{part}_{x}"
    fb, io, stretch = base + M.UPPER_LEG_FB, base + M.UPPER_LEG_IO, base + M.LOWER_LEG_STRETCH
    flex_ref, abd_ref, knee_ref = S.THIGH_FLEX_ZERO, -S.THIGH_ABDUCTION_ZERO, S.KNEE_FLEX_ZERO
    knee, ankle, toe = (_sided(d[joint], s) for joint in ("knee", "ankle", "toe"))
    pivot = (0.0, 0.0, toe[2])
    return [
        Body(name("thigh"), f"{ROOT}_pelvis", _sided(d["hip"], s), joints=(
            _hinge(name("hip_flex"), (0, 1, 0), fb, flex_ref),
            _hinge(name("hip_abduct"), (s, 0, 0), io, abd_ref)),
            sites=(("hip_" + x, (0, 0, 0)),),
            geoms=(_capsule(name("thigh"), (0, 0, 0), knee, THIGH_RADIUS, CLOTHES_RGBA),)),
        Body(name("shank"), name("thigh"), knee, joints=(
            Joint(name("knee"), "ball", (0.0, 0.0, 1.0), "muscle", (
                _turn((-s, 0, 0), io, abd_ref), _turn((0, -1, 0), stretch, knee_ref),
                _turn((s, 0, 0), io, abd_ref))),),
            sites=(("knee_" + x, (0, 0, 0)), ("ankle_" + x, ankle)),
            geoms=(_capsule(name("shank"), (0, 0, 0), ankle, SHANK_RADIUS, CLOTHES_RGBA),)),
        Body(name("foot"), name("shank"), ankle, joints=(
            _hinge(name("ankle_unabduct"), (-s, 0, 0), io, abd_ref),
            _hinge(name("ankle_unbend"), (0, 1, 0), ((stretch, 1.0), (fb, -1.0)), knee_ref - flex_ref),
            _hinge(name("foot_up"), (0, -1, 0), base + M.FOOT_UD, anchor=pivot)),
            sites=(("toe_" + x, toe),),
            geoms=(_capsule(name("foot"), (-0.02, 0.0, toe[2]), (toe[0] - FOOT_RADIUS, 0.0, toe[2]),
                            FOOT_RADIUS, HUMAN_RGBA),)),
    ]


def body_tree(description: dict | None = None) -> tuple[Body, ...]:
    """The bodies of the articulated human, parents first, sized by ``description``
    (``skeleton_description()`` by default; checked by ``check_description``)."""
    d = check_description(skeleton_description() if description is None else description)
    bodies = _torso(d)
    for side in (0, 1):
        bodies += _arm(d, side)
    for side in (0, 1):
        bodies += _leg(d, side)
    return tuple(bodies)


def _num(x: float) -> str:
    """Shortest text that reads back as the same float64 (no rounding of the kinematics)."""
    text = repr(float(x)) if x != 0 else "0"
    return text[:-2] if text.endswith(".0") else text


def _nums(xs) -> str:
    return " ".join(_num(v) for v in xs)


def _joint_line(j: Joint) -> str:
    ref_deg = j.turns[0].ref_deg if j.kind == "hinge" and j.turns else 0.0
    ref = f' ref="{_num(np.deg2rad(ref_deg))}"' if ref_deg else ""
    axis = "" if j.kind == "ball" else f' axis="{_nums(j.axis)}"'
    anchor = f' pos="{_nums(j.anchor)}"' if any(j.anchor) else ""
    return f'<joint name="{j.name}" type="{j.kind}"{axis}{ref}{anchor}/>'


def _geom_line(g: Geom) -> str:
    where = f'fromto="{_nums(g.where)}"' if g.shape == "capsule" else f'pos="{_nums(g.where)}"'
    return (f'<geom name="{g.name}" type="{g.shape}" {where} size="{_nums(g.size)}" '
            f'rgba="{_nums(g.rgba)}"/>')


def site_name(label: str) -> str:
    """The site of a skeleton joint point (``label`` as in ``Body.sites``, e.g. "elbow_l")."""
    return f"{ROOT}_{label}"


def _body_lines(bodies: tuple[Body, ...], parent: str | None, indent: int) -> list[str]:
    pad = " " * indent
    lines = []
    for b in (b for b in bodies if b.parent == parent):
        lines.append(f'{pad}<body name="{b.name}" pos="{_nums(b.pos)}" gravcomp="1">')
        lines += [pad + "  " + _joint_line(j) for j in b.joints]
        lines += [f'{pad}  <site name="{site_name(label)}" pos="{_nums(p)}" size="0.01"/>'
                  for label, p in b.sites]
        lines += [pad + "  " + _geom_line(g) for g in b.geoms]
        lines += _body_lines(bodies, b.name, indent + 2)
        lines.append(f"{pad}</body>")
    return lines


def human_mjcf(bodies: tuple[Body, ...] | None = None) -> str:
    """A standalone MJCF document holding the articulated human (``body_tree()`` by default)
    in an empty world, facing +x at the origin. Its geoms collide with nothing; the compiler
    bounds mass and inertia so that bodies without geoms (the root) may move, and every body
    is gravity-compensated, so that dynamics (MJX physics stepping a scene it is attached to)
    leave a human at rest where it is."""
    bodies = body_tree() if bodies is None else bodies
    lines = [f'<mujoco model="{MODEL_NAME}">',
             '  <compiler angle="radian" autolimits="true" boundmass="0.001" boundinertia="1e-6"/>',
             "  <default>",
             '    <geom contype="0" conaffinity="0"/>',
             "  </default>",
             "  <worldbody>"]
    lines += _body_lines(bodies, None, 4)
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


def human_model(bodies: tuple[Body, ...] | None = None) -> mujoco.MjModel:
    """The standalone articulated human compiled by plain MuJoCo."""
    return mujoco.MjModel.from_xml_string(human_mjcf(bodies))


ATTACH_PREFIX = "articulated_"


def with_articulated_human(scene: mujoco.MjSpec, keep_rigid: bool = False,
                           prefix: str = ATTACH_PREFIX, bodies: tuple[Body, ...] | None = None
                           ) -> mujoco.MjSpec:
    """``scene`` (an MjSpec of a scene, e.g. ``MjSpec.from_file`` of a committed scene file; it
    is changed in place, the file is not) with the articulated human attached where the
    scene's rigid ``human`` body stands, every name of it prefixed by ``prefix`` (non-empty:
    MuJoCo may not save a spec attached without one). The rigid figure is deleted unless
    ``keep_rigid``. ``human_posing.HumanPoser(model, prefix)`` poses the compiled result."""
    if not prefix:
        raise HumanBodyError("with_articulated_human: the prefix must not be empty")
    rigid = scene.body(ROOT)
    if rigid is None:
        raise HumanBodyError(f"scene has no body named {ROOT!r} to put the articulated human at")
    frame = scene.worldbody.add_frame(pos=np.array(rigid.pos), quat=np.array(rigid.quat))
    if not keep_rigid:
        scene.delete(rigid)
    child = mujoco.MjSpec.from_string(human_mjcf(bodies))
    frame.attach_body(child.body(ROOT), prefix, "")
    return scene


def attach_beside_rigid(scene: mujoco.MjSpec) -> mujoco.MjSpec:
    """``with_articulated_human`` as every env scene carries it (``EnvConfig.human =
    "articulated"``): the rigid figure kept, since it is what the agent collides with (planar
    footprints and MJX contacts stay those of the rigid human); the env hides it from the
    cameras (``sim.posing.ArticulatedPoser``)."""
    return with_articulated_human(scene, keep_rigid=True)


def scene_edit(human: str):
    """The spec edit ``scenes.load_scenes(..., edit=)`` loads an env's scenes with for an
    ``EnvConfig.human`` value: None for "rigid" (the files as they are), else
    ``attach_beside_rigid``."""
    if human not in HUMANS:
        raise HumanBodyError(f"unknown human {human!r}; expected one of {HUMANS}")
    return None if human == "rigid" else attach_beside_rigid


def carries_articulated_human(mj_model: mujoco.MjModel, prefix: str = ATTACH_PREFIX) -> bool:
    """True when a compiled scene carries the articulated human attached with ``prefix``."""
    return mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, prefix + ROOT) >= 0


def attached_geoms(mj_model: mujoco.MjModel, prefix: str = ATTACH_PREFIX) -> np.ndarray:
    """int64[N]: the geom ids of the articulated human attached with ``prefix`` (none in a
    scene that does not carry it): what loading added to the scene file's geoms."""
    root = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, prefix + ROOT)
    if root < 0:
        return np.zeros(0, np.int64)
    return geoms_below(mj_model, root)
