"""``python -m gesjax.analysis``: compact exports of trained policies and the evidence that
gesture meaning was learned.

    python -m gesjax.analysis export --run-dir RUN --out checkpoints/kitchen/referencing
    python -m gesjax.analysis evidence --run-dir RUN [--baseline-run-dir BASE] --split test \\
        --episodes-per-scene 250 --out OUT
    python -m gesjax.analysis video --run-dir RUN --episodes 4 --out ep.gif   # or ep.mp4

``evidence`` writes OUT/{shuffle,probe,personas,embedding}.{json,md} and OUT/evidence.md;
the subcommands ``shuffle``, ``probe``, ``personas`` and ``embedding`` write one piece each.
A run dir may be a training run (``checkpoints/latest.npz``) or an export (``params.npz``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from gesjax.analysis.evidence import (MARKDOWN, check_same_task, embedding_evidence, persona_evidence,
                                      probe_evidence, run_conditions, shuffle_evidence)
from gesjax.analysis.video import render_video
from gesjax.runs.export import file_size_mb
from gesjax.runs.policies import eval_episodes, export_run, load_run
from gesjax import errors
from gesjax.errors import UserError
from gesjax.evaluation import check_episode_flags
from gesjax.files import write_json_atomic
from gesjax.staging import check_target, refuse_foreign, staged
from gesjax.scenes import SPLITS

SECTIONS = ("shuffle", "probe", "personas", "embedding")
HELP = {"evidence": "every piece below, sharing one recorded run per agent",
        "shuffle": "SR/SPL with gestures shuffled across episodes vs unshuffled (and the baseline)",
        "probe": "linear probe of the GRU state for the target's bearing after k steps",
        "personas": "SR/SPL with the training personas vs the test personas gesturing",
        "embedding": "PCA of the gesture encoder's output over pointed bearings"}


def parse_args(argv=None) -> argparse.Namespace:
    p = errors.ArgumentParser(prog="python -m gesjax.analysis", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("export", help="write config.json + checkpoints/params.npz (float16 or int8 policy parameters)")
    e.add_argument("--run-dir", required=True, help="a run directory of python -m gesjax.train (or an export)")
    e.add_argument("--out", required=True, help="the export directory to write")
    e.add_argument("--precision", choices=("float16", "int8"), default="float16",
                   help="float16, or int8 matrices with a scale per output column (half the size)")
    v = sub.add_parser("video", help="episodes side by side: the agent's RGB-D view, the map with its path, "
                                     "the gesture shown (.gif, or .mp4 with the video extra)")
    v.add_argument("--run-dir", required=True, help="a run directory of python -m gesjax.train (or an export)")
    v.add_argument("--out", required=True, help="the video to write, ending in .gif or .mp4")
    v.add_argument("--episodes", type=int, default=4, help="episodes, the first saved one of each scene")
    v.add_argument("--split", default="test", choices=SPLITS, help="scenes and saved episodes to use")
    v.add_argument("--seed", type=int, default=0, help="seed of action sampling")
    v.add_argument("--fps", type=float, default=4.0, help="env steps per second of video")
    v.add_argument("--max-frames", type=int, default=None, help="stop the video after this many steps")
    for name in ("evidence",) + SECTIONS:
        s = sub.add_parser(name, help=HELP[name] + " (JSON + markdown)")
        s.add_argument("--run-dir", required=True, help="the gesture agent (a run dir or an export)")
        s.add_argument("--baseline-run-dir", help="a baseline agent of the same room type, for comparison")
        s.add_argument("--split", default="test", choices=SPLITS, help="scenes and saved episodes to use")
        s.add_argument("--episodes-per-scene", type=int, default=50)
        s.add_argument("--probe-steps", default="1,3,5", help="k: probe the GRU state after the first k steps")
        s.add_argument("--seed", type=int, default=0, help="seed of action sampling, probe halves, bootstrap")
        s.add_argument("--batch-size", type=int, default=256,
                       help="envs per compiled batch (a third per condition)")
        s.add_argument("--out", required=True, help="output directory")
    return p.parse_args(argv)


def jsonable(obj):
    """numpy arrays and scalars as lists and Python numbers (recursively)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def probe_steps(text: str) -> tuple[int, ...]:
    try:
        ks = tuple(int(k) for k in text.split(","))
    except ValueError:
        raise UserError(f"--probe-steps: expected comma-separated integers, got {text!r}") from None
    if not ks or min(ks) < 1:
        raise UserError(f"--probe-steps: every k must be >= 1, got {text!r}")
    return ks


def gather(args, sections) -> dict:
    """The requested sections' results (sharing one recorded run of each agent)."""
    ks = probe_steps(args.probe_steps)
    check_episode_flags(args.episodes_per_scene, args.batch_size)
    run = load_run(args.run_dir, args.split, persona_split="all")
    base = load_run(args.baseline_run_dir, args.split, persona_split="all") if args.baseline_run_dir else None
    if base is not None:
        if base.cfg.method != "baseline":
            raise UserError(f"--baseline-run-dir {args.baseline_run_dir}: a {base.cfg.method} agent; "
                             "the comparison needs a baseline agent (it would be reported as one)")
        check_same_task(run, base)
    if max(ks) > run.env.cfg.max_steps:
        raise UserError(f"--probe-steps {args.probe_steps}: k beyond the episodes' "
                         f"{run.env.cfg.max_steps} steps")
    label = run.cfg.method
    episodes = eval_episodes(run.env, args.episodes_per_scene)
    print(f"{label} agent ({run.checkpoint}) on {int(np.shape(episodes.scene)[0])} {args.split} episodes"
          + (f"; baseline {base.checkpoint}" if base is not None else ""), flush=True)
    agent = base_runs = None
    if set(sections) & {"shuffle", "probe", "personas"}:
        agent = run_conditions(run, episodes, args.seed, args.batch_size)
    if base is not None and set(sections) & {"shuffle", "probe"}:
        base_runs = run_conditions(base, episodes, args.seed, args.batch_size)
    rooms = run.env.scenes.room_type
    out = {}
    if "shuffle" in sections:
        out["shuffle"] = shuffle_evidence(agent, rooms, base_runs, args.seed)
    if "probe" in sections:
        trajs = {label: agent["unshuffled"]}
        if base_runs is not None:
            trajs["baseline"] = base_runs["unshuffled"]
        out["probe"] = probe_evidence(trajs, run.env.scenes, ks, args.seed)
    if "personas" in sections:
        out["personas"] = persona_evidence(agent, rooms, args.split, args.seed)
    if "embedding" in sections:
        agents = {label: (run.cfg, run.params)}
        if base is not None:
            agents["baseline"] = (base.cfg, base.params)
        out["embedding"] = embedding_evidence(agents, seed=args.seed)
    meta = {"run_dir": str(args.run_dir), "checkpoint": str(run.checkpoint), "method": label,
            "room_type": run.cfg.room_type, "split": args.split, "episodes_per_scene": args.episodes_per_scene,
            "episodes": int(np.shape(episodes.scene)[0]), "seed": args.seed, "batch_size": args.batch_size,
            "baseline_run_dir": args.baseline_run_dir}
    return {name: {"meta": meta, "result": result} for name, result in out.items()}


#: Every file ``evidence`` and its pieces write: what an --out may already hold.
EVIDENCE_FILES = {f"{name}.{ext}" for name in SECTIONS for ext in ("json", "md")} | {"evidence.md"}


def write_sections(results: dict, out: Path) -> list[str]:
    """Each section's JSON and markdown under ``out``; returns the names written."""
    written = []
    for name, data in results.items():
        write_json_atomic(out / f"{name}.json", jsonable(data))
        (out / f"{name}.md").write_text(MARKDOWN[name](data["result"]))
        written += [f"{name}.json", f"{name}.md"]
    return written


def header(meta: dict) -> str:
    base = f", baseline `{meta['baseline_run_dir']}`" if meta["baseline_run_dir"] else ""
    return (f"# Evidence: {meta['method']} on {meta['room_type']}\n\n`{meta['checkpoint']}`{base}; "
            f"{meta['episodes']} {meta['split']} episodes ({meta['episodes_per_scene']} per scene), seed {meta['seed']}.\n\n")


def main(argv=None) -> int:
    args = parse_args(argv)
    if Path(args.out).resolve() == Path(args.run_dir).resolve():
        raise UserError(f"--out {args.out}: the --run-dir it reads; write to another directory")
    out = Path(args.out)
    try:
        if args.command == "export":
            path = export_run(args.run_dir, out, args.precision)
            print(f"exported {args.run_dir} -> {path} ({file_size_mb(path):.1f} MB)")
            return 0
        if args.command == "video":
            path = render_video(args.run_dir, out, args.episodes, args.split, args.seed, args.fps, args.max_frames)
            print(f"written: {path} ({file_size_mb(path):.1f} MB)")
            return 0
        refuse_foreign(out, EVIDENCE_FILES, "python -m gesjax.analysis", "--out")
        check_target(out, "--out")
        sections = SECTIONS if args.command == "evidence" else (args.command,)
        results = gather(args, sections)
    except (FileNotFoundError, ValueError) as e:  # a run dir that is none: bad input, named
        raise UserError(str(e)) from None
    meta = next(iter(results.values()))["meta"]
    with staged(out, "--out") as staging:
        written = write_sections(results, staging)
        if args.command == "evidence":
            (staging / "evidence.md").write_text(header(meta) + "\n".join(MARKDOWN[n](results[n]["result"])
                                                                         for n in SECTIONS))
            written.append("evidence.md")
    for name in results:
        print((out / f"{name}.md").read_text())
    print("written: " + ", ".join(str(out / name) for name in written))
    return 0


if __name__ == "__main__":
    sys.exit(errors.run(main))
