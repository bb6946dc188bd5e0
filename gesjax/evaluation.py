"""Run a trained policy on fixed evaluation episodes and collect per-episode metrics.

Shared by ``python -m gesjax.train`` (its final evaluation) and ``python -m gesjax.evaluate``.
Each episode starts from a saved ``Episode`` record (``gesjax.sim.eval_sets``), so every
method and every repeated run meets identical episodes; the policy samples its actions from
a fixed key, so a repeated evaluation of one checkpoint gives identical numbers.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.errors import UserError
from gesjax.experiment import TrainConfig, env_config
from gesjax.report import summarize
from gesjax.gestures.personas import split_indices
from gesjax.scenes import ROOM_TYPES
from gesjax.scenes.loader import read_manifest, select_scenes
from gesjax.sim import GesThorEnv
from gesjax.sim.eval_sets import load_eval_set, path_for
from gesjax.sim.metrics import summary as episode_summary


def per_scene_counts(episodes) -> np.ndarray:
    """int[S'] episodes of each scene of a saved set."""
    return np.unique(np.asarray(episodes.scene), return_counts=True)[1]


def first_per_scene(episodes, k: int):
    """The first ``k`` episodes of every scene of a saved set (order kept), or all of a
    scene's when it holds fewer (the train sample holds 25 a scene, val and test 250)."""
    scene = np.asarray(episodes.scene)
    rank = np.zeros(len(scene), np.int64)
    for s in np.unique(scene):
        idx = np.nonzero(scene == s)[0]
        rank[idx] = np.arange(len(idx))
    keep = rank < k
    if not keep.any():
        raise ValueError(f"no evaluation episodes left with {k} per scene")
    return jax.tree.map(lambda x: jnp.asarray(np.asarray(x)[keep]), episodes)


def episode_keys(seed: int, episodes):
    """uint32[N, 2]: the policy's PRNG key of each episode under ``seed``, derived from the
    episode's own ``gesture_key``, so an episode samples the same actions in any batch, subset
    or split evaluator."""
    root = jax.random.PRNGKey(seed)
    gk = jnp.asarray(episodes.gesture_key, jnp.uint32)
    return jax.vmap(lambda g: jax.random.fold_in(jax.random.fold_in(root, g[0]), g[1]))(gk)


def _episode_batches(episodes, batch_size: int):
    """(count, batch) pairs of any pytree with leading axis N; the last batch is padded by
    repeating its last row."""
    n = int(np.shape(jax.tree.leaves(episodes)[0])[0])
    for start in range(0, n, batch_size):
        idx = np.arange(start, min(start + batch_size, n))
        pad = batch_size - len(idx)
        full = np.concatenate([idx, np.full(pad, idx[-1])]) if pad else idx
        yield len(idx), jax.tree.map(lambda x: jnp.asarray(np.asarray(x)[full]), episodes)


def make_episode_runner(env, policy, max_steps: int, transform_obs=None, trace=None):
    """A jitted ``run(params, episodes[B], keys[B], method) -> (metrics dict of [B] arrays,
    finished [B])`` (``keys``: one PRNG key per episode, so an episode's result does not depend
    on its batch; ``method``: the int32 gesture condition every episode runs under, traced, so
    one compile serves every method of the env's ``batch_methods``).

    Runs every env ``max_steps`` steps from its saved start and keeps the metrics of its
    first finished episode (every episode ends by ``max_steps``). ``transform_obs(obs, key)``
    may alter the expanded observations (e.g. shuffle gestures across the batch; ``key`` is
    the batch's first episode's stream for that step).
    ``trace(step) -> pytree`` (optional) records each step: ``step`` is a dict with ``obs``
    (the compact observation the policy saw), ``state`` (before the action), ``hidden``
    (after it), ``logits``, ``action``, ``reward``, ``info`` and ``active`` (the step belongs
    to the first episode); run then returns ``(metrics, finished, traces [T, B, ...])``."""
    batch_step = jax.vmap(env.step)

    def run(params, episodes, keys, method):
        batch = episodes.scene.shape[0]
        obs, state = jax.vmap(lambda e: env.reset_to(e, method))(episodes)
        # One key stream per episode: an episode's result does not depend on its batch.
        step_keys = jnp.swapaxes(jax.vmap(lambda k: jax.random.split(k, max_steps))(keys), 0, 1)
        hidden = policy.initial_hidden(batch)
        reset = jnp.ones((batch,), bool)
        # info["episode"] is the summary of the episode's stats: its zeros, without tracing a step.
        record = jax.tree.map(jnp.zeros_like, jax.vmap(episode_summary)(state.stats))
        finished = jnp.zeros((batch,), bool)
        # Each episode's gestures are made once, from its first observation; the steps after an
        # env's first episode (which count for nothing) show that episode's too.
        inputs = env.episode_inputs(obs)

        def step(carry, k):
            obs, state, hidden, reset, record, finished = carry
            k_act, k_env, k_obs = jnp.swapaxes(jax.vmap(lambda x: jax.random.split(x, 3))(k), 0, 1)
            net_obs = env.expand_with(obs, inputs)
            if transform_obs is not None:
                net_obs = transform_obs(net_obs, k_obs[0])
            hidden, logits, _ = policy.apply_step(params, hidden, net_obs, reset)
            action = jax.vmap(jax.random.categorical)(k_act, logits).astype(jnp.int32)
            obs_next, state_next, reward, terminated, truncated, info = batch_step(
                k_env, state, action)
            traced = None if trace is None else trace(dict(
                obs=obs, state=state, hidden=hidden, logits=logits, action=action, reward=reward,
                info=info, active=~finished))
            done = (terminated | truncated) & ~finished
            record = jax.tree.map(lambda r, v: jnp.where(done, v, r), record, info["episode"])
            return (obs_next, state_next, hidden, terminated | truncated, record, finished | done), traced

        carry = (obs, state, hidden, reset, record, finished)
        (_, _, _, _, record, finished), traces = jax.lax.scan(step, carry, step_keys)
        return (record, finished) if trace is None else (record, finished, traces)

    return jax.jit(run)


def check_episode_flags(episodes_per_scene: int, batch_size: int) -> None:
    """One-line command-line errors for an evaluation's --episodes-per-scene and --batch-size
    (``gesjax.evaluate`` and ``gesjax.analysis``), before anything is loaded or compiled."""
    if episodes_per_scene < 1:
        raise UserError("--episodes-per-scene must be >= 1")
    if batch_size < 1:
        raise UserError(f"--batch-size must be >= 1 (episodes run side by side), got {batch_size}")


class EpisodeEvaluator:
    """Evaluates parameters on fixed ``episodes``; compiles once, however often it is called.

    Calling it (``evaluator(params, method=None)``; ``method`` a name among the env's methods,
    default its config's) returns per-episode metrics (numpy, [N]): those of
    ``gesjax.sim.metrics.summary`` plus ``scene`` (index into the env's scenes).
    Episode i samples from ``keys[i]`` (default: ``episode_keys(seed, episodes)``), so the
    numbers are deterministic and do not depend on the batch size (None: every episode in one
    batch, one device call)."""

    def __init__(self, env, policy, episodes, seed: int = 0, batch_size: int | None = 256,
                 transform_obs=None, trace=None, keys=None):
        self.episodes, self.seed = episodes, seed
        n = int(np.shape(episodes.scene)[0])
        self.keys = np.asarray(episode_keys(seed, episodes) if keys is None else keys)
        if self.keys.shape[0] != n:
            raise ValueError(f"keys has {self.keys.shape[0]} rows for {n} episodes")
        batch_size = n if batch_size is None else batch_size
        if batch_size < 1 or n < 1:
            raise ValueError(f"an evaluation needs batch_size >= 1 and episodes, got {batch_size} and {n}")
        self.batch_size = min(batch_size, n)  # no idle padding
        self.traced = trace is not None
        self.env = env
        self.run = make_episode_runner(env, policy, env.cfg.max_steps, transform_obs, trace)

    def __call__(self, params, method=None) -> dict[str, np.ndarray]:
        return self.evaluate_with_traces(params, method)[0]

    def compile(self, params, method=None) -> float:
        """Compile the episode runner for ``params``' shapes ahead of the first call (which then
        reuses it); returns the seconds it took."""
        _, (batch, keys) = next(_episode_batches((self.episodes, self.keys), self.batch_size))
        start = time.perf_counter()
        self.run.lower(params, batch, keys, self.env.method_of(method)).compile()
        return time.perf_counter() - start

    def evaluate_with_traces(self, params, method=None) -> tuple[dict[str, np.ndarray], Any]:
        """(the metrics of ``__call__``, the ``trace`` records as numpy [T, N, ...]; None
        when the evaluator has no ``trace``)."""
        out: dict[str, list[Any]] = {}
        traces = []
        method_id = self.env.method_of(method)
        batches = _episode_batches((self.episodes, self.keys), self.batch_size)
        for count, (batch, keys) in batches:
            result = jax.device_get(self.run(params, batch, keys, method_id))
            record, finished = result[:2]
            if not np.all(finished):
                raise RuntimeError("an evaluation episode did not end within max_steps")
            for name, values in record.items():
                out.setdefault(name, []).append(np.asarray(values)[:count])
            out.setdefault("scene", []).append(np.asarray(batch.scene)[:count])
            if self.traced:
                traces.append(jax.tree.map(lambda x: np.asarray(x)[:, :count], result[2]))
        metrics = {k: np.concatenate(v) for k, v in out.items()}
        if not self.traced:
            return metrics, None
        return metrics, jax.tree.map(lambda *x: np.concatenate(x, axis=1), *traces)


def stop_limit_arrays(metrics: dict[str, np.ndarray], limits=(1, 2, 3)) -> tuple[np.ndarray, np.ndarray]:
    """``success`` and ``spl`` as [N, 4] arrays for the first 1, 2, 3 and unlimited stops."""
    success = np.stack([metrics[f"success_{k}"] for k in limits] + [metrics["success"]], axis=1)
    spl = np.stack([metrics[f"spl_{k}"] for k in limits] + [metrics["spl"]], axis=1)
    return success, spl


def split_evaluator(cfg: TrainConfig, policy, split: str, episodes_per_scene: int, seed: int = 0,
                    batch_size: int | None = 256, methods=None) -> "OneSplitEvaluator":
    """``evaluate(params, method=None) -> summary`` (``gesjax.report.summarize``) on the first
    ``episodes_per_scene`` saved episodes of every scene of the run's room type in ``split``.
    The env and the compiled episode runner are built once, however often it is called."""
    return OneSplitEvaluator(SplitsEvaluator(cfg, policy, (split,), episodes_per_scene, seed, batch_size,
                                             methods), split)


@dataclasses.dataclass(frozen=True)
class OneSplitEvaluator:
    """A ``SplitsEvaluator`` of one split, called for that split's summary."""
    evaluate: "SplitsEvaluator"
    split: str

    def __call__(self, params, method=None) -> dict:
        return self.evaluate(params, method)[self.split]

    def compile(self, params, method=None) -> float:
        return self.evaluate.run.compile(params, method)


class SplitsEvaluator:
    """``evaluate(params) -> {split: summary}`` for several splits in one go: one env holds
    the scenes of every split (and all personas, each episode mapped to its split's), so one
    compiled runner serves every split and any parameters of this config (e.g. all seeds of
    a method; with ``methods``, of every one of those methods, each called with its own).
    An episode's numbers are the same as in a one-split evaluator."""

    def __init__(self, cfg: TrainConfig, policy, splits, episodes_per_scene: int, seed: int = 0,
                 batch_size: int | None = 256, methods=None):
        self.splits = tuple(dict.fromkeys(splits))
        manifest = read_manifest()
        names = tuple(e["name"] for split in self.splits
                      for e in select_scenes(manifest, split, cfg.room_type))
        several = tuple(dict.fromkeys(methods)) if methods and len(set(methods)) > 1 else None
        self.env = GesThorEnv(dataclasses.replace(env_config(cfg, split=self.splits[0], batch_methods=several),
                                                  num_envs=1, scene_names=names, persona_split="all"))
        parts, labels = [], []
        saved = {split: load_eval_set(path_for(split), self.env.scenes) for split in self.splits}
        most = max(int(per_scene_counts(e).min()) for e in saved.values())
        if episodes_per_scene > most:
            raise UserError(f"--episodes-per-scene {episodes_per_scene}: the saved sets of "
                            f"{', '.join(self.splits)} hold at most {most} episodes a scene; "
                            f"give at most {most}")
        for split in self.splits:
            episodes = first_per_scene(saved[split], episodes_per_scene)
            parts.append(episodes._replace(persona=jnp.asarray(split_indices(split))[episodes.persona]))
            labels.append(np.full(int(np.shape(episodes.scene)[0]), split))
        self.run = EpisodeEvaluator(self.env, policy, jax.tree.map(lambda *x: jnp.concatenate(x), *parts),
                                    seed=seed, batch_size=batch_size)
        self.label = np.concatenate(labels)
        self.room_of_scene = np.asarray(self.env.scenes.room_type)

    def episode_metrics(self, params, method=None) -> dict[str, dict[str, np.ndarray]]:
        """{split: per-episode metrics (``EpisodeEvaluator``)}; ``scene`` indexes ``self.env``."""
        metrics = self.run(params, method)
        return {split: {k: v[self.label == split] for k, v in metrics.items()} for split in self.splits}

    def summaries(self, metrics_by_split: dict[str, dict[str, np.ndarray]]) -> dict:
        """{split: summary} of ``episode_metrics``' output."""
        return {split: summarize_metrics(m, self.room_of_scene) for split, m in metrics_by_split.items()}

    def __call__(self, params, method=None) -> dict:
        return self.summaries(self.episode_metrics(params, method))


def summarize_metrics(metrics: dict[str, np.ndarray], room_of_scene) -> dict:
    """``gesjax.report.summarize`` of an evaluator's per-episode metrics; ``room_of_scene``
    maps the env's scene indices to room types (``env.scenes.room_type``)."""
    success, spl = stop_limit_arrays(metrics)
    return summarize(np.asarray(room_of_scene)[metrics["scene"]], success, spl, ROOM_TYPES)
