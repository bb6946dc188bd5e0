"""The evidence that gesture meaning was learned, each piece a function returning a JSON-able
dict, and its markdown summary:

- ``shuffle_evidence``: SR/SPL with each episode's gesture replaced by another episode's,
  against the unshuffled agent (and a baseline agent when given), with paired differences;
- ``probe_evidence``: linear decoding of the target's bearing from the GRU state (``probe``);
- ``persona_evidence``: SR/SPL with the training personas gesturing vs the test personas;
- ``embedding_evidence``: PCA of the gesture encoder's output over pointed bearings.
"""

from __future__ import annotations

import numpy as np

from gesjax.analysis import conditions, embedding, probe
from gesjax.analysis.trajectories import record_trajectories, target_xy
from gesjax.report import to_markdown


def check_same_task(run, other, what: str = "baseline") -> None:
    """Refuses a comparison run of another room type or split (its episodes would differ)."""
    if run.cfg.room_type != other.cfg.room_type:
        raise ValueError(f"the {what} run is on room type {other.cfg.room_type!r}, the agent on "
                         f"{run.cfg.room_type!r}: they must meet the same episodes")
    if run.env.cfg.split != other.env.cfg.split:
        raise ValueError(f"the {what} env is on split {other.env.cfg.split!r}, the agent's on {run.env.cfg.split!r}")


def trajectories_of(run, episodes, seed: int, batch_size: int):
    return record_trajectories(run.env, run.policy, run.params, episodes, seed=seed, batch_size=batch_size)


def shuffle_evidence(run, episodes, baseline=None, seed: int = 0, batch_size: int = 256,
                     unshuffled=None, baseline_metrics=None) -> dict:
    """Shuffled vs unshuffled gestures (and the baseline agent) on the same episodes. Pass
    per-episode metrics already computed with ``conditions.shuffle_batch_size`` to reuse them."""
    size = conditions.shuffle_batch_size(int(np.shape(episodes.scene)[0]), batch_size)
    runs = conditions.gesture_shuffle(run.env, run.policy, run.params, episodes, seed, size, unshuffled)
    if baseline is not None:
        check_same_task(run, baseline)
        runs["baseline"] = (baseline_metrics if baseline_metrics is not None else
                            conditions.evaluate(baseline.env, baseline.policy, baseline.params, episodes, seed, size))
    out = conditions.compare(runs, run.env.scenes.room_type, reference="unshuffled", seed=seed)
    out["batch_size"] = size
    return out


def probe_evidence(trajectories: dict, scenes, ks=(1, 3, 5), seed: int = 0) -> dict:
    """``{agent: hidden_state_probe}`` for ``{agent: Trajectories}`` on ``scenes``."""
    return {label: probe.hidden_state_probe(traj, target_xy(scenes, traj.episodes), ks, seed=seed)
            for label, traj in trajectories.items()}


def persona_evidence(run, episodes, seed: int = 0, batch_size: int = 256, known=None) -> dict:
    """The agent with train personas vs test personas gesturing, on the run env's scenes."""
    known = dict(known or {})
    wanted = [p for p in ("train", "test") if p not in known]
    envs = conditions.persona_envs(run.cfg, run.env.cfg.split, wanted)
    runs = conditions.persona_comparison(envs, run.policy, run.params, episodes, seed, batch_size, known)
    runs = {p: runs[p] for p in ("train", "test")}
    out = conditions.compare(runs, run.env.scenes.room_type, reference="test", seed=seed)
    out["batch_size"] = batch_size
    out["note"] = ("persona indices: the episodes' saved ones for the persona split matching the "
                   "episodes' split, drawn uniformly (seeded) for the others")
    return out


def embedding_evidence(agents: dict, persona_split: str = "test", seed: int = 0) -> dict:
    """``{agent: embedding_pca}`` for ``{agent: (cfg, params)}`` on one set of gestures."""
    gestures, bearing, persona = embedding.pointing_gestures(persona_split, seed=seed)
    out = {label: embedding.embedding_pca(cfg, params, gestures, bearing, persona)
           for label, (cfg, params) in agents.items()}
    for r in out.values():
        r["persona_split"] = persona_split
    return out


# ----- markdown --------------------------------------------------------------------------------

def _diff_rows(diffs: dict) -> list[list[str]]:
    rows = [["condition", "metric", "difference (pp)", "95% CI", "episodes"]]
    for name, d in diffs.items():
        for metric, v in d.items():
            rows.append([name, metric, f"{v['mean']:+.1f}", f"[{v['ci95'][0]:+.1f}, {v['ci95'][1]:+.1f}]",
                         str(v["episodes"])])
    return rows


def comparison_markdown(title: str, result: dict, explanation: str) -> str:
    ref = result["reference"]
    return (f"## {title}\n\n{explanation}\n\n"
            + to_markdown(conditions.stop_limits_table(result["conditions"]))
            + f"\nPaired differences from `{ref}` (percentage points, bootstrap 95% CI):\n\n"
            + to_markdown(_diff_rows(result["difference_from_reference"])))


def shuffle_markdown(result: dict) -> str:
    return comparison_markdown(
        "Gesture shuffle", result,
        "The same agent on the same episodes, each episode shown another episode's gesture "
        "(rolled by one within batches; every other input unchanged). An agent that reads the "
        "gestures loses SR/SPL when they are shuffled; a baseline agent, when given, is the floor.")


def persona_markdown(result: dict) -> str:
    return comparison_markdown(
        "Personas", result,
        "The same agent on the same episodes with the training personas gesturing vs the unseen "
        f"test personas. {result['note']}.")


def probe_markdown(result: dict) -> str:
    rows = [["agent", "label", "k", "accuracy %", "chance %", "shuffled labels %", "episodes (fit/test)"]]
    for label, by_kind in result.items():
        for kind, by_k in by_kind.items():
            for k, r in by_k.items():
                rows.append([label, kind, k, f"{100 * r['accuracy']:.1f}", f"{100 * r['chance']:.1f}",
                             f"{100 * r['shuffled_label_accuracy']:.1f}",
                             f"{r['fit_episodes']}/{r['test_episodes']}"])
    return ("## Linear probe of the GRU state\n\n" + probe.__doc__.split("\n\n", 1)[1].strip() + "\n\n"
            + to_markdown(rows))


def embedding_markdown(result: dict) -> str:
    rows = [["agent", "PC1 var %", "PC2 var %", "R² of bearing from PC1-2", "R², persona means removed",
             "active units"]]
    for label, r in result.items():
        ev = r["explained_variance"]
        rows.append([label, f"{100 * ev[0]:.1f}", f"{100 * ev[1]:.1f}", f"{r['bearing_r2']:.3f}",
                     f"{r['bearing_r2_within_persona']:.3f}", f"{r['active_units']}/{r['gesture_dim']}"])
    return ("## Gesture embedding\n\n" + embedding.__doc__.strip() + "\n\n"
            + to_markdown(rows))


MARKDOWN = {"shuffle": shuffle_markdown, "probe": probe_markdown, "personas": persona_markdown,
            "embedding": embedding_markdown}
