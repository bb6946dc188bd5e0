"""Runs made and resumed: a ``gesjax.train`` command line becomes a list of ``Run``s (one
run, or a batch of methods x seeds, each with its own ordinary run dir), checked, with dirs
made and configs written before anything is compiled, and the ``RunBatch`` that trains them.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from gesjax.errors import ResumeError, UserError
from gesjax.experiment import (TrainConfig, build_trainer, config_from_dict, device_mesh, flag, parse_methods,
                               parse_seeds, ppo_config, resolve_defaults, run_config_record, validate)
from gesjax.files import check_writable, make_output_dir, write_json_atomic
from gesjax.ppo.trainer import lr_schedule
from gesjax.ppo.batch import RunBatch
from gesjax.ppo.checkpoint import remove_stale_saves
from gesjax.runs.layout import (CHECKPOINT_DIR, CHECKPOINT_NAME, MetricsLog, method_slug, read_config, run_name,
                                stopped_before_first_checkpoint)
from gesjax.sim import METHODS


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
#: Flags of one invocation, never the run's: which run, this command's share of it, and
#: where else its metrics go.
INVOCATION = ("resume", "run_dir", "max_chunks", "track")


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
                              run_dir=str(run_dir), max_chunks=given.get("max_chunks", 0),
                              track=given.get("track", "none"))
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
    """The run dirs of a group ``--resume``: DIR1,DIR2,... as given, or a base dir's runs by name."""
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


def prepare_runs(cfg: TrainConfig, given: dict) -> tuple[list[Run], bool, bool]:
    """(the runs, resuming?, batched?) of a ``gesjax.train`` command line: a new run or batch
    (its machine defaults filled and its dirs made) or a resumed one (``prepare_run_dir``,
    ``prepare_seed_runs``)."""
    batched = bool(cfg.seeds or cfg.methods) or bool(cfg.resume and is_seed_group(cfg.resume))
    if not cfg.resume:
        cfg = resolve_defaults(cfg)
        validate(cfg)
    if batched:
        return (*prepare_seed_runs(cfg, given), True)
    run, resuming = prepare_run_dir(cfg, given)
    return [run], resuming, False


def run_methods(runs: list[Run]) -> tuple[str, ...]:
    """The distinct methods of a batch's runs, in order."""
    return tuple(dict.fromkeys(r.cfg.method for r in runs))


def batch_engine(runs: list[Run], batched: bool = True):
    """(policy, trainer, RunBatch) of the runs (``config_engine`` of their configs)."""
    return config_engine([r.cfg for r in runs], batched)


def config_engine(cfgs: list[TrainConfig], batched: bool = True, scenes=None):
    """(policy, trainer, RunBatch) of runs with these resolved configs: one env holding every
    method of the runs, each run's envs starting under its own method and checkpointing under
    its own config. A plain run (``batched`` off) may be sharded over the devices
    (``device_mesh``); a batch runs on one. ``scenes``: see ``build_trainer``."""
    methods = tuple(dict.fromkeys(c.method for c in cfgs))
    seeds = [c.seed for c in cfgs]
    if len(methods) == 1:
        mesh = None if batched else device_mesh(cfgs[0])
        _, policy, trainer = build_trainer(cfgs[0], mesh=mesh, scenes=scenes)
        return policy, trainer, RunBatch(trainer, seeds)
    _, policy, trainer = build_trainer(cfgs[0], batch_methods=methods, scenes=scenes)
    return policy, trainer, RunBatch(
        trainer, seeds, env_args=[{"method": METHODS.index(c.method)} for c in cfgs],
        run_configs=[run_config_record(c) for c in cfgs],
        labels=[f"{c.method} seed {c.seed}" for c in cfgs])


def resume_hint(cfg: TrainConfig, runs: list[Run]) -> str:
    """What ``--resume`` takes to continue these runs: the run dir, the batch's base dir, or the
    run dirs joined by commas."""
    if not (cfg.seeds or cfg.methods) and not (cfg.resume and is_seed_group(cfg.resume)):
        return str(runs[0].dir)
    base = {r.dir.parent for r in runs}
    pattern = cfg.run_dir and ("{seed}" in cfg.run_dir or "{method}" in cfg.run_dir)
    if cfg.run_dir and not pattern and not cfg.resume and len(base) == 1:
        return str(base.pop())
    return cfg.resume if cfg.resume else ",".join(str(r.dir) for r in runs)


def apply_resume_changes(run: Run, done_updates: int, ppo) -> None:
    """Print what this resume changes in ``run``'s config (the learning rate's schedule with
    it) and write them to its config.json, once its checkpoint has loaded."""
    if not run.changes:
        return
    print(f"--resume {run.dir}: " + ", ".join(f"{flag(k)} {old!r} -> {new!r}" for k, (old, new) in run.changes.items()))
    if "total_steps" in run.changes:
        old = ppo_config(dataclasses.replace(run.cfg, total_steps=run.changes["total_steps"][0]))
        lr = lambda c: float(lr_schedule(c)(done_updates * c.num_epochs * c.num_minibatches))  # noqa: E731
        print(f"  the learning rate follows its {ppo.schedule_name} schedule from {ppo.peak_lr:.3g} over the whole "
              f"run, now {ppo.num_updates} updates (was {old.num_updates}): at update {done_updates} it is "
              f"{lr(ppo):.3g} (the old length's schedule: {lr(old):.3g})")
    stored = read_config(run.dir)
    write_json_atomic(run.dir / "config.json", {**stored, **{k: new for k, (_, new) in run.changes.items()}})
