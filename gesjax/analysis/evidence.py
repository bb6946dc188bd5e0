"""The evidence that gesture meaning was learned, each piece a function returning a JSON-able
dict, and its markdown summary:

- ``shuffle_evidence``: SR/SPL with each episode's gesture replaced by another episode's,
  against the unshuffled agent (and a baseline agent when given), with paired differences;
- ``probe_evidence``: linear decoding of the target's bearing from the GRU state (``probe``);
- ``persona_evidence``: SR/SPL with the training personas gesturing vs the test personas;
- ``embedding_evidence``: PCA of the gesture encoder's output over pointed bearings.
"""

from __future__ import annotations


from gesjax.analysis import conditions, embedding, probe
from gesjax.analysis.trajectories import target_xy
from gesjax.report import to_markdown


def check_same_task(run, other, what: str = "baseline") -> None:
    """Refuses a comparison run of another room type or split (its episodes would differ) or
    of another physics (its agent would move differently)."""
    if run.cfg.room_type != other.cfg.room_type:
        raise ValueError(f"the {what} run is on room type {other.cfg.room_type!r}, the agent on "
                         f"{run.cfg.room_type!r}: they must meet the same episodes")
    if run.env.cfg.split != other.env.cfg.split:
        raise ValueError(f"the {what} env is on split {other.env.cfg.split!r}, the agent's on {run.env.cfg.split!r}")
    if run.env.cfg.physics != other.env.cfg.physics:
        raise ValueError(f"the {what} run moves under {other.env.cfg.physics!r} physics, the agent "
                         f"under {run.env.cfg.physics!r}: compare runs of one physics")


def run_conditions(run, episodes, seed: int = 0, batch_size: int = 256) -> dict:
    """``{condition: Trajectories}`` of a loaded run (its env with every persona) on
    ``episodes`` (``conditions.ConditionRunner``)."""
    return conditions.ConditionRunner(run.env, run.policy, episodes, seed, batch_size)(run.params)


def shuffle_evidence(agent: dict, room_of_scene, baseline: dict | None = None, seed: int = 0) -> dict:
    """Shuffled vs unshuffled gestures (and the baseline agent, shuffled too: it must not
    change) from ``run_conditions`` outputs on the same episodes."""
    runs = {"unshuffled": agent["unshuffled"].metrics, "shuffled": agent["shuffled"].metrics}
    if baseline is not None:
        runs["baseline"] = baseline["unshuffled"].metrics
        runs["baseline, shuffled"] = baseline["shuffled"].metrics
    return conditions.compare(runs, room_of_scene, reference="unshuffled", seed=seed)


def probe_evidence(trajectories: dict, scenes, ks=(1, 3, 5), seed: int = 0) -> dict:
    """``{agent: hidden_state_probe}`` for ``{agent: Trajectories}`` on ``scenes``."""
    return {label: probe.hidden_state_probe(traj, target_xy(scenes, traj.episodes), ks, seed=seed)
            for label, traj in trajectories.items()}


def persona_evidence(agent: dict, room_of_scene, split: str, seed: int = 0) -> dict:
    """The agent with the training personas vs the split's own personas gesturing, from
    ``run_conditions`` output on the same episodes."""
    runs = {"train": agent["train_personas"].metrics, split: agent["unshuffled"].metrics}
    out = conditions.compare(runs, room_of_scene, reference=split, seed=seed)
    out["note"] = (f"the {split} personas as the saved episodes assign them; the training personas "
                   "drawn uniformly (seeded) per episode; gesture noise and action sampling shared")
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
        "(rolled by one within chunks of episodes; every other input, the action sampling "
        "included, unchanged). An agent that reads the gestures loses SR/SPL when they are "
        "shuffled; a baseline agent, when given, is the floor, and shuffling must not move it.")


def persona_markdown(result: dict) -> str:
    return comparison_markdown(
        "Personas", result,
        "The same agent on the same episodes with the training personas gesturing vs the "
        f"personas of the evaluation split (unseen in training unless it is train): {result['note']}.")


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
             "active units", "active per gesture"]]
    for label, r in result.items():
        ev = r["explained_variance"]
        rows.append([label, f"{100 * ev[0]:.1f}", f"{100 * ev[1]:.1f}", f"{r['bearing_r2']:.3f}",
                     f"{r['bearing_r2_within_persona']:.3f}", f"{r['active_units']}/{r['gesture_dim']}",
                     f"{r['active_per_gesture']:.1f}"])
    return ("## Gesture embedding\n\n" + embedding.__doc__.strip() + "\n\n"
            + to_markdown(rows))


MARKDOWN = {"shuffle": shuffle_markdown, "probe": probe_markdown, "personas": persona_markdown,
            "embedding": embedding_markdown}
