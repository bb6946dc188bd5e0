"""What the human shows each step, per method, as a ``gesture_spec`` that regenerates it.

- baseline: nothing (the zeros gesture);
- referencing: the episode's pointing gesture at the target, every step;
- intervention: the episode's rejective gesture while the agent heads more than 90° away
  from the target (the angle between its heading and the bearing from the agent to the
  target), else nothing;
- referencing+intervention: rejective while heading away, pointing otherwise.
"""

from __future__ import annotations

import jax.numpy as jnp

from gesjax.sim import human

NO_GESTURE, POINTING, REJECTIVE = 0, 1, 2
BASELINE, REFERENCING, INTERVENTION, REFERENCING_INTERVENTION = 0, 1, 2, 3


def heading_away(agent_xy, agent_yaw, target_xy):
    """True where the angle between the heading and the bearing to the target exceeds 90°
    (the heading vector and the agent→target vector have a negative dot product)."""
    d = target_xy - agent_xy
    return jnp.cos(agent_yaw) * d[0] + jnp.sin(agent_yaw) * d[1] < 0


def gesture_kind(method_id, away):
    """NO_GESTURE, POINTING or REJECTIVE shown this step; ``method_id`` may be a traced int
    (an env whose batch trains several methods keeps each env's method in its state)."""
    method_id = jnp.asarray(method_id, jnp.int32)
    away = jnp.asarray(away, bool)
    when_away = jnp.where(method_id == BASELINE, NO_GESTURE,
                          jnp.where(method_id == REFERENCING, POINTING, REJECTIVE))
    when_facing = jnp.where((method_id == REFERENCING) | (method_id == REFERENCING_INTERVENTION),
                            POINTING, NO_GESTURE)
    return jnp.where(away, when_away, when_facing).astype(jnp.int32)


def kinds_shown(method_ids) -> tuple[int, ...]:
    """The gesture kinds any of these methods (an id or a sequence of ids, static) can ever
    show: which synthesizers must run."""
    ids = (method_ids,) if isinstance(method_ids, int) else tuple(method_ids)
    by_method = {BASELINE: (), REFERENCING: (POINTING,), INTERVENTION: (REJECTIVE,),
                 REFERENCING_INTERVENTION: (POINTING, REJECTIVE)}
    for i in ids:
        if i not in by_method:
            raise ValueError(f"unknown method id {i}")
    return tuple(k for k in (POINTING, REJECTIVE) if any(k in by_method[i] for i in ids))


def gesture_spec(method_id: int, episode, target_pos, agent_xy, agent_yaw) -> dict:
    """The compact record of this step's gesture: ``kind`` int32, ``visible`` float32 (1 when
    a gesture is shown), ``persona`` int32, ``key`` uint32[2], ``target`` float32[3] (the
    target in the human's frame), ``gesture_id`` int32."""
    kind = gesture_kind(method_id, heading_away(agent_xy, agent_yaw, target_pos[:2]))
    return {
        "kind": kind,
        "visible": (kind != NO_GESTURE).astype(jnp.float32),
        "persona": jnp.asarray(episode.persona, jnp.int32),
        "key": jnp.asarray(episode.gesture_key, jnp.uint32),
        "target": human.to_human_frame(target_pos, episode.human_xy,
                                       episode.human_yaw).astype(jnp.float32),
        "gesture_id": jnp.asarray(episode.gesture_id, jnp.int32),
    }
