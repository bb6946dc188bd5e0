"""Reproduce the Ges-THOR paper's Tables 1 and 2: room types × methods × seeds at 10M steps.

    python scripts/reproduce_paper.py --budget-seconds 540              # one 10-minute device command
    python scripts/reproduce_paper.py --aggregate-only                  # rebuild the tables

Resumable: each run lives in ``--runs-dir/{room}__{method}__{seed}``; a run that has not
finished is continued with ``--resume``, and an evaluated run is skipped. The unfinished seeds
of one room and method train together in one jit (``gesjax.train --seeds``; ``--seed-batch``
sets how many at once, 1 trains them one at a time), and with ``--method-batch 0`` so do the
methods of one room (``--methods``: one compile per room). Every run's env carries all four
methods (``--env-methods``), so every batch of a room of the same size is one program and a
persistent compilation cache carried between commands skips its compile. Training for one
run stops (at a checkpoint, ``--max-chunks``) when the wall-clock budget is spent, so the
work spreads over several device commands and sessions. Each finished run is evaluated on
the device right away (train / val / test episode sets), so the small ``results.json`` files
come back even when checkpoints are too big to. Then ``--results-dir/table1.md`` (SR/SPL at
1 stop for train, val and test, mean ± std over seeds) and ``table2.md`` (test at 1, 2, 3 and
unlimited stops, beside the paper's published numbers) are rebuilt from every result there
under the chosen setup, with ``per_scene.md`` (val and test SR@1 of each scene) and
``paired.md`` (each method minus the baseline on the same episodes, with a 95% interval, and
the paper's ordering as pairs of methods over the rooms)
from the runs' per-scene numbers and ``episodes.npz`` records, and ``factors.md`` (the same
test gains split by facts of the episodes, ``gesjax.analysis.episode_factors``). ``--physics`` and the flags
after ``--`` choose the setup (``--gesture-encoder``, ``--no-centre-gestures``, ``--no-flip``,
``--human``: by default gestures are centred, half the training episodes are mirrored and the
human is the rigid figure). A table never mixes setups; results of another setup are left in
place and retrained, never counted.

``--methods`` takes any registered method (``gesjax.sim.methods``), the paper's by default. A
method beyond the paper's joins the env's methods of its call only (the paper's calls keep
their program), and its rows follow the paper's: e.g. the visual methods beside the baseline
and referencing, all seeing the articulated human, with paired differences from the baseline:

    python scripts/reproduce_paper.py --rooms kitchen --methods baseline referencing \
        referencing-visual intervention-visual --results-dir results/visual64 -- --human articulated
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

from gesjax import episode_records, errors
from gesjax.errors import UserError
from gesjax.analysis import episode_factors
from gesjax.experiment import (LEGACY_LEARNER, LEGACY_VALUES, TrainConfig, enable_compilation_cache, flag,
                               given_train_flags, parse_train_args, resolve_defaults, validate)
from gesjax.report import (STOP_LIMITS, aggregate_seeds, average_label, mean_pm, room_label, in_room_order,
                           paper_comparison_table, per_scene_table, to_markdown)
from gesjax.files import write_text_atomic
from gesjax.runs.layout import MetricsLog, checkpoint_of, method_slug, read_config, stopped_before_first_checkpoint
from gesjax.runs.tables import evaluate_runs
from gesjax.runs.training import train_runs
from gesjax.staging import check_target
from gesjax.sim.config import PHYSICS
from gesjax.sim.methods import METHODS as REGISTERED
from gesjax.sim.methods import PAPER_METHODS

#: The methods this script trains and tables by default, and the order of the tables' rows:
#: the paper's (any other registered method follows them).
METHODS = PAPER_METHODS
ROOMS = ("kitchen", "living_room", "bedroom", "bathroom")
SPLITS = ("train", "val", "test")


def run_name(room: str, method: str, seed: int) -> str:
    return f"{room}__{method_slug(method)}__{seed}"


def batches(items: list, size: int) -> list[list]:
    """The items in consecutive batches of ``size`` (0: all in one batch)."""
    size = size or len(items)
    return [items[i:i + size] for i in range(0, len(items), size)]


def run_finished(run_dir: Path) -> bool:
    """True when the run's logged steps reached all the updates its total steps allow."""
    cfg = read_config(run_dir)
    per_update = cfg["num_envs"] * cfg["num_steps"]
    target = max(1, cfg["total_steps"] // per_update) * per_update
    return logged_step(run_dir) >= target


def run_setup(record: dict) -> dict:
    """The setup of a run's config.json or results.json: what must agree, beside the task, for
    results to share a table (the agent's physics, how the gesture enters the policy, whether
    training mirrored episodes, the human, and the learner: the keys of LEGACY_VALUES and
    LEGACY_LEARNER). A record without a key ran its legacy value."""
    return {k: record.get(k, legacy) for k, legacy in {**LEGACY_VALUES, **LEGACY_LEARNER}.items()}


def learner_flags(values: dict) -> list[str]:
    """gesjax.train flags that give each TrainConfig field of ``values`` its value."""
    out = []
    for name, value in values.items():
        if isinstance(value, bool):
            out.append(flag(name) if value else "--no-" + flag(name)[2:])
        else:
            out += [flag(name), str(value)]
    return out


def table_learner_flags(total_steps: int) -> list[str]:
    """The learner every training of this script starts from (LEGACY_LEARNER, the paper-table
    runs', with ``total_steps``): flags after '--' override it, gesjax.train's own defaults
    never do."""
    return learner_flags({**LEGACY_LEARNER, "total_steps": total_steps})


def same_setup(method: str, record: dict, setup: dict) -> bool:
    """True when a run of ``method`` recorded in ``record`` belongs in ``setup``'s tables.
    Centring is ignored for the baseline: it never shows a gesture, and an absent (all-zero)
    gesture passes a centring encoder exactly as a raw one (PolicyConfig.centre_gestures),
    so its runs are the same computation either way."""
    ignored = {"centre_gestures"} if method == "baseline" else set()
    stored = run_setup(record)
    return all(stored[k] == v for k, v in setup.items() if k not in ignored)


def requested_setup(physics: str, train_args: list[str], total_steps: int = LEGACY_LEARNER["total_steps"]) -> dict:
    """The setup the runs of this call get: the table learner for ``total_steps``, then the
    gesjax.train flags, then ``--physics``."""
    argv = table_learner_flags(total_steps) + list(train_args) + ["--physics", physics]
    return run_setup(dataclasses.asdict(parse_train_args(argv)))


def check_train_flags(args) -> None:
    """The gesjax.train flags of this call's runs, checked as gesjax.train checks them, before
    any directory is made."""
    validate(resolve_defaults(parse_train_args(
        table_learner_flags(args.total_steps)
        + ["--room-type", args.rooms[0], "--physics", args.physics,
           "--methods", ",".join(args.methods), "--env-methods", ",".join(env_methods(args.methods))]
        + args.train_args)))


def learner_differences(setup: dict, against: dict = LEGACY_LEARNER) -> dict:
    """The learner fields of ``setup`` whose values differ from ``against``'s."""
    return {k: setup[k] for k in LEGACY_LEARNER if setup[k] != against[k]}


def learner_note(setup: dict) -> str:
    """The learner flags of ``setup`` beyond its sizes that differ from the table learner's,
    for a table's note (``, --resolution 128 --norm-values``; empty when none do)."""
    other = {k: v for k, v in learner_differences(setup).items() if k not in ("num_envs", "num_steps", "total_steps")}
    return f", {' '.join(learner_flags(other))}" if other else ""


def setup_flags(setup: dict, against: dict = LEGACY_LEARNER) -> str:
    """The gesjax.train flags of a setup, e.g. ``--physics planar --gesture-encoder flatten``,
    with its learner flags where they differ from ``against``'s (default: the table learner)."""
    return (f"--physics {setup['physics']} --gesture-encoder {setup['gesture_encoder']}"
            + (" --centre-gestures" if setup["centre_gestures"] else " --no-centre-gestures")
            + f" --image-encoder {setup['image_encoder']}"
            + (" --flip" if setup["flip"] else " --no-flip")
            + f" --human {setup['human']} --scene-version {setup['scene_version']}"
            + "".join(f" {f}" for f in learner_flags(learner_differences(setup, against))))


def evaluated(results: Path, room: str, method: str, seed: int, setup: dict) -> bool:
    """True when the run has a results.json of ``setup``."""
    path = results / run_name(room, method, seed) / "results.json"
    return path.is_file() and same_setup(method, json.loads(path.read_text()), setup)


def logged_step(run_dir: Path) -> int:
    """The last env step in the run's metrics log (0 before the first chunk)."""
    return max((r.get("step", 0) for r in MetricsLog(run_dir).rows()), default=0)


def fresh_groups(members: list[tuple[str, int]]) -> list[tuple[list[str], list[int]]]:
    """Unstarted (method, seed) runs as (methods, seeds) products, each one ``gesjax.train``
    call: methods that still need the same seeds go together."""
    by_seeds: dict[tuple[int, ...], list[str]] = {}
    for method in dict.fromkeys(m for m, _ in members):
        by_seeds.setdefault(tuple(s for m, s in members if m == method), []).append(method)
    return [(methods, list(seeds)) for seeds, methods in by_seeds.items()]


def env_methods(requested) -> list[str]:
    """The methods every env of a call carries: the paper's, then any other ``requested``."""
    return [*METHODS, *(m for m in dict.fromkeys(requested) if m not in METHODS)]


def start_command(room: str, methods: list[str], seeds: list[int], runs: Path, args) -> list[str]:
    """``gesjax.train`` arguments that start the runs methods × seeds together in one jit
    (--methods/--seeds with a {method}/{seed} run-dir pattern, or the plain flags for one)."""
    chunks = ["--max-chunks", str(args.chunks_per_call)] if args.chunks_per_call else []
    if len(methods) == 1 and len(seeds) == 1:
        which = ["--method", methods[0], "--seed", str(seeds[0]),
                 "--run-dir", str(runs / run_name(room, methods[0], seeds[0]))]
    else:
        which = (["--methods" if len(methods) > 1 else "--method", ",".join(methods)]
                 + ["--seeds", ",".join(map(str, seeds))]
                 + ["--run-dir", str(runs / f"{room}__{{method}}__{{seed}}")])
    # Every batch carries the gestures of all the call's methods: the same program for every
    # batch of a room, so the compilation cache of one device command serves the next.
    return (table_learner_flags(args.total_steps)
            + ["--room-type", room, "--physics", args.physics,
               "--eval-episodes-per-scene", "0", "--env-methods", ",".join(env_methods(args.methods))]
            + which + args.train_args + chunks)


def resume_command(dirs: list[Path], args) -> list[str]:
    chunks = ["--max-chunks", str(args.chunks_per_call)] if args.chunks_per_call else []
    return ["--resume", ",".join(map(str, dirs))] + chunks


def set_aside_if_unresumable(run_dir: Path) -> None:
    """A run dir that was started but stopped before its first checkpoint cannot be resumed:
    rename it (nothing is deleted) so that its run starts afresh."""
    if stopped_before_first_checkpoint(run_dir):
        aside = run_dir.with_name(f"{run_dir.name}.no-checkpoint-{time.strftime('%Y%m%d-%H%M%S')}")
        run_dir.rename(aside)
        print(f"{run_dir} stopped before its first checkpoint: moved to {aside}, starting it afresh")


def train_members(runs: Path, room: str, members: list[tuple[str, int]], args,
                  deadline: float) -> list[tuple[str, int]]:
    """Train (or continue) the (method, seed) runs side by side until they finish or the
    deadline; returns those whose runs have finished. Fresh runs start together (every
    method with the same pending seeds in one call); started runs continue together when
    they stopped at the same step."""
    dirs = {ms: runs / run_name(room, *ms) for ms in members}
    for run_dir in dirs.values():
        set_aside_if_unresumable(run_dir)
    started = lambda ms: (dirs[ms] / "config.json").is_file()
    for ms in filter(started, members):
        stored = read_config(dirs[ms])
        if not same_setup(ms[0], stored, args.setup):
            theirs = run_setup(stored)
            raise UserError(f"{dirs[ms]} was started with {setup_flags(theirs, args.setup)}, not "
                            f"{setup_flags(args.setup, theirs)}: move it away or pass its flags")
    finished = lambda: [ms for ms in members if started(ms) and run_finished(dirs[ms])]
    while time.time() < deadline:
        pending = [ms for ms in members if ms not in finished()]
        if not pending:
            break
        calls = [start_command(room, methods, seeds, runs, args)
                 for methods, seeds in fresh_groups([ms for ms in pending if not started(ms)])]
        for step in sorted({logged_step(dirs[ms]) for ms in pending if started(ms)}):
            calls.append(resume_command([dirs[ms] for ms in pending
                                         if started(ms) and logged_step(dirs[ms]) == step], args))
        for call in calls:
            if time.time() >= deadline:
                break
            train_call(call)
        if not args.chunks_per_call:
            break
    return finished()


def train_call(argv: list[str]) -> int:
    """Train the runs of one ``gesjax.train`` command line (``gesjax.runs.training``)."""
    return train_runs(parse_train_args(argv), given_train_flags(argv))


def evaluate_finished(run_dirs: list[Path], results: Path, args) -> None:
    """Evaluate finished runs of one room on every split with one compiled evaluator, each
    into ``results/{run dir name}`` (as ``gesjax.evaluate --out-root`` writes)."""
    sources = [(d, checkpoint_of(d)) for d in run_dirs]
    outs = [(check_target(results / d.name, "--out-root"), "--out-root") for d in run_dirs]
    evaluate_runs(sources, outs, SPLITS, args.episodes_per_scene, batch_size=args.eval_batch_size)


def export_first_seed(runs: Path, room: str, done: list[tuple[str, int]], seed: int, out: Path) -> None:
    """Compact float16 exports of the finished runs of ``seed``: ``out/{room}/{method}``."""
    from gesjax.runs.export import file_size_mb
    from gesjax.runs.policies import export_run  # reads parameters with JAX: only when exporting

    for method, s in done:
        if s == seed:
            path = export_run(runs / run_name(room, method, s), out / room / method_slug(method))
            print(f"exported {run_name(room, method, s)} to {path} ({file_size_mb(path):.1f} MiB)")


def method_order(method: str) -> tuple[int, str]:
    """Sort key: the paper's methods in METHODS order, any other name after them."""
    return (METHODS.index(method), "") if method in METHODS else (len(METHODS), method)


def aggregate(results_dir: Path, setup: dict) -> None:
    """table1.md and table2.md from every results.json under results_dir of ``setup``, and
    per_scene.md and paired.md from those that hold per-scene numbers and episode records."""
    by_method: dict[str, dict[str, list]] = {}
    other: dict[str, int] = {}
    kept = []
    for path in sorted(results_dir.glob("*/results.json")):
        r = json.loads(path.read_text())
        if not same_setup(r["method"], r, setup):
            flags = setup_flags(run_setup(r), setup)
            other[flags] = other.get(flags, 0) + 1
            continue
        kept.append((path.parent, r))
        for split, rec in r["splits"].items():
            by_method.setdefault(r["method"], {}).setdefault(split, []).append((r["train_seed"], rec["summary"]))
    if other:
        print("left out of the tables: " + ", ".join(f"{n} result(s) of {flags}"
                                                     for flags, n in sorted(other.items())))
    if not by_method:
        print(f"no results of {setup_flags(setup)} in {results_dir} yet")
        return
    # Rows in the paper's order of methods, whatever order the runs finished in.
    by_method = {m: by_method[m] for m in sorted(by_method, key=method_order)}
    aggs = {m: {split: aggregate_seeds([summary for _, summary in runs], [seed for seed, _ in runs])
                for split, runs in splits.items()} for m, splits in by_method.items()}
    seeds = {cell["1"]["seeds"] for splits in aggs.values() for agg in splits.values() for cell in agg.values()}
    note = (f"Agent physics: {setup['physics']}. Gesture encoder: {setup['gesture_encoder']}, "
            f"{'centred' if setup['centre_gestures'] else 'raw'} gestures. Images: "
            f"{'one RGB-D CNN' if setup['image_encoder'] == 'rgbd' else 'RGB and depth CNNs'}, "
            f"{'half the training episodes mirrored' if setup['flip'] else 'never mirrored'}, "
            + ("the articulated human performing the gesture. " if setup["human"] == "articulated"
               else "the rigid human. ") +
            f"Learner: {setup['num_envs']} envs x {setup['num_steps']} steps, {setup['total_steps']:,d} env steps"
            f"{learner_note(setup)}. Seeds per cell:"
            f" {', '.join(map(str, sorted(seeds)))} (one seed shows no ± spread). An average over rooms "
            f"is taken over the seeds trained in every room it names.")
    lines = ["# Table 1 layout: SR / SPL at 1 stop (mean ± std over seeds, %)", "", note, ""]
    for method, by_split in aggs.items():
        present = [s for s in SPLITS if s in by_split]
        lines += [f"## {method}", "", "| Room | " + " | ".join(f"{s} SR | {s} SPL" for s in present) + " |",
                  "|---|" + "---|" * (2 * len(present))]
        rooms = in_room_order(r for s in present for r in by_split[s] if r != "average")
        averaged = any("average" in by_split[s] for s in present)
        for room in rooms + ["average"] * averaged:
            cells = []
            for s in present:
                c = by_split[s].get(room, {}).get("1")
                cells += [mean_pm(c, "SR"), mean_pm(c, "SPL")] if c else ["–", "–"]
            label = average_label(rooms) if room == "average" else room_label(room)
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    write_text_atomic(results_dir / "table1.md", "\n".join(lines))
    tests = {m: by_split["test"] for m, by_split in aggs.items() if "test" in by_split}
    out = ["# Table 2 layout: test SR / SPL (mean ± std over seeds, %) beside the paper", "", note, ""]
    for lim in STOP_LIMITS:
        out += [f"## within {lim} stop(s)", "", to_markdown(paper_comparison_table(tests, lim))]
    write_text_atomic(results_dir / "table2.md", "\n".join(out))
    print(f"wrote {results_dir / 'table1.md'} and {results_dir / 'table2.md'}")
    scene_reports(results_dir, kept, note)


def scene_reports(results_dir: Path, kept: list[tuple[Path, dict]], note: str) -> None:
    """per_scene.md (val and test SR@1 of every scene, mean ± std over seeds, per method)
    and paired.md (each method's paired difference from the baseline on the same episodes,
    over the seeds both have) from the results that hold them (results.json files with
    per-scene numbers and an episodes.npz beside them)."""
    scene_rows, paired_rows, factor_rows = [], [], []
    test_records: dict[str, dict[tuple[str, int], dict]] = {}
    for room in in_room_order(r["room_type"] for _, r in kept):
        runs = sorted(((r["method"], r["train_seed"], d, r) for d, r in kept if r["room_type"] == room),
                      key=lambda x: (method_order(x[0]), x[1]))
        stored = {(m, seed): episode_records.read(d / episode_records.FILE_NAME) for m, seed, d, _ in runs
                  if (d / episode_records.FILE_NAME).is_file()}
        for split in ("val", "test"):
            by_method = {}
            for method, _, _, r in runs:
                if r["splits"].get(split, {}).get("per_scene"):
                    by_method.setdefault(method, []).append(r["splits"][split]["per_scene"])
            if by_method:
                scene_rows += [f"## {room_label(room)}, {split}", "", to_markdown(per_scene_table(by_method))]
            records = {(m, seed): stored[m, seed] for m, seed, _, r in runs
                       if split in r["splits"] and (m, seed) in stored}
            paired_rows += baseline_differences(room, split, records)
            if split == "test" and records:
                test_records[room] = records
        factor_rows += factor_gains(room, "test", [(m, seed, r) for m, seed, _, r in runs], stored)
    if scene_rows:
        write_text_atomic(results_dir / "per_scene.md", "\n".join(
            ["# SR@1 per scene (mean ± std over seeds, %) on the fixed val and test episodes", "", note, ""]
            + scene_rows))
    if paired_rows:
        header = ["Room", "split", "method", "seeds", "SR@1", "SPL@1", "SR@inf"]
        ordering = ordering_differences("test", test_records)
        over_rooms = ["## The paper's ordering over rooms, on the same test episodes", "",
                      "Each room's test episodes pooled (equal counts, so the mean is the average "
                      "over rooms), over the seeds both methods have in every room.", "",
                      to_markdown([["Rooms", "split", "difference", "seeds", "SR@1", "SPL@1", "SR@inf"]]
                                  + ordering), ""] if ordering else []
        write_text_atomic(results_dir / "paired.md", "\n".join(
            ["# Each method minus the baseline on the same episodes (percentage points, bootstrap 95% CI)",
             "", note, "", "Each episode's outcome is its mean over the seeds both methods have; the "
             "interval resamples episodes.", ""] + over_rooms
            + ["## Each room, each method minus the baseline", "", to_markdown([header] + paired_rows)]))
        print(f"wrote {results_dir / 'per_scene.md'} and {results_dir / 'paired.md'}")
    if factor_rows:
        explained = "; ".join(f"`{name}`: {text}" for name, text in episode_factors.FACTORS.items())
        write_text_atomic(results_dir / "factors.md", "\n".join(
            ["# Where the gestures help: SR@1 gain over the baseline on the same episodes, by episode "
             "(percentage points, bootstrap 95% CI)", "", note, "",
             f"Episodes split by {explained} (`gesjax/analysis/episode_factors.py`). Each episode's "
             "outcome is its mean over the seeds both methods have; the interval resamples episodes.", ""]
            + factor_rows))
        print(f"wrote {results_dir / 'factors.md'}")


def factor_gains(room: str, split: str, runs: list[tuple[str, int, dict]],
                 stored: dict[tuple[str, int], dict]) -> list[str]:
    """factors.md's table of one room: the runs with episode records of ``split``, evaluated
    on as many episodes per scene as the first baseline (others left out, with a line)."""
    counts = {(m, seed): r["episodes_per_scene"] for m, seed, r in runs
              if (m, seed) in stored and split in r["splits"]}
    base = [k for k in counts if k[0] == "baseline"]
    if not base or len(counts) < 2:
        return []
    count = counts[base[0]]
    left_out = sorted(ms for ms, n in counts.items() if n != count)
    if left_out:
        print(f"factors.md: {room} {split} leaves out {left_out}: evaluated on other episodes per "
              f"scene than {count}")
    records = {ms: stored[ms] for ms, n in counts.items() if n == count}
    try:
        rows = episode_factors.stratified_gains(
            records, episode_factors.episode_factors(split, room, count), split)
    except ValueError as e:
        print(f"factors.md: {room} {split} left out: {e}")
        return []
    return episode_factors.gains_markdown(room_label(room), split, rows)


def difference_cells(diff: dict) -> list[str]:
    """The SR@1, SPL@1 and SR@inf cells of a paired difference: mean (95% CI)."""
    return [f"{diff[k]['mean']:+.1f} ({diff[k]['ci95'][0]:+.1f}, {diff[k]['ci95'][1]:+.1f})"
            for k in ("SR@1", "SPL@1", "SR@inf")]


# The paper's claims as pairs of methods, each compared on the same episodes over the rooms.
ORDERING_PAIRS = (("referencing", "baseline"), ("intervention", "baseline"),
                  ("intervention", "referencing"), ("referencing+intervention", "intervention"))


def ordering_differences(split: str, by_room: dict[str, dict[tuple[str, int], dict]]) -> list[list[str]]:
    """paired.md's rows over rooms: for each pair of ORDERING_PAIRS, the first method minus the
    second on the same episodes of every room that has both, over the seeds both have in all of
    them (``by_room``: {room: {(method, seed): episode records}}). The rooms' episodes are pooled,
    so with equal episode counts per room (the fixed sets: 250 a scene, 5 scenes a room) the mean
    is the average over rooms that the tables show; other counts are left out, with a line."""
    rows = []
    for first, second in ORDERING_PAIRS:
        rooms = [room for room, recs in by_room.items()
                 if {first, second} <= {m for m, _ in recs}]
        if len(rooms) < 2:
            continue
        seeds = sorted(set.intersection(*({s for m, s in by_room[room] if m == first}
                                          & {s for m, s in by_room[room] if m == second} for room in rooms)))
        if not seeds:
            print(f"paired.md: {first} − {second} over rooms left out: no seed in every room")
            continue
        counts = {room: len(episode_records.of_split(by_room[room][first, seeds[0]], split)["scene"])
                  for room in rooms}
        if len(set(counts.values())) != 1:
            print(f"paired.md: {first} − {second} over rooms left out: unequal {split} episode counts {counts}")
            continue
        pooled = lambda method: [episode_records.concatenate(
            [episode_records.of_split(by_room[room][method, s], split) for room in rooms]) for s in seeds]
        try:
            diff = episode_records.paired(pooled(first), pooled(second), split)
        except ValueError as e:
            print(f"paired.md: {first} − {second} over rooms left out: {e}")
            continue
        rows.append([average_label(rooms), split, f"{first} − {second}", ",".join(map(str, seeds))]
                    + difference_cells(diff))
    return rows


def baseline_differences(room: str, split: str, records: dict[tuple[str, int], dict]) -> list[list[str]]:
    """paired.md rows of one room and split: each method minus the baseline over the seeds
    both have (``records``: {(method, seed): episode records}). A pair evaluated on other
    episodes (another --episodes-per-scene) is left out, with a line saying so."""
    base = {seed: rec for (m, seed), rec in records.items() if m == "baseline"}
    rows = []
    for method in dict.fromkeys(m for m, _ in records if m != "baseline"):
        seeds = sorted(seed for m, seed in records if m == method and seed in base)
        if not seeds:
            continue
        try:
            diff = episode_records.paired([records[method, s] for s in seeds], [base[s] for s in seeds], split)
        except ValueError as e:
            print(f"paired.md: {room} {split} {method} left out: {e}")
            continue
        rows.append([room_label(room), split, method, ",".join(map(str, seeds))]
                    + difference_cells(diff))
    return rows


def main(argv=None) -> int:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rooms", nargs="+", choices=ROOMS, default=list(ROOMS))
    p.add_argument("--methods", nargs="+", choices=REGISTERED, default=list(METHODS),
                   help="registered methods (default: the paper's)")
    p.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    p.add_argument("--seed-batch", type=int, default=0,
                   help="train this many seeds of one room and method together in one jit "
                        "(gesjax.train --seeds); 0: all of them, 1: one at a time")
    p.add_argument("--method-batch", type=int, default=1,
                   help="train this many methods of one room together in one jit (gesjax.train "
                        "--methods: one compile for all of them); 0: all of them")
    p.add_argument("--total-steps", type=int, default=10_000_000)
    p.add_argument("--physics", choices=PHYSICS, default=TrainConfig.physics,
                   help="agent physics of every run (gesjax.train --physics); the tables hold "
                        "only results under it and the gesture input of the flags after '--'")
    p.add_argument("--episodes-per-scene", type=int, default=250)
    p.add_argument("--eval-batch-size", type=int, default=256,
                   help="evaluation episodes run side by side (larger is faster on a GPU)")
    p.add_argument("--runs-dir", default="runs/paper")
    p.add_argument("--results-dir", default="results")
    p.add_argument("--budget-seconds", type=float, default=math.inf,
                   help="start no training after this many seconds")
    p.add_argument("--chunks-per-call", type=int, default=0,
                   help="train in pieces of this many chunks (checks the budget in between)")
    p.add_argument("--export-dir",
                   help="also export each finished run of the first seed as a compact float16 policy "
                        "to EXPORT_DIR/{room}/{method} (the notebook's checkpoints/ layout)")
    p.add_argument("--aggregate-only", action="store_true")
    p.add_argument("train_args", nargs=argparse.REMAINDER,
                   help="after '--': more flags for python -m gesjax.train (e.g. --num-envs 2048)")
    args = p.parse_args(argv)
    args.train_args = [a for a in args.train_args if a != "--"]
    args.setup = requested_setup(args.physics, args.train_args, args.total_steps)
    if args.seed_batch < 0 or args.method_batch < 0:
        p.error(f"--seed-batch and --method-batch must be >= 0, got {args.seed_batch}, {args.method_batch}")
    for name in ("total_steps", "episodes_per_scene", "eval_batch_size"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.chunks_per_call < 0:
        p.error(f"--chunks-per-call must be >= 0 (0: each run in one call), got {args.chunks_per_call}")
    if len(set(args.seeds)) < len(args.seeds):
        p.error(f"--seeds must be distinct, got {args.seeds}")
    check_train_flags(args)
    runs, results = Path(args.runs_dir), Path(args.results_dir)
    results.mkdir(parents=True, exist_ok=True)
    deadline = time.time() + args.budget_seconds
    if not args.aggregate_only:
        enable_compilation_cache()
        for room in args.rooms:
            for method_group in batches(list(args.methods), args.method_batch):
                for seed_group in batches(list(args.seeds), args.seed_batch):
                    todo = [(m, s) for m in method_group for s in seed_group
                            if not evaluated(results, room, m, s, args.setup)]
                    if not todo:
                        continue
                    if time.time() >= deadline:
                        print(f"budget spent; next: {run_name(room, *todo[0])}")
                        aggregate(results, args.setup)
                        return 0
                    done = train_members(runs, room, todo, args, deadline)
                    if done:  # every finished run by one compiled evaluator
                        evaluate_finished([runs / run_name(room, *ms) for ms in done], results, args)
                        if args.export_dir:
                            export_first_seed(runs, room, done, min(args.seeds), Path(args.export_dir))
    aggregate(results, args.setup)
    return 0


if __name__ == "__main__":
    sys.exit(errors.run(main))
