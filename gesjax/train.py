"""``python -m gesjax.train``: train a gesture-guided navigation agent with recurrent PPO.

Prints the config and the compile time, then one progress line per chunk of PPO updates;
writes a run directory (``gesjax.runs``) with ``config.json``, ``metrics.jsonl``,
``metrics.csv``, atomic checkpoints and a final evaluation on the validation episodes.

Defaults depend on the machine: on a CPU a small run that finishes in minutes; on a GPU
the paper's 10M-step budget at 64×64. ``--resume RUN_DIR`` continues a run exactly where its
last checkpoint stopped (parameters, Adam state, RNG, env states and step). ``--seeds 1,2,3``
and ``--methods baseline,referencing`` train several runs in one jit (one compile), each into
its own ordinary run dir.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
import time
from pathlib import Path

import jax

from gesjax import errors
from gesjax.errors import ResumeError, UserError
from gesjax.evaluation import split_evaluator
from gesjax.experiment import (CHECKPOINT_DIR, CHECKPOINT_NAME, TrainConfig, build_trainer, check_one_device,
                               config_from_dict, device_mesh, enable_compilation_cache, env_ray_kernel, parse_methods,
                               parse_seeds, ppo_config, resolve_defaults, run_config_record,
                               stopped_before_first_checkpoint, validate)
from gesjax.ppo.adam import linear_schedule
from gesjax.ppo.checkpoint import remove_stale_saves
from gesjax.ppo.seeds import SeedBatch
from gesjax.ppo.trainer import NonFiniteLossError
from gesjax.report import table2, to_markdown
from gesjax.sim import METHODS, ray_kernel
from gesjax.runs import (MetricsLog, check_writable, format_duration, make_output_dir, method_slug, read_config,
                         run_name, write_json_atomic, write_text_atomic)


def _parser(defaults: bool = True) -> argparse.ArgumentParser:
    """The flags of TrainConfig; ``defaults=False``: a parser that returns only those given."""
    parser = errors.ArgumentParser(prog="python -m gesjax.train", description=__doc__.split("\n\n")[0],
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        default = f.default if defaults else argparse.SUPPRESS
        if f.type in ("bool", bool):  # --flag / --no-flag
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default,
                                help=f.metadata["help"])
            continue
        kind = {"int | None": int, "int": int, "float": float}.get(str(f.type), str)
        parser.add_argument(flag, type=kind, default=default, help=f.metadata["help"])
    return parser


def parse_args(argv=None) -> TrainConfig:
    return TrainConfig(**vars(_parser().parse_args(argv)))


def given_flags(argv=None) -> dict:
    """{field: value} of the flags the command line names (not those left at their defaults)."""
    return vars(_parser(defaults=False).parse_args(argv))


def flag(name: str) -> str:
    """A TrainConfig field as its flag: ``num_envs`` -> ``--num-envs``."""
    return "--" + name.replace("_", "-")


def refuse_both_forms(given: dict) -> None:
    """--seed with --seeds (or --method with --methods): the list replaces the single value,
    so giving both would drop one without a word."""
    for one, several in (("seed", "seeds"), ("method", "methods")):
        if one in given and given.get(several):
            raise UserError(f"{flag(one)} {given[one]} and {flag(several)} {given[several]}: give one of them "
                            f"({flag(several)} replaces {flag(one)})")


# ----- evaluation --------------------------------------------------------------------------

# ----- the run ------------------------------------------------------------------------------

def progress_line(m: dict, total_steps: int, elapsed: float) -> str:
    steps = m["env_steps"]
    eta = elapsed / max(steps, 1) * max(total_steps - steps, 0)

    def f(name, fmt="{:.3f}"):
        v = m.get(name, float("nan"))
        return "–" if v != v else fmt.format(v)

    return (f"steps {steps:>10,d}/{total_steps:,d}  SPS {m['charts/SPS']:>9,.0f}  "
            f"ETA {format_duration(eta):>6}  SR {f('charts/success', '{:.2f}')}  "
            f"SPL {f('charts/spl', '{:.2f}')}  return {f('charts/episodic_return')}  "
            f"pg {f('losses/policy_loss')}  v {f('losses/value_loss')}  "
            f"ent {f('losses/entropy')}  kl {f('losses/approx_kl', '{:.4f}')}")


def refuse_existing_run(run_dir: Path) -> None:
    """A clear error when a new run would start in a dir that already holds one."""
    if not (run_dir / "config.json").exists():
        return
    if stopped_before_first_checkpoint(run_dir):
        raise UserError(f"{run_dir} holds a run that stopped before its first checkpoint, so it "
                         "cannot be resumed; move it away or choose another --run-dir")
    raise UserError(f"{run_dir} already holds a run; use --resume {run_dir} to continue it "
                     "or choose another --run-dir")


#: What --resume may change: the run's length and when it checkpoints and evaluates. Every
#: other setting (shapes, the task, the learner) is the run's own, fixed by its checkpoint.
RESUME_CHANGES = ("total_steps", "checkpoint_every", "eval_every", "eval_split", "eval_episodes_per_scene")
#: Flags of one invocation, never the run's: which run, and this command's share of it.
INVOCATION = ("resume", "run_dir", "max_chunks")


def resumed_config(was: TrainConfig, given: dict, run_dir: Path) -> tuple[TrainConfig, dict]:
    """(the config a --resume continues with, {field: (old, new)} of what it changes): the
    run's own with the given RESUME_CHANGES applied; another flag given with a value other
    than the run's is refused, naming each flag and both values."""
    fixed = [f"{flag(k)} {v!r} (the run has {getattr(was, k)!r})" for k, v in given.items()
             if k not in RESUME_CHANGES + INVOCATION and v != getattr(was, k)]
    if "run_dir" in given and Path(given["run_dir"]) != run_dir:
        fixed.append(f"--run-dir {given['run_dir']} (a resumed run stays in {run_dir})")
    if fixed:
        raise ResumeError(f"--resume {run_dir}: cannot change {'; '.join(fixed)}; only "
                          f"{', '.join(map(flag, RESUME_CHANGES))} may change on resume (start a new run for the rest)")
    changes = {k: (getattr(was, k), v) for k, v in given.items() if k in RESUME_CHANGES and v != getattr(was, k)}
    cfg = dataclasses.replace(was, **{k: new for k, (_, new) in changes.items()}, resume=str(run_dir),
                              run_dir=str(run_dir), max_chunks=given.get("max_chunks", 0))
    return cfg, changes


def stored_run_config(run_dir: Path, stored: dict) -> TrainConfig:
    """The run's config.json (``stored``) as a TrainConfig, checked as a command line is (one
    line naming the file otherwise)."""
    path = run_dir / "config.json"
    cfg = config_from_dict(stored, source=str(path))
    unset = [k for k, v in dataclasses.asdict(cfg).items()
             if v is None and k not in ("resume", "run_dir", "gesture_bank")]
    if unset:
        raise ResumeError(f"{path}: no value for {', '.join(unset)}")
    try:
        validate(cfg)
    except UserError as e:
        raise ResumeError(f"{path}: {e}") from None
    return cfg


def prepare_run_dir(cfg: TrainConfig, given: dict | None = None) -> tuple["Run", bool]:
    """(the run, resuming?): a resumed run takes its config from its config.json, with the
    changes of ``given`` (``resumed_config``), and its dirs must be writable before anything
    is compiled."""
    if cfg.resume:
        run_dir = Path(cfg.resume)
        try:
            stored = read_config(run_dir)
        except (FileNotFoundError, ValueError) as e:
            raise ResumeError(f"--resume: {e}") from None
        if not (run_dir / CHECKPOINT_NAME).is_file():
            raise ResumeError(f"--resume {run_dir}: no checkpoint at {run_dir / CHECKPOINT_NAME}")
        cfg, changes = resumed_config(stored_run_config(run_dir, stored), given or {}, run_dir)
        validate(cfg)
        for d in (run_dir, run_dir / CHECKPOINT_DIR):
            check_writable(d, "--resume")
        for path in remove_stale_saves(str(run_dir / CHECKPOINT_DIR)):
            print(f"removed {path}, left by a save that never finished")
        return Run(cfg, run_dir, changes), True
    run_dir = Path(cfg.run_dir or Path("runs") / run_name(cfg.room_type, cfg.method, cfg.seed))
    refuse_existing_run(run_dir)
    (make_output_dir(run_dir, "--run-dir") / CHECKPOINT_DIR).mkdir(exist_ok=True)
    cfg = dataclasses.replace(cfg, run_dir=str(run_dir))
    write_json_atomic(run_dir / "config.json", dataclasses.asdict(cfg))
    return Run(cfg, run_dir), False


class OneSeed:
    """A single Trainer behind SeedBatch's list-per-seed interface (the plain --seed path)."""

    def __init__(self, trainer, seed: int):
        self.trainer, self.seeds = trainer, [seed]

    def init(self):
        return self.trainer.init(jax.random.PRNGKey(self.seeds[0]))

    def load(self, paths):
        return self.trainer.load(paths[0])

    def compile(self, ts) -> float:
        return self.trainer.compile(ts)

    def split(self, ts):
        return [ts]

    def done_updates(self, ts) -> int:
        return int(ts.update)

    def train(self, ts, num_chunks, checkpoint_paths, checkpoint_every, log):
        return self.trainer.train(ts, num_chunks=num_chunks, checkpoint_path=checkpoint_paths[0],
                                  checkpoint_every=checkpoint_every, log=lambda m: log([m]))


@dataclasses.dataclass
class Run:
    """One seed's run: its config, directory and metrics log, and ``changes`` (field: (old,
    new)) a resume makes to its config.json."""
    cfg: TrainConfig
    dir: Path
    changes: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.log = MetricsLog(self.dir)
        self.checkpoint = str(self.dir / CHECKPOINT_NAME)


def is_seed_group(resume: str) -> bool:
    """True for ``--resume DIR1,DIR2`` or a base dir without config.json holding run dirs."""
    path = Path(resume)
    return "," in resume or (path.is_dir() and not (path / "config.json").exists()
                             and any((d / "config.json").is_file() for d in path.iterdir()))


def batch_members(cfg: TrainConfig) -> list[tuple[str, int]]:
    """(method, seed) of every run of a new batch: --methods × --seeds (each defaulting to
    --method / --seed)."""
    methods = parse_methods(cfg.methods) if cfg.methods else [cfg.method]
    seeds = parse_seeds(cfg.seeds) if cfg.seeds else [cfg.seed]
    return [(m, s) for m in methods for s in seeds]


def batch_run_dirs(cfg: TrainConfig, members: list[tuple[str, int]]) -> list[Path]:
    """Run dirs of a new batch: {method}/{seed} filled into --run-dir, BASE/seed{N} (one
    method) or BASE/{method}-seed{N} (several), or the default names."""
    several = len({m for m, _ in members}) > 1
    if not cfg.run_dir:
        when = time.time()
        return [Path("runs") / run_name(cfg.room_type, m, s, when) for m, s in members]
    if "{seed}" in cfg.run_dir or "{method}" in cfg.run_dir:
        missing = [k for k, needed in (("{method}", several), ("{seed}", len({s for _, s in members}) > 1))
                   if needed and k not in cfg.run_dir]
        if missing:
            raise UserError(f"--run-dir {cfg.run_dir}: a batch of several runs needs {' and '.join(missing)} "
                             "in the pattern (or give a base dir)")
        return [Path(cfg.run_dir.replace("{method}", method_slug(m)).replace("{seed}", str(s)))
                for m, s in members]
    return [Path(cfg.run_dir) / (f"{method_slug(m)}-seed{s}" if several else f"seed{s}") for m, s in members]


def group_resume_dirs(resume: str) -> list[Path]:
    if "," in resume:
        return [Path(p) for p in resume.split(",") if p]
    base = Path(resume)
    return sorted((d for d in base.iterdir() if (d / "config.json").is_file()), key=lambda d: d.name)


#: What the runs of one batch may differ in (everything else is one compiled program).
PER_RUN = ("seed", "method", "run_dir", "resume", "seeds", "methods")


def prepare_seed_runs(cfg: TrainConfig, given: dict) -> tuple[list[Run], bool]:
    """(one Run per method and seed, resuming?) for --seeds / --methods or a group --resume
    (with the changes of ``given``); the runs' configs must agree in everything but the
    method, seed and run dir."""
    if cfg.resume:
        if cfg.seeds or cfg.methods:
            raise UserError("--seeds/--methods start new runs; --resume takes them from the run dirs")
        runs = [prepare_run_dir(dataclasses.replace(cfg, resume=str(d)), given)[0]
                for d in group_resume_dirs(cfg.resume)]
        members = [(r.cfg.method, r.cfg.seed) for r in runs]
        if len(set(members)) < len(members):
            raise UserError(f"--resume {cfg.resume}: the run dirs repeat a method and seed ({members})")
        shared = lambda c: {k: v for k, v in dataclasses.asdict(c).items() if k not in PER_RUN}
        for r in runs[1:]:
            diff = sorted(k for k, v in shared(r.cfg).items() if shared(runs[0].cfg)[k] != v)
            if diff:
                raise UserError(f"--resume {cfg.resume}: {r.dir} and {runs[0].dir} differ in {', '.join(diff)}; "
                                 "a batch must share every setting but the method and seed")
        validate(dataclasses.replace(runs[0].cfg, seeds=",".join(sorted({str(s) for _, s in members}))))
        return runs, True
    members = batch_members(cfg)
    dirs = batch_run_dirs(cfg, members)
    for d in dirs:
        refuse_existing_run(d)
    runs = [prepare_run_dir(dataclasses.replace(cfg, method=m, seed=s, seeds="", methods="", run_dir=str(d)))[0]
            for (m, s), d in zip(members, dirs)]
    return runs, False


def run_methods(runs: list[Run]) -> tuple[str, ...]:
    """The distinct methods of a batch's runs, in order."""
    return tuple(dict.fromkeys(r.cfg.method for r in runs))


def batch_engine(runs: list[Run]):
    """(policy, trainer, SeedBatch) of a batch: one env holding every method of the runs,
    each run's envs starting under its own method and checkpointing under its own config."""
    methods = run_methods(runs)
    seeds = [r.cfg.seed for r in runs]
    if len(methods) == 1:
        _, policy, trainer = build_trainer(runs[0].cfg)
        return policy, trainer, SeedBatch(trainer, seeds)
    _, policy, trainer = build_trainer(runs[0].cfg, batch_methods=methods)
    return policy, trainer, SeedBatch(
        trainer, seeds, env_args=[{"method": METHODS.index(r.cfg.method)} for r in runs],
        run_configs=[run_config_record(r.cfg) for r in runs],
        labels=[f"{r.cfg.method} seed {r.cfg.seed}" for r in runs])


def resume_hint(cfg: TrainConfig, runs: list[Run]) -> str:
    if not (cfg.seeds or cfg.methods) and not (cfg.resume and is_seed_group(cfg.resume)):
        return str(runs[0].dir)
    base = {r.dir.parent for r in runs}
    pattern = cfg.run_dir and ("{seed}" in cfg.run_dir or "{method}" in cfg.run_dir)
    if cfg.run_dir and not pattern and not cfg.resume and len(base) == 1:
        return str(base.pop())
    return cfg.resume if cfg.resume else ",".join(str(r.dir) for r in runs)


def write_final_eval(run: Run, summary: dict) -> None:
    cfg, run_dir = run.cfg, run.dir
    out = run_dir / "eval"
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / f"{cfg.eval_split}.json", {"summary": summary})
    write_text_atomic(out / f"{cfg.eval_split}.md", f"# {cfg.method} on {cfg.room_type}, {cfg.eval_split}\n\n"
                      + to_markdown(table2(summary)))
    avg = summary["average"]
    print(f"final evaluation on {cfg.eval_split}: SR@1 {avg['1']['SR']:.1f}%  "
          f"SPL@1 {avg['1']['SPL']:.1f}%  SR@inf {avg['inf']['SR']:.1f}%  "
          f"({avg['1']['episodes']} episodes) -> {run_dir / 'eval'}")


def where(cfg: TrainConfig) -> str:
    """The head of the first line: backend, devices and the ray kernel that casts the images."""
    kernel = ray_kernel.kernel_of(env_ray_kernel(cfg), None)
    return (f"gesjax.train on {jax.default_backend()} ({jax.device_count()} device(s), "
            f"images by the {kernel} ray kernel)")


def apply_resume_changes(run: Run, done_updates: int, ppo) -> None:
    """Print what this resume changes in ``run``'s config (the learning rate's schedule with
    it) and write them to its config.json, once its checkpoint has loaded."""
    if not run.changes:
        return
    print(f"--resume {run.dir}: " + ", ".join(f"{flag(k)} {old!r} -> {new!r}" for k, (old, new) in run.changes.items()))
    if "total_steps" in run.changes:
        old = ppo_config(dataclasses.replace(run.cfg, total_steps=run.changes["total_steps"][0]))
        lr = lambda c: float(linear_schedule(c.lr, 0.0, c.optimizer_steps)(  # noqa: E731
            done_updates * c.num_epochs * c.num_minibatches))
        print(f"  the learning rate decays linearly from --lr {run.cfg.lr:g} to 0 over the whole run, now "
              f"{ppo.num_updates} updates (was {old.num_updates}): at update {done_updates} it is "
              f"{lr(ppo):.3g} (the old length's schedule: {lr(old):.3g})")
    stored = read_config(run.dir)
    write_json_atomic(run.dir / "config.json", {**stored, **{k: new for k, (_, new) in run.changes.items()}})


def main(argv=None) -> int:
    cfg = parse_args(argv)
    given = given_flags(argv)
    refuse_both_forms(given)
    enable_compilation_cache()
    check_one_device(cfg)
    if cfg.distributed:
        jax.distributed.initialize()
    batched = bool(cfg.seeds or cfg.methods) or bool(cfg.resume and is_seed_group(cfg.resume))
    if not cfg.resume:
        cfg = resolve_defaults(cfg)
        validate(cfg)
    if batched:
        runs, resuming = prepare_seed_runs(cfg, given)
        dirs = ", ".join(str(r.dir) for r in runs)
        print(f"{where(runs[0].cfg)}; {len(runs)} runs batched in one jit; run dirs {dirs}")
        print(json.dumps({**dataclasses.asdict(runs[0].cfg), "method": [r.cfg.method for r in runs],
                          "seed": [r.cfg.seed for r in runs],
                          "run_dir": [str(r.dir) for r in runs]}, indent=2))
        policy, trainer, engine = batch_engine(runs)
    else:
        run, resuming = prepare_run_dir(cfg, given)
        runs, cfg_one = [run], run.cfg
        print(f"{where(cfg_one)}; run dir {run.dir}")
        print(json.dumps(dataclasses.asdict(cfg_one), indent=2))
        _, policy, trainer = build_trainer(cfg_one, mesh=device_mesh(cfg_one))
        engine = OneSeed(trainer, cfg_one.seed)
    head = runs[0].cfg
    several_methods = len({r.cfg.method for r in runs}) > 1
    prefix = ((lambda r: f"{r.cfg.method} seed {r.cfg.seed}: ") if several_methods else
              (lambda r: f"seed {r.cfg.seed}: ") if batched else (lambda r: ""))
    if resuming:
        try:
            ts = engine.load([r.checkpoint for r in runs])
        except ValueError as e:  # CheckpointError, or a batch's checkpoints at different steps
            raise ResumeError(f"--resume: {e}") from None
        done = engine.done_updates(ts)
        done_steps = done * trainer.cfg.steps_per_update
        if done > trainer.cfg.num_updates:
            raise ResumeError(f"--total-steps {head.total_steps:,d}: the run has already trained {done_steps:,d} "
                              "steps; give at least as many to resume it")
        for r in runs:
            apply_resume_changes(r, done, trainer.cfg)
            r.log.truncate_after(done_steps)
            print(f"{prefix(r)}resumed from {r.checkpoint} at step {done_steps:,d}")
    else:
        ts = engine.init()
    if head.total_steps % trainer.cfg.steps_per_update:
        print(f"--total-steps {head.total_steps:,d} is not a multiple of one update's {trainer.cfg.steps_per_update:,d} "
              f"env steps: the run trains {trainer.cfg.num_updates * trainer.cfg.steps_per_update:,d}")

    compile_s = engine.compile(ts)
    print(f"compile time: {compile_s:.1f} s")
    total = trainer.cfg.num_updates * trainer.cfg.steps_per_update
    start = time.perf_counter()

    def on_chunk(rows: list[dict]):
        for r, m in zip(runs, rows):
            r.log.append({"step": m["env_steps"], "time/compile_s": compile_s, **m})
            print(prefix(r) + progress_line(m, total, time.perf_counter() - start), flush=True)
        if len(rows) > 1:  # the runs share the device: their rates add up
            print(f"batch of {len(rows)} runs: {sum(m['charts/SPS'] for m in rows):,.0f} env steps/s together",
                  flush=True)

    # One evaluator (one compile) for every run, each under its own method; actions sampled with
    # evaluate's default seed 0, so these numbers equal `python -m gesjax.evaluate` on the same split.
    if head.eval_episodes_per_scene:
        evaluate_split = split_evaluator(head, policy, head.eval_split, head.eval_episodes_per_scene,
                                         methods=run_methods(runs))
        evaluators = [functools.partial(evaluate_split, method=r.cfg.method) for r in runs]
    else:
        evaluators = None
    remaining = trainer.cfg.chunks_left(engine.done_updates(ts))
    finishes = not cfg.max_chunks or cfg.max_chunks >= remaining
    if not finishes:
        remaining = cfg.max_chunks
    try:
        while remaining > 0:
            n = min(remaining, head.eval_every or remaining)
            ts, _ = engine.train(ts, n, [r.checkpoint for r in runs], head.checkpoint_every, on_chunk)
            remaining -= n
            if remaining > 0 and evaluators is not None:
                for r, evaluate, one in zip(runs, evaluators, engine.split(ts)):
                    s = evaluate(one.params)["average"]["1"]
                    step = int(one.update) * trainer.cfg.steps_per_update
                    r.log.append({"step": step, f"eval/{head.eval_split}_SR@1": s["SR"],
                                  f"eval/{head.eval_split}_SPL@1": s["SPL"]})
                    print(f"{prefix(r)}eval on {head.eval_split} at step {step:,d}: SR@1 {s['SR']:.1f}%  "
                          f"SPL@1 {s['SPL']:.1f}%", flush=True)
    except NonFiniteLossError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    if not finishes:
        print(f"stopped after --max-chunks {cfg.max_chunks} at step "
              f"{engine.done_updates(ts) * trainer.cfg.steps_per_update:,d}; continue with: "
              f"python -m gesjax.train --resume {resume_hint(cfg, runs)}")
        return 0
    if evaluators is not None:
        for r, evaluate, one in zip(runs, evaluators, engine.split(ts)):
            print(prefix(r), end="")
            write_final_eval(r, evaluate(one.params))
    for r in runs:
        print(f"done: {r.dir}")
    return 0


if __name__ == "__main__":
    sys.exit(errors.run(main))
