"""A kinematic humanoid driven by the 95 Unity muscles: forward kinematics and arm inverse kinematics.

Frame: the human's own frame (docs/interfaces.md): origin on the floor under the pelvis, x
forward, y to the human's left, z up, metres. Side index 0 is the left side (lateral
direction +y, ``s = +1``), 1 the right side (``s = -1``).

The joint conventions are a reconstruction, not Unity's retargeting code (which applies
per-avatar pre/post rotations): signs follow Unity's muscle names (first word negative), and
the muscle-space zero pose is placed so that Unity's T-pose values (Arm Down-Up 0.4, Arm
Front-Back 0.3, Forearm Stretch 1, Upper Leg Front-Back 0.6, Lower Leg Stretch 1) mean arms
horizontal to the side and legs straight: the upper arm hangs 40 deg below horizontal and
30 deg in front of the coronal plane, the elbow is bent 80 deg, the thigh flexed 30 deg. The
real sample agrees: it stands at Upper Leg Front-Back 0.59 and Lower Leg Stretch 0.93 with
arms hanging, turns its head left toward a target on its left, and its stroke frame points
24.6 deg from the target (tests/test_gestures_io.py).

Upper arm direction in the chest frame, with elevation ``a = ArmDownUp_deg - 40`` and forward
angle ``b = 30 - ArmFrontBack_deg`` (from lateral towards forward):
``u = (sin b cos a, s cos b cos a, sin a)``. The elbow flexes by ``80 - ForearmStretch_deg``
towards ``n = cos(tw) e_b + sin(tw) e_a`` (``tw`` = Arm Twist, ``e_b``/``e_a`` the unit
derivatives of ``u`` along ``b``/``a``). Forearm Twist 0 turns the palm medially (thumb up),
+1 supinates by 90 deg, -1 pronates; Hand Down-Up +1 extends the wrist (fingers away from
the palm); Hand In-Out deviates it sideways, the left hand as the mirror image of the right.
Every muscle follows that symmetry, so a pose and its ``muscles.mirror`` are mirror images
(y -> -y) with the sides swapped.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from gesjax.gestures import muscles as M

# Body dimensions (metres), a 1.75 m adult.
PELVIS_HEIGHT = 0.95
SPINE_LENGTH = 0.12
CHEST_LENGTH = 0.14
NECK_BASE = 0.22            # upper chest joint -> neck base
SHOULDER_OFFSET = (0.0, 0.18, 0.19)   # upper chest joint -> shoulder (y times side sign)
NECK_LENGTH = 0.10
EYE_OFFSET = (0.09, 0.0, 0.07)
HEAD_TOP = 0.20
UPPER_ARM = 0.29
FOREARM = 0.26
HAND = 0.19                 # wrist -> fingertip
HIP_OFFSET = (0.0, 0.09, -0.05)
THIGH = 0.44
SHANK = 0.43
FOOT = 0.16
TOE_DROP = 0.15             # the toe sits this fraction of FOOT below the ankle's level

ARM_ELEVATION_ZERO = -40.0   # deg: zero-pose elevation of the upper arm
ARM_FORWARD_ZERO = 30.0      # deg: zero-pose angle in front of the coronal plane
ELBOW_FLEX_ZERO = 80.0       # deg: elbow flexion at Forearm Stretch 0
THIGH_FLEX_ZERO = 30.0
THIGH_ABDUCTION_ZERO = -8.0
KNEE_FLEX_ZERO = 80.0
SHOULDER_SHIFT = 0.12        # m: the shoulder moves this times the sine of Shoulder Front-Back / Down-Up
INDEX_CURL_SHORTENING = 0.6  # fraction of HAND the index tip retracts when fully curled

SIDE_SIGNS = (1.0, -1.0)     # left, right
SIDES = ("left", "right")


def _deg(pose, index):
    return M.value_to_degrees(pose[..., index], index, xp=jnp)


def _rx(t):
    c, s = jnp.cos(t), jnp.sin(t)
    o, z = jnp.ones_like(t), jnp.zeros_like(t)
    return jnp.stack([jnp.stack([o, z, z]), jnp.stack([z, c, -s]), jnp.stack([z, s, c])])


def _ry(t):
    c, s = jnp.cos(t), jnp.sin(t)
    o, z = jnp.ones_like(t), jnp.zeros_like(t)
    return jnp.stack([jnp.stack([c, z, s]), jnp.stack([z, o, z]), jnp.stack([-s, z, c])])


def _rz(t):
    c, s = jnp.cos(t), jnp.sin(t)
    o, z = jnp.ones_like(t), jnp.zeros_like(t)
    return jnp.stack([jnp.stack([c, -s, z]), jnp.stack([s, c, z]), jnp.stack([z, z, o])])


def _segment_rotation(yaw_deg, pitch_deg, roll_deg):
    r = jnp.deg2rad
    return _rz(r(yaw_deg)) @ _ry(r(pitch_deg)) @ _rx(r(roll_deg))


def torso_rotation(pose, block):
    """Local rotation of a spine/chest/upper-chest block (Front-Back, Left-Right, Twist)."""
    fb, lr, tw = (_deg(pose, block + k) for k in range(3))
    return _segment_rotation(-tw, -fb, lr)


def head_rotation(pose, block):
    """Local rotation of the neck or head block (Nod Down-Up, Tilt Left-Right, Turn Left-Right)."""
    nod, tilt, turn = (_deg(pose, block + k) for k in range(3))
    return _segment_rotation(-turn, -nod, tilt)


def _unit(v, eps=1e-8):
    return v / jnp.sqrt(jnp.sum(v * v, axis=-1, keepdims=True) + eps)


def upper_arm_basis(a_deg, b_deg, s):
    """Upper-arm direction u and its tangent unit vectors e_b, e_a (chest frame)."""
    a, b = jnp.deg2rad(a_deg), jnp.deg2rad(b_deg)
    ca, sa, cb, sb = jnp.cos(a), jnp.sin(a), jnp.cos(b), jnp.sin(b)
    u = jnp.stack([sb * ca, s * cb * ca, sa])
    e_b = jnp.stack([cb, -s * sb, jnp.zeros_like(sb)])
    e_a = jnp.stack([-sb * sa, -s * cb * sa, ca])
    return u, e_b, e_a


def _forearm_axes(u, n, phi, s):
    """Two unit vectors perpendicular to the forearm: m, towards the inside of the elbow, and
    k, the medial one. The palm faces k at Forearm Twist 0 (thumb up, as the sample's hanging
    arms: palms to the thighs), m at +90 (supinated, "Out") and -m at -90 (pronated, "In")."""
    m = -jnp.sin(phi) * u + jnp.cos(phi) * n
    f = jnp.cos(phi) * u + jnp.sin(phi) * n
    return m, s * jnp.cross(f, m)


class ArmFrame(NamedTuple):
    """Unit directions of one arm, in the chest frame."""
    upper: jnp.ndarray     # shoulder -> elbow
    fore: jnp.ndarray      # elbow -> wrist
    hand: jnp.ndarray      # wrist -> fingertip
    palm: jnp.ndarray      # palm normal


def arm_frame(pose, side: int) -> ArmFrame:
    """Arm directions in the chest (upper-chest) frame from one arm block's muscles."""
    s = SIDE_SIGNS[side]
    base = M.ARM[SIDES[side]]
    du, fb, tw, st, ftw, hdu, hio = (_deg(pose, base + k) for k in
                                     (M.ARM_DU, M.ARM_FB, M.ARM_TWIST, M.FOREARM_STRETCH,
                                      M.FOREARM_TWIST, M.HAND_DU, M.HAND_IO))
    u, e_b, e_a = upper_arm_basis(du + ARM_ELEVATION_ZERO, ARM_FORWARD_ZERO - fb, s)
    twr = jnp.deg2rad(tw)
    n = jnp.cos(twr) * e_b + jnp.sin(twr) * e_a
    phi = jnp.deg2rad(ELBOW_FLEX_ZERO - st)
    f = jnp.cos(phi) * u + jnp.sin(phi) * n
    m, k = _forearm_axes(u, n, phi, s)
    fr = jnp.deg2rad(ftw)
    palm = jnp.cos(fr) * k + jnp.sin(fr) * m
    side_axis = -s * jnp.cross(f, palm)
    hr, ir = jnp.deg2rad(hdu), jnp.deg2rad(hio)
    hand = jnp.cos(hr) * (jnp.cos(ir) * f + jnp.sin(ir) * side_axis) - jnp.sin(hr) * palm
    palm_out = jnp.cos(hr) * palm + jnp.sin(hr) * f
    return ArmFrame(u, f, hand, palm_out)


class Skeleton(NamedTuple):
    """Joint positions (human frame, metres). Paired joints have a leading side axis (left, right)."""
    pelvis: jnp.ndarray
    chest: jnp.ndarray
    upper_chest: jnp.ndarray
    neck: jnp.ndarray
    head: jnp.ndarray
    head_top: jnp.ndarray
    eye: jnp.ndarray
    gaze: jnp.ndarray        # unit vector the face looks along
    shoulder: jnp.ndarray    # [2, 3]
    elbow: jnp.ndarray
    wrist: jnp.ndarray
    fingertip: jnp.ndarray
    index_tip: jnp.ndarray   # shortened when the index finger is curled
    hip: jnp.ndarray
    knee: jnp.ndarray
    ankle: jnp.ndarray
    toe: jnp.ndarray
    chest_rotation: jnp.ndarray   # [3, 3] upper-chest frame -> human frame


def torso_chain(pose):
    """Rotations and joint positions of the spine chain: (R_upper_chest, chest, upper_chest, pelvis)."""
    pelvis = jnp.array([0.0, 0.0, PELVIS_HEIGHT])
    r_sp = torso_rotation(pose, M.SPINE)
    chest = pelvis + r_sp @ jnp.array([0.0, 0.0, SPINE_LENGTH])
    r_ch = r_sp @ torso_rotation(pose, M.CHEST)
    upper_chest = chest + r_ch @ jnp.array([0.0, 0.0, CHEST_LENGTH])
    r_uc = r_ch @ torso_rotation(pose, M.UPPER_CHEST)
    return r_uc, chest, upper_chest, pelvis


def shoulder_position(pose, side: int, r_uc, upper_chest):
    """Shoulder joint (human frame); Shoulder Down-Up and Front-Back move it a few centimetres."""
    s = SIDE_SIGNS[side]
    base = M.ARM[SIDES[side]]
    sdu = jnp.deg2rad(_deg(pose, base + M.SHOULDER_DU))
    sfb = jnp.deg2rad(_deg(pose, base + M.SHOULDER_FB))
    x, y, z = SHOULDER_OFFSET
    local = jnp.stack([x - SHOULDER_SHIFT * jnp.sin(sfb), s * y * jnp.cos(sdu),
                       z + SHOULDER_SHIFT * jnp.sin(sdu)])
    return upper_chest + r_uc @ local


def _leg(pose, side: int, pelvis):
    s = SIDE_SIGNS[side]
    base = M.LEG[SIDES[side]]
    flex = jnp.deg2rad(THIGH_FLEX_ZERO - _deg(pose, base + M.UPPER_LEG_FB))
    abd = jnp.deg2rad(_deg(pose, base + M.UPPER_LEG_IO) + THIGH_ABDUCTION_ZERO)
    knee_flex = jnp.deg2rad(KNEE_FLEX_ZERO - _deg(pose, base + M.LOWER_LEG_STRETCH))
    foot_up = jnp.deg2rad(_deg(pose, base + M.FOOT_UD))
    hip = pelvis + jnp.array([HIP_OFFSET[0], s * HIP_OFFSET[1], HIP_OFFSET[2]])
    ca = jnp.cos(abd)
    thigh = jnp.stack([jnp.sin(flex) * ca, s * jnp.sin(abd), -jnp.cos(flex) * ca])
    sh = flex - knee_flex
    shank = jnp.stack([jnp.sin(sh) * ca, s * jnp.sin(abd), -jnp.cos(sh) * ca])
    knee = hip + THIGH * thigh
    ankle = knee + SHANK * shank
    toe = ankle + FOOT * jnp.stack([jnp.cos(foot_up), 0.0 * foot_up, jnp.sin(foot_up) - TOE_DROP])
    return hip, knee, ankle, toe


def index_curl(pose, side: int):
    """How curled one index finger is, 0 (stretched) to 1 (curled): the mean of its three
    phalanges' Stretched values mapped from [1, -1] to [0, 1]."""
    idx = M.FINGERS[SIDES[side]] + 4
    stretched = pose[..., idx] + pose[..., idx + 2] + pose[..., idx + 3]
    return jnp.clip(0.5 - 0.5 * stretched / 3.0, 0.0, 1.0)


def forward_kinematics(pose) -> Skeleton:
    """Joint positions of one pose float[95] (vmap it over frames)."""
    pose = jnp.asarray(pose, jnp.float32)
    r_uc, chest, upper_chest, pelvis = torso_chain(pose)
    neck = upper_chest + r_uc @ jnp.array([0.0, 0.0, NECK_BASE])
    r_neck = r_uc @ head_rotation(pose, M.NECK)
    head = neck + r_neck @ jnp.array([0.0, 0.0, NECK_LENGTH])
    r_head = r_neck @ head_rotation(pose, M.HEAD)
    eye = head + r_head @ jnp.array(EYE_OFFSET)
    head_top = head + r_head @ jnp.array([0.0, 0.0, HEAD_TOP])
    arms = []
    for side in (0, 1):
        fr = arm_frame(pose, side)
        sh = shoulder_position(pose, side, r_uc, upper_chest)
        el = sh + UPPER_ARM * (r_uc @ fr.upper)
        wr = el + FOREARM * (r_uc @ fr.fore)
        tip = wr + HAND * (r_uc @ fr.hand)
        index_length = HAND * (1.0 - INDEX_CURL_SHORTENING * index_curl(pose, side))
        index_tip = wr + index_length * (r_uc @ fr.hand)
        arms.append((sh, el, wr, tip, index_tip))
    legs = [_leg(pose, side, pelvis) for side in (0, 1)]
    pair = lambda parts, i: jnp.stack([parts[0][i], parts[1][i]])
    return Skeleton(pelvis, chest, upper_chest, neck, head, head_top, eye, r_head[:, 0],
                    pair(arms, 0), pair(arms, 1), pair(arms, 2), pair(arms, 3), pair(arms, 4),
                    pair(legs, 0), pair(legs, 1), pair(legs, 2), pair(legs, 3), r_uc)


def pointing_direction(pose, side: int):
    """Unit vector from the shoulder to the fingertip of one arm, in the human frame."""
    sk = forward_kinematics(pose)
    return _unit(sk.fingertip[side] - sk.shoulder[side])


FINGER_FLEX_ZERO = (40.0, 45.0, 45.0)   # deg per phalanx (1, 2, 3) at "Stretched" 0
THUMB_ANGLE = 50.0                       # deg between the thumb's base and the hand axis


def finger_directions(pose, side: int):
    """Unit directions float[5, 3] (thumb, index, middle, ring, little; human frame) from the
    knuckle to the fingertip: each finger curls from the hand axis toward the palm by the sum
    of its phalanges' flexions (``FINGER_FLEX_ZERO - Stretched_deg``, straight at +1) and
    spreads about the palm normal; the thumb starts THUMB_ANGLE off the hand axis."""
    s = SIDE_SIGNS[side]
    fr = arm_frame(pose, side)
    r_uc = torso_chain(pose)[0]
    h, p = fr.hand, _unit(fr.palm - jnp.dot(fr.palm, fr.hand) * fr.hand)
    thumb_side = -s * jnp.cross(h, p)
    base = M.FINGERS[SIDES[side]]
    out = []
    for j in range(5):
        idx = base + 4 * j
        flex = sum(FINGER_FLEX_ZERO[k] - _deg(pose, idx + (0, 2, 3)[k]) for k in range(3))
        spread = jnp.deg2rad(_deg(pose, idx + 1) + (THUMB_ANGLE if j == 0 else 0.0))
        axis = jnp.cos(spread) * h + jnp.sin(spread) * thumb_side * (1.0 if j == 0 else (2 - j) / 2.0)
        axis = _unit(axis)
        t = jnp.deg2rad(flex) * (0.5 if j == 0 else 1.0)
        out.append(r_uc @ _unit(jnp.cos(t) * axis + jnp.sin(t) * p))
    return jnp.stack(out)


def arm_muscles_from_directions(upper, fore, side: int):
    """Inverse of :func:`arm_frame` for the arm itself: chest-frame directions of the upper
    arm and forearm -> degrees of (Arm Down-Up, Arm Front-Back, Arm Twist, Forearm Stretch).
    Flexions under ~3 deg leave the twist loosely determined."""
    s = SIDE_SIGNS[side]
    upper, fore = _unit(upper), _unit(fore)
    a = jnp.rad2deg(jnp.arcsin(jnp.clip(upper[2], -1.0, 1.0)))
    b = jnp.rad2deg(jnp.arctan2(upper[0], s * upper[1]))
    u, e_b, e_a = upper_arm_basis(a, b, s)
    cos_phi = jnp.clip(jnp.dot(u, fore), -1.0, 1.0)
    n = _unit(fore - cos_phi * u)
    tw = jnp.rad2deg(jnp.arctan2(jnp.dot(n, e_a), jnp.dot(n, e_b)))
    phi = jnp.rad2deg(jnp.arccos(cos_phi))
    return a - ARM_ELEVATION_ZERO, ARM_FORWARD_ZERO - b, tw, ELBOW_FLEX_ZERO - phi


def point_arm_directions(direction, side: int, elbow_flex_deg, twist_deg=35.0, iterations: int = 2):
    """IK for pointing: upper-arm and forearm directions (same frame as ``direction``) such
    that the shoulder -> fingertip line (hand straight along the forearm) runs exactly along
    ``direction``, with the elbow bent by ``elbow_flex_deg`` in the plane that Arm Twist
    ``twist_deg`` selects (fixed-point iterations on the bend plane; the line is exact
    whatever the plane)."""
    s = SIDE_SIGNS[side]
    d = _unit(direction)
    phi = jnp.deg2rad(elbow_flex_deg)
    l1, l2 = UPPER_ARM, FOREARM + HAND
    reach = jnp.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * jnp.cos(phi))
    alpha = jnp.arcsin(jnp.clip(l2 * jnp.sin(phi) / reach, -1.0, 1.0))
    beta = phi - alpha
    tw = jnp.deg2rad(twist_deg)
    upper = d
    for _ in range(iterations):
        a = jnp.rad2deg(jnp.arcsin(jnp.clip(upper[2], -1.0, 1.0)))
        b = jnp.rad2deg(jnp.arctan2(upper[0], s * upper[1]))
        _, e_b, e_a = upper_arm_basis(a, b, s)
        n = jnp.cos(tw) * e_b + jnp.sin(tw) * e_a
        w = -_unit(n - jnp.dot(n, d) * d)
        upper = jnp.cos(alpha) * d + jnp.sin(alpha) * w
    fore = jnp.cos(beta) * d - jnp.sin(beta) * w
    return upper, fore
