"""Referencing gestures: a persona points at a target, synthesized in pure JAX (jit/vmap-able).

Phases: rest -> preparation (the arm lifts with the elbow bent) -> stroke (it extends toward
the target) -> hold -> retraction, with minimum-jerk profiles and onset jitter. The head turns
toward the target a few frames before the hand; targets behind the human twist the torso.
The hand is chosen by the target's side and the persona's handedness; the hand shape (index
point, open hand, two hands) by the persona's preferences. A persona's pointing error (a bias
plus per-gesture scatter, a few degrees) perturbs the aimed direction.

Cost: a few dozen scalar operations for the stroke pose (closed-form IK), then
``rest + sum_k envelope_k[100] (outer) delta_k[95]`` plus sway and jitter.
"""

from __future__ import annotations

import jax.numpy as jnp

from gesjax.gestures import hand_shapes, noise
from gesjax.gestures import muscles as M
from gesjax.gestures import skeleton as S
from gesjax.gestures.calibration import persona_rest_pose, tracked_mask
from gesjax.gestures.motion import bump, compose, envelope
from gesjax.gestures.personas import Persona

INDEX_POINT, OPEN_HAND, TWO_HANDS = 0, 1, 2
TWO_HANDS_MAX_BEARING_DEG = 30.0   # two-handed pointing only for targets roughly in front
BEHIND_START_DEG = 80.0            # the torso twists for targets beyond this bearing
TORSO_TWIST_GAIN = 0.7
EYE_HEIGHT = 1.6
RISE_FRAMES, FALL_FRAMES = 20.0, 22.0   # the sample: ~20 frames up, ~22 down
PREPARATION_BEND = 0.35            # extra Forearm Stretch bend mid-rise (preparation)
INDEX_FOREARM_TWIST, OPEN_HAND_FOREARM_TWIST = -50.0, 45.0   # degrees: pronated / supinated
ARM_TWIST_DEG = 35.0               # selects the elbow's bend plane while pointing


def _rotate_direction(d, az_deg, el_deg):
    """Turn a direction by az_deg about z and tilt it by el_deg (the pointing error)."""
    az, el = jnp.deg2rad(az_deg), jnp.deg2rad(el_deg)
    horiz = jnp.sqrt(d[0] ** 2 + d[1] ** 2) + 1e-9
    yaw = jnp.arctan2(d[1], d[0]) + az
    pitch = jnp.arctan2(d[2], horiz) + el
    return jnp.stack([jnp.cos(pitch) * jnp.cos(yaw), jnp.cos(pitch) * jnp.sin(yaw), jnp.sin(pitch)])


def _torso_block(rest, twist_deg, head_yaw_deg, head_pitch_deg):
    """Absolute torso/head muscles (21) with the torso twisted and the head turned (degrees,
    counter-clockwise / up positive); spine takes 2/3 of the twist, chest 1/3."""
    v = lambda deg, i: M.degrees_to_value(deg, i, xp=jnp)
    out = rest[:21]
    spine_tw = v(-twist_deg * 2.0 / 3.0, M.SPINE + M.TWIST)
    chest_tw = v(-twist_deg / 3.0, M.CHEST + M.TWIST)
    neck_turn = v(-0.5 * head_yaw_deg, M.NECK + M.TURN)
    head_turn = v(-0.5 * head_yaw_deg, M.HEAD + M.TURN)
    neck_nod = v(0.4 * head_pitch_deg, M.NECK + M.NOD)
    head_nod = v(0.6 * head_pitch_deg, M.HEAD + M.NOD)
    rel = lambda i: rest[i]
    return (out.at[M.SPINE + M.TWIST].set(rel(M.SPINE + M.TWIST) + spine_tw)
            .at[M.CHEST + M.TWIST].set(rel(M.CHEST + M.TWIST) + chest_tw)
            .at[M.NECK + M.TURN].set(rel(M.NECK + M.TURN) + neck_turn)
            .at[M.HEAD + M.TURN].set(rel(M.HEAD + M.TURN) + head_turn)
            .at[M.NECK + M.NOD].set(rel(M.NECK + M.NOD) + neck_nod)
            .at[M.HEAD + M.NOD].set(rel(M.HEAD + M.NOD) + head_nod))


def _pointing_arm(direction_chest, side, flex_deg, twist_deg, open_hand):
    """Arm block (9 muscles) pointing along a chest-frame direction, hand straight along the
    forearm: pronated (palm down and in) for the index point, supinated for the open hand."""
    upper, fore = S.point_arm_directions(direction_chest, side, flex_deg, twist_deg)
    du, fb, tw, st = S.arm_muscles_from_directions(upper, fore, side)
    ftw = jnp.where(open_hand, OPEN_HAND_FOREARM_TWIST, INDEX_FOREARM_TWIST)
    base = M.ARM[S.SIDES[side]]
    deg = [0.0 * du, 0.0 * du, du, fb, tw, st, ftw + 0.0 * du, 0.0 * du, 0.0 * du]
    return jnp.stack([M.degrees_to_value(d, base + k, xp=jnp) for k, d in enumerate(deg)])


def reference(key, persona: Persona, target_in_human_frame) -> jnp.ndarray:
    """float32[100, 95]: one referencing (pointing) gesture toward ``target_in_human_frame``
    (float[3], metres, the human's frame: x forward, y left, z up), in [-1, 1], 3 decimals.
    Deterministic in (key, persona, target); jit- and vmap-able."""
    target = jnp.asarray(target_in_human_frame, jnp.float32)
    seed = noise.seed_from_key(key)
    mask = jnp.asarray(tracked_mask())
    rest = persona_rest_pose(persona.rest_offset)

    bearing = jnp.rad2deg(jnp.arctan2(target[1], target[0]))
    behind = jnp.clip(jnp.abs(bearing) - BEHIND_START_DEG, 0.0, 90.0)
    twist = jnp.sign(bearing) * TORSO_TWIST_GAIN * behind

    # Which hand(s) and which shape.
    limit = persona.cross_limit_deg + 10.0 * (noise.uniform(seed, (), "cross_limit") - 0.5)
    use_left = jnp.where(persona.handedness > 0, bearing > limit, bearing > -limit)
    shape = noise.categorical(seed, persona.shape_pref, "hand_shape")
    two = (shape == TWO_HANDS) & (jnp.abs(bearing) < TWO_HANDS_MAX_BEARING_DEG)
    open_hand = (shape == OPEN_HAND) | (shape == TWO_HANDS)     # two hands present, palms up
    active = jnp.stack([use_left | two, (~use_left) | two]).astype(jnp.float32)

    # Stroke pose: torso twist and head first, then each arm aimed from its shoulder.
    horiz = jnp.sqrt(target[0] ** 2 + target[1] ** 2)
    head_pitch = jnp.rad2deg(jnp.arctan2(target[2] - EYE_HEIGHT, horiz))
    head_yaw = jnp.clip(persona.head_follow * (bearing - twist), -75.0, 75.0)
    torso = _torso_block(rest, twist, head_yaw, persona.head_follow * head_pitch)
    twisted = jnp.concatenate([torso, rest[21:]])
    r_uc, _, upper_chest, _ = S.torso_chain(twisted)
    error = persona.bias_deg + persona.accuracy_deg * noise.normal(seed, (2,), "aim_error")
    flex = jnp.clip(persona.elbow_flex_deg * (2.0 - persona.amplitude), 5.0, 60.0)
    arms, fingers = [], []
    shape_noise = 0.05 * noise.normal(seed, (2, 20), "shape_noise")
    for side in (0, 1):
        shoulder = S.shoulder_position(twisted, side, r_uc, upper_chest)
        aim = _rotate_direction(target - shoulder, error[0], error[1])
        arm = _pointing_arm(r_uc.T @ aim, side, flex, ARM_TWIST_DEG, open_hand)
        base = M.ARM[S.SIDES[side]]
        arms.append(active[side] * (arm - rest[base:base + 9]))
        fb = M.FINGERS[S.SIDES[side]]
        shape_pose = jnp.where(open_hand, jnp.asarray(hand_shapes.OPEN_HAND),
                               jnp.asarray(hand_shapes.INDEX_POINT)) + shape_noise[side]
        fingers.append(active[side] * (jnp.clip(shape_pose, -1.0, 1.0) - rest[fb:fb + 20]))
    zeros = lambda n: jnp.zeros((n,), jnp.float32)
    d_arm = jnp.concatenate([zeros(37), arms[0], arms[1], zeros(40)])
    d_fingers = jnp.concatenate([zeros(55), fingers[0], fingers[1]])
    d_torso = jnp.concatenate([torso - rest[:21], zeros(74)])
    stretch = jnp.zeros((2, 9)).at[:, M.FOREARM_STRETCH].set(-PREPARATION_BEND) * active[:, None]
    d_prep = jnp.concatenate([zeros(37), stretch[0], stretch[1], zeros(40)])

    # Timing.
    tempo = persona.tempo
    timing = noise.normal(seed, (4,), "timing")
    rise = RISE_FRAMES / tempo * (1.0 + 0.1 * timing[0])
    fall = FALL_FRAMES / tempo * (1.0 + 0.1 * timing[1])
    hold = persona.hold * (1.0 + 0.15 * timing[2])
    start = persona.onset + 3.0 * timing[3]
    lead = persona.head_lead
    a = envelope(start, rise, hold, fall)
    h = envelope(start - lead, 0.7 * rise, hold + 0.3 * rise + 0.5 * lead, 0.8 * fall)
    f = envelope(start + 0.25 * rise, 0.6 * rise, hold + 0.15 * rise, 0.6 * fall)
    envelopes = jnp.stack([a, bump(a), h, f])                        # [4, 100]
    deltas = jnp.stack([d_arm, d_prep, d_torso, d_fingers])          # [4, 95]
    return compose(seed, rest, envelopes, deltas, persona.sway, persona.jitter, mask)
