"""How an agent answers the rejective gesture: the steps it is shown, the agent's turning with
and without it, and the episode that shows the answer best."""

from __future__ import annotations

import numpy as np

from gesjax.analysis.probe import relative_bearing
from gesjax.sim.methods import REJECTIVE
from gesjax.sim.physics import ROTATE_LEFT, ROTATE_RIGHT


def rejective_steps(traj) -> np.ndarray:
    """bool [N, T]: active steps at which the rejective gesture was shown."""
    s = traj.steps
    return (s["gesture_kind"] == REJECTIVE) & (s["gesture_visible"] > 0) & s["active"]


def away_degrees(traj, target_xy) -> np.ndarray:
    """[N, T] the angle between the heading and the bearing to the target, in degrees (the
    gesture shows above 90°)."""
    return np.abs(np.rad2deg(relative_bearing(traj.steps["xy"], traj.yaw, np.asarray(target_xy)[:, None])))


def answered(traj) -> np.ndarray:
    """[N]: how often the gesture stopped showing on the next step of the same episode (the
    agent turned back to within 90° of the target)."""
    rej, active = rejective_steps(traj), traj.steps["active"]
    return (rej[:, :-1] & ~rej[:, 1:] & active[:, 1:]).sum(axis=1)


def turn_response(traj) -> dict:
    """P(rotate) at steps with and without the rejective gesture, over all active steps."""
    active, rej = traj.steps["active"], rejective_steps(traj)
    rotate = np.isin(traj.steps["action"], (ROTATE_LEFT, ROTATE_RIGHT))
    without = active & ~rej

    def share(mask):
        return float(rotate[mask].mean()) if mask.any() else float("nan")

    return {"p_rotate_with_gesture": share(rej), "p_rotate_without": share(without),
            "steps_with_gesture": int(rej.sum()), "steps_without": int(without.sum()),
            "answered": int(answered(traj).sum())}


def showcase_episode(traj) -> int:
    """The episode where the gesture was answered most often (ties: shown longest)."""
    return int(np.lexsort((-rejective_steps(traj).sum(axis=1), -answered(traj)))[0])
