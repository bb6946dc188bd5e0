"""The rest pose and the sensor-tracked muscles, calibrated on the real Ges-THOR sample.

``gesture_npz/gesthor_sample.npz`` holds the one real recording (imported with
``python -m gesjax.gestures import-gesthor``). Its first frames, before the volunteer moves,
give the rest pose; the muscles that ever change in it are the ones the Kinect + Leap Motion
recorder tracked (the others -- chest, eyes, jaw, shoulders, toes -- stay constant).
"""

from __future__ import annotations

from functools import lru_cache

import jax.numpy as jnp
import numpy as np

from gesjax import GESTURES_DIR
from gesjax.gestures import muscles as M

SAMPLE_PATH = GESTURES_DIR / "gesthor_sample.npz"
REST_FRAMES = 8          # the sample's volunteer starts moving after frame ~15


@lru_cache(maxsize=1)
def sample_clip() -> np.ndarray:
    """The real recording, float32[100, 95]."""
    with np.load(SAMPLE_PATH, allow_pickle=False) as data:
        return data["clips"][0].astype(np.float32)


@lru_cache(maxsize=1)
def rest_pose() -> np.ndarray:
    """float32[95]: the sample's mean pose over its first REST_FRAMES frames."""
    return sample_clip()[:REST_FRAMES].mean(axis=0).astype(np.float32)


@lru_cache(maxsize=1)
def tracked_mask() -> np.ndarray:
    """float32[95]: 1 for body muscles the body tracker moved in the sample (fingers excluded:
    the hand tracker's values jump when it finds a hand), 0 for the constant ones."""
    clip = sample_clip()
    moved = clip.max(axis=0) - clip.min(axis=0) > 0.0
    moved[M.FINGERS["left"]:] = False
    return moved.astype(np.float32)


def persona_rest_pose(rest_offset) -> jnp.ndarray:
    """float32[95]: a persona's standing rest pose, where its gestures start and end: the
    calibrated rest pose plus its stance offset (``Persona.rest_offset``) on the tracked
    muscles."""
    return jnp.asarray(rest_pose()) + rest_offset * jnp.asarray(tracked_mask())
