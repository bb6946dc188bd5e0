"""gesjax: Ges-THOR-style gesture-guided object navigation, vectorised on MuJoCo MJX.

Stages, each a subpackage that imports only the ones before it:
``scenes`` → ``gestures`` → ``sim`` → ``nn`` → ``ppo``; ``train`` and ``evaluate`` sit on top.
"""

from pathlib import Path

__version__ = "0.1.0"

#: The repository root (where ``scenes_mjcf/`` and ``gesture_npz/`` live).
REPO_ROOT = Path(__file__).resolve().parent.parent
SCENES_DIR = REPO_ROOT / "scenes_mjcf"
GESTURES_DIR = REPO_ROOT / "gesture_npz"


def make(name: str, **overrides):
    """A gymnax-style env, e.g. ``make("kitchen/referencing", resolution=32)``
    (``gesjax.gym_face.make``; imported on call so that ``import gesjax`` stays light)."""
    from gesjax.gym_face import make as make_env

    return make_env(name, **overrides)
