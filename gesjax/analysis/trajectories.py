"""A policy run on fixed episodes with every step recorded: the agent's pose, action, reward,
success, GRU state and the gesture shown; first-person RGB-D frames re-rendered on request.

The run is ``gesjax.evaluation.EpisodeEvaluator`` with a ``trace`` hook, so its per-episode
metrics are exactly those of ``python -m gesjax.evaluate`` for the same seed.
Steps are those of each env's first episode (``active``); later steps are padding.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.evaluation import EpisodeEvaluator
from gesjax.sim.physics import heading_angle


def trace_step(step: dict) -> dict:
    """What is recorded per step (the pose is the one the action was taken from)."""
    spec = step["obs"]["gesture_spec"]
    return {"xy": step["state"].xy, "heading": step["state"].heading, "action": step["action"],
            "reward": step["reward"], "success": step["info"]["success"], "hidden": step["hidden"],
            "active": step["active"], "gesture_kind": spec["kind"], "gesture_visible": spec["visible"]}


@dataclass
class Trajectories:
    """Per-step arrays [N, T, ...] (``steps``), per-episode metrics [N] (``metrics``, as the
    evaluator's) and the episodes (numpy ``Episode``); ``length`` [N] counts active steps."""

    episodes: Any
    metrics: dict[str, np.ndarray]
    steps: dict[str, np.ndarray]

    @property
    def length(self) -> np.ndarray:
        return self.steps["active"].sum(axis=1)

    @property
    def yaw(self) -> np.ndarray:
        """Heading in radians [N, T]."""
        return np.asarray(heading_angle(self.steps["heading"]))

    def episode(self, i: int):
        """The ``Episode`` record of episode ``i`` (scalars)."""
        return jax.tree.map(lambda x: x[i], self.episodes)

    def __len__(self) -> int:
        return int(self.steps["active"].shape[0])


def record_trajectories(env, policy, params, episodes, seed: int = 0, batch_size: int = 256,
                        transform_obs=None) -> Trajectories:
    """Runs ``policy`` on ``episodes`` (an ``Episode`` set) and records every step."""
    evaluator = EpisodeEvaluator(env, policy, episodes, seed=seed, batch_size=batch_size,
                                 transform_obs=transform_obs, trace=trace_step)
    metrics, traces = evaluator.evaluate_with_traces(params)
    steps = {k: np.swapaxes(v, 0, 1) for k, v in traces.items()}   # [T, N] -> [N, T]
    return Trajectories(episodes=jax.tree.map(np.asarray, episodes), metrics=metrics, steps=steps)


_RENDERERS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _renderer(env):
    if env not in _RENDERERS:
        def render(episode, xy, heading):
            states = jax.vmap(lambda p, h: env.start_state(episode)._replace(xy=p, heading=h))(xy, heading)
            obs = jax.vmap(env.observe)(states)
            return obs["rgb"], obs["depth"]
        _RENDERERS[env] = jax.jit(render)
    return _RENDERERS[env]


def render_frames(env, trajectories: Trajectories, i: int) -> tuple[np.ndarray, np.ndarray]:
    """(rgb [L, H, W, 3], depth [L, H, W, 1]): what the agent saw at each of the ``L`` active
    steps of episode ``i`` (the env renders deterministically from the recorded pose)."""
    n = int(trajectories.length[i])
    rgb, depth = _renderer(env)(trajectories.episode(i), jnp.asarray(trajectories.steps["xy"][i]),
                                jnp.asarray(trajectories.steps["heading"][i]))
    return np.asarray(rgb)[:n], np.asarray(depth)[:n]


def target_xy(scenes, episodes) -> np.ndarray:
    """World xy [N, 2] of each episode's target instance."""
    scene, instance = np.asarray(episodes.scene), np.asarray(episodes.instance)
    return np.asarray(scenes.target_pos)[scene, instance, :2]
