"""One policy under altered conditions on the same fixed episodes (gestures shuffled across
episodes, the training personas gesturing) in one compiled run, and the paired differences."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.evaluation import EpisodeEvaluator, summarize_metrics
from gesjax.report import STOP_LIMITS
from gesjax.statistics import paired_difference


def shuffle_batch_size(num_episodes: int, requested: int) -> int:
    """A batch size (<= ``requested`` where possible) under which no batch holds a single real
    episode: rolling a batch of one (plus padding copies of it) would show it its own gesture."""
    if num_episodes < 2:
        raise ValueError("shuffling gestures needs at least 2 episodes")
    size = max(2, min(requested, num_episodes))
    while num_episodes % size == 1 and size < num_episodes:
        size += 1
    return size


def average(metrics: dict[str, np.ndarray], room_of_scene) -> dict:
    """``{limit: {"SR", "SPL", "episodes"}}`` averaged over room types (the paper's average)."""
    return summarize_metrics(metrics, room_of_scene)["average"]


def compare(conditions: dict[str, dict[str, np.ndarray]], room_of_scene, reference: str,
            seed: int = 0) -> dict:
    """SR/SPL of each condition and its paired difference (SR@1, SPL@1, SR@inf) from
    ``reference``; all conditions must hold the same episodes in the same order."""
    base = conditions[reference]
    out = {"conditions": {name: average(m, room_of_scene) for name, m in conditions.items()},
           "reference": reference, "difference_from_reference": {}}
    for name, m in conditions.items():
        if name == reference:
            continue
        if len(m["success"]) != len(base["success"]) or not np.array_equal(m["scene"], base["scene"]):
            raise ValueError(f"condition {name!r} was run on other episodes than {reference!r}")
        out["difference_from_reference"][name] = {
            "SR@1": paired_difference(m["success_1"], base["success_1"], seed),
            "SPL@1": paired_difference(m["spl_1"], base["spl_1"], seed),
            "SR@inf": paired_difference(m["success"], base["success"], seed)}
    return out


# ----- every condition in one compiled run -----------------------------------------------------

#: The conditions of ``ConditionRunner``: the split's own personas (the ordinary evaluation),
#: the same with gestures shuffled, and the training personas gesturing.
CONDITIONS = ("unshuffled", "shuffled", "train_personas")


def roll_block(lo: int, hi: int):
    """``transform_obs`` rolling the gestures by one within batch rows [lo, hi) only: each of
    those envs sees the gesture of the env before it (row lo that of row hi - 1), a fixed
    derangement, the same at every step; every other input is left alone."""
    def transform(obs: dict, key=None) -> dict:
        g = obs["gesture"]
        return {**obs, "gesture": g.at[lo:hi].set(jnp.roll(g[lo:hi], 1, axis=0))}
    return transform


class ConditionRunner:
    """An agent on fixed episodes under every condition of ``CONDITIONS`` at once: each batch
    holds a chunk of ``m`` episodes three times (own personas; own personas, gestures rolled
    within the chunk; training personas), so one compiled program serves all three. Every copy
    of an episode samples from that episode's key (``episode_keys``): the conditions are
    paired with common random numbers, and the numbers equal a one-condition evaluation's.

    ``env`` must hold all personas (``persona_split="all"``); persona indices are mapped to
    the split's block (``split_indices``), the training personas drawn uniformly (seeded)."""

    def __init__(self, env, policy, episodes, seed: int = 0, batch_size: int = 256):
        from gesjax.analysis.trajectories import trace_step
        from gesjax.evaluation import episode_keys
        from gesjax.gestures.personas import split_indices

        if env.cfg.personas_from != "all":
            raise ValueError("ConditionRunner needs an env with every persona (persona_split='all'), "
                             f"got persona split {env.cfg.personas_from!r}")
        n = int(np.shape(episodes.scene)[0])
        m = shuffle_batch_size(n, max(2, batch_size // len(CONDITIONS)))
        own = split_indices(env.cfg.split)[np.asarray(episodes.persona)]
        train = split_indices("train")
        train = train[np.random.default_rng(seed).integers(0, len(train), n)]
        rows, cond, real, persona = [], [], [], []
        for start in range(0, n, m):
            idx = np.arange(start, min(start + m, n))
            padded = np.concatenate([idx, np.full(m - len(idx), idx[-1])])
            for c, who in enumerate((own, own, train)):
                rows.append(padded)
                cond.append(np.full(m, c))
                real.append(np.arange(m) < len(idx))
                persona.append(who[padded])
        self.rows, self.cond, self.real = np.concatenate(rows), np.concatenate(cond), np.concatenate(real)
        persona = np.concatenate(persona).astype(np.int32)
        laid = jax.tree.map(lambda x: jnp.asarray(np.asarray(x)[self.rows]), episodes)
        self.episodes = laid._replace(persona=jnp.asarray(persona))
        keys = np.asarray(episode_keys(seed, episodes))[self.rows]
        self.chunk = m
        self.evaluator = EpisodeEvaluator(env, policy, self.episodes, seed=seed, batch_size=len(CONDITIONS) * m,
                                          transform_obs=roll_block(m, 2 * m), trace=trace_step, keys=keys)

    def __call__(self, params) -> dict:
        """``{condition: Trajectories}``, each over the episodes in their given order."""
        from gesjax.analysis.trajectories import Trajectories

        metrics, traces = self.evaluator.evaluate_with_traces(params)
        out = {}
        for c, name in enumerate(CONDITIONS):
            sel = np.flatnonzero((self.cond == c) & self.real)   # ascending episode order
            out[name] = Trajectories(
                episodes=jax.tree.map(lambda x: np.asarray(x)[sel], self.episodes),
                metrics={k: v[sel] for k, v in metrics.items()},
                steps={k: np.swapaxes(v, 0, 1)[sel] for k, v in traces.items()})
        return out


def stop_limits_table(summary_by_name: dict) -> list[list[str]]:
    """Rows name × SR/SPL at each stop limit (percent) for a markdown table."""
    rows = [["condition"] + [f"{m}@{lim}" for lim in STOP_LIMITS for m in ("SR", "SPL")]]
    for name, avg in summary_by_name.items():
        rows.append([name] + [f"{avg[lim][m]:.1f}" for lim in STOP_LIMITS for m in ("SR", "SPL")])
    return rows
