"""Intervention gestures: 10 distinct rejective gestures, performed with a persona's variation.

Each gesture is a key pose (arm directions solved by the skeleton's IK, a hand shape) plus
an oscillation (which muscles swing, how far, at what period), written for a right-handed
person; a left-handed persona performs the mirror image. The persona scales amplitude and
tempo, shifts the onset, and adds its idle sway and sensor jitter.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.gestures import hand_shapes, noise
from gesjax.gestures import muscles as M
from gesjax.gestures import skeleton as S
from gesjax.gestures.calibration import persona_rest_pose, rest_pose, tracked_mask
from gesjax.gestures.motion import compose, envelope, oscillation
from gesjax.gestures.personas import NUM_INTERVENTIONS, Persona

RISE_FRAMES, FALL_FRAMES = 16.0, 18.0
POSE_GAIN_SHARE = 0.4      # how much of a persona's amplitude scales the key pose


class ArmSpec(NamedTuple):
    """One arm's key pose: chest-frame directions with y measured outward from the body
    (so one spec serves either side), forearm twist (-90 pronated .. +90 supinated), wrist
    extension (degrees) and the finger shape."""
    upper: tuple
    fore: tuple
    forearm_twist_deg: float = 0.0
    hand_up_deg: float = 0.0
    fingers: np.ndarray | None = None


class InterventionSpec(NamedTuple):
    name: str
    right: ArmSpec | None              # the dominant (right) arm, or None
    left: ArmSpec | None               # the other arm, or None
    head: dict                         # muscle index -> delta at the key pose
    swing: dict                        # muscle index -> oscillation amplitude (muscle units)
    period: float                      # frames per oscillation cycle
    hold: float                        # frames the key pose (and the swinging) lasts


def _r(offset):
    return M.ARM["right"] + offset


def _l(offset):
    return M.ARM["left"] + offset


_NECK_TURN, _HEAD_TURN = M.NECK + M.TURN, M.HEAD + M.TURN
_NECK_NOD, _HEAD_NOD, _HEAD_TILT = M.NECK + M.NOD, M.HEAD + M.NOD, M.HEAD + M.TILT

SPECS: tuple[InterventionSpec, ...] = (
    InterventionSpec("head_shake", None, None, {_NECK_NOD: -0.06},
                     {_NECK_TURN: 0.3, _HEAD_TURN: 0.3}, 12.0, 36.0),
    InterventionSpec("palm_out_stop",
                     ArmSpec((0.9, 0.25, 0.05), (0.85, 0.0, 0.5), -70.0, 60.0,
                             hand_shapes.OPEN_HAND),
                     None, {_HEAD_NOD: -0.05}, {_r(M.FOREARM_STRETCH): 0.08}, 20.0, 30.0),
    InterventionSpec("wave_away",
                     ArmSpec((0.3, 0.25, -0.9), (0.9, -0.3, 0.2), -60.0, 10.0,
                             hand_shapes.OPEN_HAND),
                     None, {}, {_r(M.HAND_IO): 0.5, _r(M.ARM_TWIST): 0.25}, 10.0, 30.0),
    InterventionSpec("finger_wag",
                     ArmSpec((0.5, 0.3, -0.8), (0.45, -0.1, 0.88), -30.0, 0.0,
                             hand_shapes.INDEX_POINT),
                     None, {}, {_r(M.FOREARM_TWIST): 0.35, _r(M.HAND_IO): 0.4}, 8.0, 32.0),
    InterventionSpec("crossed_arms",
                     ArmSpec((0.35, 0.25, -0.9), (0.25, -0.95, 0.15), -30.0, 0.0,
                             hand_shapes.FIST),
                     ArmSpec((0.4, 0.25, -0.88), (0.3, -0.95, 0.05), -30.0, 0.0,
                             hand_shapes.FIST),
                     {_HEAD_TILT: 0.12, _NECK_NOD: 0.05}, {_r(M.ARM_FB): 0.03, _l(M.ARM_FB): 0.03},
                     40.0, 45.0),
    InterventionSpec("brushing_away",
                     ArmSpec((0.35, 0.1, -0.93), (0.7, -0.5, -0.5), 0.0, 0.0,
                             hand_shapes.OPEN_HAND),
                     None, {}, {_r(M.ARM_FB): 0.3, _r(M.ARM_TWIST): 0.2}, 14.0, 30.0),
    InterventionSpec("two_hand_push",
                     ArmSpec((0.9, 0.3, -0.25), (0.95, -0.15, 0.3), -65.0, 50.0,
                             hand_shapes.OPEN_HAND),
                     ArmSpec((0.9, 0.3, -0.25), (0.95, -0.15, 0.3), -65.0, 50.0,
                             hand_shapes.OPEN_HAND),
                     {}, {_r(M.FOREARM_STRETCH): 0.25, _l(M.FOREARM_STRETCH): 0.25,
                          _r(M.ARM_DU): 0.05, _l(M.ARM_DU): 0.05}, 18.0, 30.0),
    InterventionSpec("thumb_over_shoulder",
                     ArmSpec((0.6, 0.5, -0.6), (0.4, 0.05, 0.9), 0.0, 30.0,
                             hand_shapes.THUMB_OUT),
                     None, {_NECK_TURN: 0.15}, {_r(M.FOREARM_STRETCH): 0.2, _r(M.ARM_FB): 0.1},
                     12.0, 28.0),
    InterventionSpec("crossing_wave",
                     ArmSpec((0.75, 0.1, -0.65), (0.6, -0.75, 0.25), -70.0, 0.0,
                             hand_shapes.OPEN_HAND),
                     ArmSpec((0.75, 0.1, -0.65), (0.6, -0.75, 0.25), -70.0, 0.0,
                             hand_shapes.OPEN_HAND),
                     {}, {_r(M.ARM_FB): 0.25, _l(M.ARM_FB): 0.25}, 14.0, 34.0),
    InterventionSpec("dismissive_flick",
                     ArmSpec((0.4, 0.2, -0.9), (0.75, -0.1, 0.65), 40.0, 0.0,
                             hand_shapes.OPEN_HAND),
                     None, {_NECK_TURN: 0.2, _HEAD_NOD: 0.1},
                     {_r(M.HAND_DU): 0.5, _r(M.FOREARM_TWIST): 0.3}, 9.0, 22.0),
)
assert len(SPECS) == NUM_INTERVENTIONS
INTERVENTION_NAMES = tuple(spec.name for spec in SPECS)


def _arm_values(spec: ArmSpec, side: int) -> np.ndarray:
    s = S.SIDE_SIGNS[side]
    to_chest = lambda v: jnp.array([v[0], s * v[1], v[2]], jnp.float32)
    upper, fore = to_chest(spec.upper), to_chest(spec.fore)
    du, fb, tw, st = S.arm_muscles_from_directions(upper, fore, side)
    base = M.ARM[S.SIDES[side]]
    deg = [0.0, 0.0, du, fb, tw, st, spec.forearm_twist_deg, spec.hand_up_deg, 0.0]
    return np.array([float(M.degrees_to_value(d, base + k)) for k, d in enumerate(deg)], np.float32)


class InterventionTables(NamedTuple):
    body: np.ndarray      # [10, 95] key-pose deltas from the rest pose (arms, head)
    fingers: np.ndarray   # [10, 95] finger-shape deltas
    swing: np.ndarray     # [10, 95] oscillation amplitudes
    period: np.ndarray    # [10]
    hold: np.ndarray      # [10]


@lru_cache(maxsize=1)
def intervention_tables() -> InterventionTables:
    """The 10 gestures as delta tables (computed once, with the skeleton's IK; safe to call
    while tracing)."""
    with jax.ensure_compile_time_eval():
        return _build_tables()


def _build_tables() -> InterventionTables:
    rest = rest_pose()
    body = np.zeros((NUM_INTERVENTIONS, M.NUM_MUSCLES), np.float32)
    fingers = np.zeros_like(body)
    swing = np.zeros_like(body)
    for g, spec in enumerate(SPECS):
        for side, arm in ((1, spec.right), (0, spec.left)):
            if arm is None:
                continue
            base = M.ARM[S.SIDES[side]]
            body[g, base:base + 9] = _arm_values(arm, side) - rest[base:base + 9]
            body[g, base:base + 2] = 0.0
            if arm.fingers is not None:
                fb = M.FINGERS[S.SIDES[side]]
                fingers[g, fb:fb + 20] = arm.fingers - rest[fb:fb + 20]
        for i, v in spec.head.items():
            body[g, i] = v
        for i, v in spec.swing.items():
            swing[g, i] = v
    return InterventionTables(body, fingers, swing,
                              np.array([s.period for s in SPECS], np.float32),
                              np.array([s.hold for s in SPECS], np.float32))


def intervention(key, persona: Persona, gesture_id) -> jnp.ndarray:
    """float32[100, 95]: intervention gesture ``gesture_id`` (int in [0, 10)) as performed by
    ``persona``, in [-1, 1] with 3 decimals. Deterministic in (key, persona, gesture_id);
    jit- and vmap-able (gesture_id may be traced)."""
    tables = intervention_tables()
    gid = jnp.clip(jnp.asarray(gesture_id, jnp.int32), 0, NUM_INTERVENTIONS - 1)
    seed = noise.seed_from_key(key)
    mask = jnp.asarray(tracked_mask())
    rest = persona_rest_pose(persona.rest_offset)
    right_handed = persona.handedness > 0
    pick = lambda table: jnp.asarray(table)[gid]
    orient = lambda d: jnp.where(right_handed, d, M.mirror(d, xp=jnp))
    gain = persona.amplitude * persona.style_gain[gid]
    body, fingers, swing = (orient(pick(t)) for t in (tables.body, tables.fingers, tables.swing))

    timing = noise.normal(seed, (4,), "timing")
    tempo = persona.tempo
    rise = RISE_FRAMES / tempo * (1.0 + 0.1 * timing[0])
    fall = FALL_FRAMES / tempo * (1.0 + 0.1 * timing[1])
    hold = pick(tables.hold) / tempo * (1.0 + 0.1 * timing[2])
    start = 0.6 * persona.onset + 3.0 * timing[3]
    period = pick(tables.period) / (tempo * persona.style_reps[gid])
    a = envelope(start, rise, hold, fall)
    f = envelope(start + 0.3 * rise, 0.5 * rise, hold + 0.2 * rise, 0.6 * fall)
    w = envelope(start + 0.6 * rise, 0.4 * rise, hold - 0.2 * rise, 0.4 * fall)
    phase = 2.0 * jnp.pi * noise.uniform(seed, (), "phase") * 0.2
    s = oscillation(start + rise, period, phase) * w
    envelopes = jnp.stack([a, f, s])                                  # [3, 100]
    pose_gain = 1.0 + POSE_GAIN_SHARE * (gain - 1.0)   # amplitude mostly shows in the swing
    deltas = jnp.stack([pose_gain * body, fingers, gain * swing])     # [3, 95]
    return compose(seed, rest, envelopes, deltas, persona.sway, persona.jitter, mask)
