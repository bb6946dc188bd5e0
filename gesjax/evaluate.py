"""``python -m gesjax.evaluate``: SR/SPL of a trained checkpoint on the fixed episode sets.

    python -m gesjax.evaluate --run-dir runs/kitchen__referencing__1__... --split train,val,test
    python -m gesjax.evaluate --run-dir checkpoints/kitchen/referencing    # a compact export

Writes, under ``--out`` (default ``RUN_DIR/eval``): ``table1.{md,csv}`` (SR/SPL at 1 stop for
each split, the layout of the paper's Table 1), ``table2.{md,csv}`` (test — or the last split
given — within the first 1, 2, 3 and unlimited stops, the paper's Table 2),
``results.json`` (every number, per split, room type and scene) and ``episodes.npz`` (each
episode's outcome, ``gesjax.episode_records``: runs pair up episode by episode). The
episodes are the saved evaluation sets and the policy samples from a fixed key, so repeated
runs agree exactly.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from gesjax import errors, flags
from gesjax.errors import UserError
from gesjax.evaluation import check_episode_flags
from gesjax.experiment import check_human, enable_compilation_cache
from gesjax.report import STOP_LIMITS
from gesjax.runs.layout import CHECKPOINT_DIR, CHECKPOINT_NAME, EXPORT_NAME, RunLoadError, checkpoint_of
from gesjax.runs.policies import load_runs
from gesjax.runs.tables import evaluate_runs
from gesjax.scenes import SPLITS
from gesjax.staging import check_target


def parse_args(argv=None) -> argparse.Namespace:
    p = errors.ArgumentParser(prog="python -m gesjax.evaluate", description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run-dir", help="a run directory of python -m gesjax.train (or an export of "
                     "python -m gesjax.analysis export), or several (comma-separated) of one config "
                     "with different seeds or methods, evaluated by one compile")
    src.add_argument("--checkpoint", help="a checkpoint file inside a run directory's checkpoints/")
    p.add_argument("--split", default="test", help="comma-separated splits among train,val,test")
    p.add_argument("--episodes-per-scene", type=int, default=250,
                   help="the first N episodes of each scene's fixed set (val and test hold 250 per "
                        "scene, the train sample 25)")
    p.add_argument("--max-stops", default="1,2,3,inf",
                   help="stop limits to report (the tables always hold 1,2,3,inf)")
    p.add_argument("--seed", type=int, default=0, help="seed of the policy's action sampling")
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--human", type=flags.human, default=None,
                   help="the human the policy sees, rigid or articulated (default: the run's own); "
                        "results.json records it")
    p.add_argument("--out", help="output directory of one run (default RUN_DIR/eval)")
    p.add_argument("--out-root", help="write each run's tables to OUT_ROOT/<run dir name>")
    return p.parse_args(argv)


def resolve_source(args) -> list[tuple[Path, Path]]:
    """[(run dir, checkpoint path)] from --run-dir (one or several, comma-separated) or
    --checkpoint, with clear errors."""
    if args.checkpoint:
        ckpt = Path(args.checkpoint)
        if not ckpt.is_file():
            raise UserError(f"--checkpoint {ckpt}: no such file")
        run_dir = ckpt.parent.parent
        if ckpt.parent.name != CHECKPOINT_DIR or not (run_dir / "config.json").is_file():
            raise UserError(f"--checkpoint {ckpt}: not inside a run directory's checkpoints/ "
                             f"(no {run_dir / 'config.json'} beside it)")
        return [(run_dir, ckpt)]
    sources = []
    for text in [t.strip() for t in args.run_dir.split(",") if t.strip()]:
        run_dir = Path(text)
        if not run_dir.is_dir():
            raise UserError(f"--run-dir {run_dir}: no such directory")
        try:
            ckpt = checkpoint_of(run_dir)
        except RunLoadError:
            raise UserError(f"--run-dir {run_dir}: no checkpoint at {run_dir / CHECKPOINT_NAME} "
                             f"(has the run saved one yet?) and no export at {run_dir / EXPORT_NAME}") from None
        sources.append((run_dir, ckpt))
    if not sources:
        raise UserError("--run-dir: no run directory given")
    return sources


def splits_of(text: str) -> list[str]:
    splits = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in splits if s not in SPLITS]
    if bad or not splits:
        raise UserError(f"--split: unknown split(s) {bad or text!r}; expected some of {', '.join(SPLITS)}")
    return splits


def main(argv=None) -> int:
    args = parse_args(argv)
    splits = splits_of(args.split)
    limits = [s.strip() for s in args.max_stops.split(",")]
    if any(lim not in STOP_LIMITS for lim in limits):
        raise UserError(f"--max-stops: expected some of {','.join(STOP_LIMITS)}, got {args.max_stops!r}")
    check_episode_flags(args.episodes_per_scene, args.batch_size)
    sources = resolve_source(args)
    enable_compilation_cache()
    if args.out and len(sources) > 1:
        raise UserError("--out takes one run; with several --run-dir each run writes RUN_DIR/eval "
                         "(or use --out-root)")
    loaded = with_human(load_runs(sources), args.human)  # all checked before any output dir is made
    outs = output_dirs(args, [run_dir for run_dir, _ in sources])
    evaluate_runs(sources, outs, splits, args.episodes_per_scene, seed=args.seed, batch_size=args.batch_size,
                  limits=limits, loaded=loaded)
    return 0


def with_human(loaded, human: str | None):
    """``load_runs``'s (configs, policy, params) with every config's human set to ``human``
    (None: each run's own), checked as gesjax.train checks it (a method only seen needs the
    articulated human)."""
    if human is None:
        return loaded
    configs, policy, params = loaded
    configs = [dataclasses.replace(c, human=human) for c in configs]
    for cfg in configs:
        check_human(cfg, (cfg.method,))
    return configs, policy, params


def output_dirs(args, run_dirs: list[Path]) -> list[tuple[Path, str]]:
    """(each run's output directory, the flag that names it), checked now: a path that cannot
    be a writable directory fails before the evaluation rather than after it."""
    if args.out:
        return [(check_target(args.out, "--out"), "--out")]  # --out takes one run
    if args.out_root:
        return [(check_target(Path(args.out_root) / d.name, "--out-root"), "--out-root") for d in run_dirs]
    return [(check_target(d / "eval", "--run-dir"), "--run-dir") for d in run_dirs]


if __name__ == "__main__":
    sys.exit(errors.run(main))
