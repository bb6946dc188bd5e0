"""Left-right mirroring of an episode for the learner (``EnvConfig.flip``).

As the original trained (AllenAct's ``allow_flipping``), the world itself is never mirrored:
a flipped episode's observations are, and its turns are swapped, so the agent lives in the
mirror image of its room. Everything it observes is mirrored together: the images (their
columns reversed: the pixel centres are symmetric about the optical axis), the human's pose
in the agent frame (y and the relative heading negated) and the gesture
(``gestures.muscles.mirror``: left and right muscles swapped, midline lateral ones negated).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gesjax.gestures.muscles import mirror
from gesjax.sim.physics import ROTATE_LEFT, ROTATE_RIGHT

#: Folded into an episode's sampling key to draw its flip, so the episode it samples is the
#: same whether or not the env flips.
FLIP_STREAM = 0x464C4950
#: The column axis of one view's images (rgb [R, R, 3], depth [R, R, 1], segmentation [R, R]).
WIDTH_AXIS = 1


def draw(key) -> jnp.ndarray:
    """bool: whether the episode sampled from ``key`` is flipped (probability 1/2)."""
    return jax.random.bernoulli(jax.random.fold_in(key, FLIP_STREAM))


def action(action, flipped) -> jnp.ndarray:
    """The action the world performs for the learner's ``action``: RotateLeft and RotateRight
    swapped where ``flipped``."""
    action = jnp.asarray(action, jnp.int32)
    swapped = jnp.where(action == ROTATE_LEFT, ROTATE_RIGHT,
                        jnp.where(action == ROTATE_RIGHT, ROTATE_LEFT, action))
    return jnp.where(flipped, swapped, action)


def images(views: dict, flipped) -> dict:
    """One view's images (``render``'s dict) with their columns reversed where ``flipped``."""
    return {k: jnp.where(flipped, jnp.flip(v, WIDTH_AXIS), v) for k, v in views.items()}


def human_pose(pose, flipped) -> jnp.ndarray:
    """The human's pose in the agent frame (x, y, cos, sin of its relative heading) as the
    mirrored agent sees it: y and sin negated where ``flipped``."""
    sign = jnp.where(flipped, jnp.array([1.0, -1.0, 1.0, -1.0]), 1.0)
    return (pose * sign).astype(pose.dtype)


def gesture(values, flipped) -> jnp.ndarray:
    """Gestures [..., 100, 95] mirrored where ``flipped``."""
    return jnp.where(flipped, mirror(values, xp=jnp), values)
