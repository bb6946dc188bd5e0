"""SR/SPL of one policy under altered conditions on the same fixed episodes: gestures shuffled
across episodes, or gestures shown by another split's personas; with paired differences."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from gesjax.evaluation import EpisodeEvaluator, summarize_metrics
from gesjax.report import STOP_LIMITS


def roll_gestures(obs: dict, key=None) -> dict:
    """Every env sees the gesture of the env before it in the batch (env 0 that of the last):
    a fixed derangement, the same at every step, leaving all other inputs alone. Use as an
    evaluator's ``transform_obs``."""
    return {**obs, "gesture": jnp.roll(obs["gesture"], 1, axis=0)}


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


def paired_difference(a, b, seed: int = 0, resamples: int = 2000) -> dict:
    """Mean of ``a - b`` over paired episodes (in percentage points for 0/1 or SPL values)
    with a 95% bootstrap interval."""
    diff = 100.0 * (np.asarray(a, np.float64) - np.asarray(b, np.float64))
    rng = np.random.default_rng(seed)
    means = diff[rng.integers(0, len(diff), (resamples, len(diff)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return {"mean": float(diff.mean()), "ci95": [float(lo), float(hi)], "episodes": int(len(diff))}


def evaluate(env, policy, params, episodes, seed: int = 0, batch_size: int = 256,
             transform_obs=None) -> dict[str, np.ndarray]:
    """Per-episode metrics of ``policy`` on ``episodes`` (``EpisodeEvaluator``)."""
    return EpisodeEvaluator(env, policy, episodes, seed=seed, batch_size=batch_size,
                            transform_obs=transform_obs)(params)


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


def gesture_shuffle(env, policy, params, episodes, seed: int = 0, batch_size: int = 256,
                    unshuffled: dict | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Per-episode metrics unshuffled and with gestures rolled across the episodes of each
    batch (the batch size from ``shuffle_batch_size``; pass ``unshuffled`` metrics computed
    with that batch size and seed to skip rerunning them)."""
    size = shuffle_batch_size(int(np.shape(episodes.scene)[0]), batch_size)
    if unshuffled is None:
        unshuffled = evaluate(env, policy, params, episodes, seed, size)
    shuffled = evaluate(env, policy, params, episodes, seed, size, transform_obs=roll_gestures)
    return {"unshuffled": unshuffled, "shuffled": shuffled}


def with_personas(episodes, num_personas: int, seed: int = 0):
    """The episodes with persona indices drawn afresh, uniformly over ``num_personas``
    (everything else, the gesture noise key included, unchanged)."""
    n = int(np.shape(episodes.persona)[0])
    persona = np.random.default_rng(seed).integers(0, num_personas, n).astype(np.int32)
    return episodes._replace(persona=jnp.asarray(persona))


def persona_envs(cfg, split: str, persona_splits=("train", "test")):
    """``{persona split: env}`` on the scenes of ``split``."""
    from gesjax.analysis.loading import make_env

    return {p: make_env(cfg, split, persona_split=p) for p in persona_splits}


def persona_comparison(envs: dict, policy, params, episodes, seed: int = 0, batch_size: int = 256,
                       known: dict | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Per-episode metrics with each persona split gesturing on the same episodes: ``known``
    metrics as given, the others by running on ``envs[split]``. The episodes' saved persona
    indices are kept for the persona split matching the episodes' own (its metrics are the
    agent's ordinary evaluation); other splits draw indices uniformly."""
    out = dict(known or {})
    for name, env in envs.items():
        own = env.cfg.personas_from == env.cfg.split
        eps = episodes if own else with_personas(episodes, env.num_personas, seed)
        out[name] = evaluate(env, policy, params, eps, seed, batch_size)
    return out


def stop_limits_table(summary_by_name: dict) -> list[list[str]]:
    """Rows name × SR/SPL at each stop limit (percent) for a markdown table."""
    rows = [["condition"] + [f"{m}@{lim}" for lim in STOP_LIMITS for m in ("SR", "SPL")]]
    for name, avg in summary_by_name.items():
        rows.append([name] + [f"{avg[lim][m]:.1f}" for lim in STOP_LIMITS for m in ("SR", "SPL")])
    return rows


