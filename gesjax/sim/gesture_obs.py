"""Gesture observations: from an observation's compact ``gesture_spec`` to the gesture shown.

An observation carries the gesture as its spec (``methods.gesture_spec``); the 100 x 95 array
is made only where a learner needs it. The episode's gesture of each kind an env can show
depends only on the episode (persona, key, target, rejective id), so a learner may make them
once per episode (``episode_inputs``) and pick the one each step shows (``expand_with``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gesjax.gestures import NUM_FRAMES, NUM_MUSCLES, persona_at
from gesjax.sim import flip, methods


class GestureObs:
    """The gestures of an env showing the kind ids ``kinds_shown`` (``methods.kinds_shown``,
    in order), performed by ``personas``, synthesised, or drawn from ``recorded`` (a bank's
    tables, ``methods.load_bank_for``) when given."""

    def __init__(self, kinds_shown: tuple[int, ...], personas, recorded=None):
        self.kinds_shown = tuple(kinds_shown)
        self.kinds = [methods.kind_of(k) for k in self.kinds_shown]
        self.personas = personas
        self.recorded = recorded

    def episode_gestures(self, spec: dict) -> jnp.ndarray:
        """float32[K, 100, 95]: the episode's gesture of each kind this env can show
        (``kinds_shown``, K of them; K = 0 for baseline), as if shown; mirrored when the spec's
        episode is flipped (``spec["mirrored"]``)."""
        if not self.kinds:
            return jnp.zeros((0, NUM_FRAMES, NUM_MUSCLES), jnp.float32)
        persona = persona_at(self.personas, spec["persona"])
        key = jnp.asarray(spec["key"], jnp.uint32)
        made = jnp.stack([k.draw(self.recorded, key, persona, spec) for k in self.kinds])
        made = made.astype(jnp.float32)
        return flip.gesture(made, spec["mirrored"]) if "mirrored" in spec else made

    def shown_choice(self, spec: dict) -> jnp.ndarray:
        """int32: which of the episode's ``episode_gestures`` a spec shows this step (its index
        in ``kinds_shown``), or -1 when it shows none."""
        choice = jnp.int32(-1)
        for i, kind in enumerate(self.kinds_shown):
            choice = jnp.where(spec["kind"] == kind, jnp.int32(i), choice)
        return jnp.where(spec["visible"] > 0, choice, jnp.int32(-1))

    def shown_gesture(self, spec: dict, by_kind: jnp.ndarray) -> jnp.ndarray:
        """float32[100, 95]: what a spec shows this step, given its episode's
        ``episode_gestures``: the one of ``shown_choice``, or zeros."""
        if not self.kinds_shown:
            return jnp.zeros((NUM_FRAMES, NUM_MUSCLES), jnp.float32)
        choice = self.shown_choice(spec)
        picked = by_kind[jnp.maximum(choice, 0)]
        return jnp.where(choice >= 0, picked, 0.0).astype(jnp.float32)

    def gesture(self, spec: dict) -> jnp.ndarray:
        """float32[100, 95]: the gesture a spec stands for (zeros when none is shown)."""
        return self.shown_gesture(spec, self.episode_gestures(spec))

    def episode_inputs(self, obs: dict) -> dict:
        """What ``expand_obs`` needs that stays fixed through an episode, for a batch of
        observations (leading axis M): {"gesture": float32[M, K, 100, 95]}
        (``episode_gestures``), or {} when this env shows no gesture (baseline)."""
        if not self.kinds_shown:
            return {}
        return {"gesture": jax.vmap(self.episode_gestures)(obs["gesture_spec"])}

    def input_choice(self, obs: dict) -> jnp.ndarray:
        """int32[M]: the ``shown_choice`` of each observation, which of its ``episode_inputs``
        rows ``expand_with`` shows (-1: none, zeros); the learner's ``EnvFns.input_choice``."""
        return jax.vmap(self.shown_choice)(obs["gesture_spec"])

    def expand_with(self, obs: dict, inputs: dict) -> dict:
        """``expand_obs(obs)`` from the ``episode_inputs`` of each observation's episode (leading
        axis M; ``inputs`` may come from any observation of the same episode)."""
        spec = obs["gesture_spec"]
        m = jnp.shape(spec["kind"])[0]
        if "gesture" in inputs:
            g = jax.vmap(self.shown_gesture)(spec, inputs["gesture"])
        else:
            g = jnp.zeros((m, NUM_FRAMES, NUM_MUSCLES), jnp.float32)
        return {**obs, "gesture": g}

    def expand_obs(self, obs: dict) -> dict:
        """The obs with ``gesture`` float32[..., 100, 95] filled in (any leading batch axes)."""
        spec = obs["gesture_spec"]
        batch = jnp.shape(spec["kind"])
        flat = {"gesture_spec": jax.tree.map(lambda x: jnp.reshape(x, (-1,) + jnp.shape(x)[len(batch):]),
                                             spec)}
        g = self.expand_with(flat, self.episode_inputs(flat))["gesture"]
        return {**obs, "gesture": g.reshape(batch + (NUM_FRAMES, NUM_MUSCLES))}
