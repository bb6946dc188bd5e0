"""Training the runs of a ``gesjax.train`` command line: prepare them (``prepare``), load or
start their states, compile, ``gesjax.ppo.fit`` them with their metrics logged and printed
after every chunk and validation evaluations every ``--eval-every`` chunks, then evaluate
each finished run on ``--eval-split``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import jax

from gesjax import machine
from gesjax.errors import ResumeError
from gesjax.evaluation import split_evaluator
from gesjax.experiment import TrainConfig, check_one_device, env_ray_kernel, refuse_both_forms
from gesjax.ppo.config import PPOConfig
from gesjax.ppo.schedules import LR_SCALINGS
from gesjax.files import write_json_atomic, write_text_atomic
from gesjax.tracking import make_tracker
from gesjax.ppo.batch import RunBatch, fit
from gesjax.ppo.trainer import NonFiniteLossError
from gesjax.report import table2, to_markdown
from gesjax.runs.layout import format_duration
from gesjax.runs.prepare import Run, apply_resume_changes, batch_engine, prepare_runs, resume_hint, run_methods


def progress_line(m: dict, total_steps: int, elapsed: float) -> str:
    """One chunk's line: steps, rate, time left, success, return and losses."""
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


def write_final_eval(run: Run, summary: dict) -> None:
    """The final evaluation of a run, as ``eval/{split}.json`` and ``.md``, and its line."""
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


@functools.cache
def process_start() -> float:
    """The epoch seconds at which this process started (Linux: its start time in /proc, before
    Python imported anything; elsewhere the first call, a little later)."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])  # field 22
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return time.time() - uptime + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.time()


def wall_seconds() -> float:
    """Seconds since this process started (``process_start``): a metrics row's ``time/wall_s``."""
    return time.time() - process_start()


def learner_line(ppo: PPOConfig) -> str:
    """The learner's shape in one line: updates, Adam steps, minibatch and learning rate."""
    scale = "" if ppo.lr_scaling == "none" else (
        f" x ({ppo.minibatch_samples:,d} / {ppo.lr_reference_samples:,d}) ** "
        f"{LR_SCALINGS[ppo.lr_scaling]:g} = {ppo.peak_lr:.3g}")
    warmup = f" after {ppo.lr_warmup_updates} update(s) of warm-up" if ppo.lr_warmup_updates else ""
    return (f"learner: {ppo.num_updates} updates x {ppo.num_epochs} epochs x {ppo.num_minibatches} minibatches of "
            f"{ppo.minibatch_samples:,d} env steps = {ppo.optimizer_steps:,d} Adam steps; learning rate "
            f"--lr {ppo.lr:g}{scale}, {ppo.schedule_name}{warmup}"
            + ("; values normalised" if ppo.norm_values else ""))


def where(cfg: TrainConfig) -> str:
    """The head of the first line: backend, devices and the ray kernel that casts the images."""
    kernel = machine.ray_kernel_of(env_ray_kernel(cfg), None)
    return (f"gesjax.train on {jax.default_backend()} ({jax.device_count()} device(s), "
            f"images by the {kernel} ray kernel)")


def train_runs(cfg: TrainConfig, given: dict) -> int:
    """Train the runs of ``cfg`` (a parsed ``gesjax.train`` command line; ``given``: the flags it
    names) to their end or ``--max-chunks``; 0 when they stopped well, 1 on a NaN/Inf loss."""
    refuse_both_forms(given)
    check_one_device(cfg)
    if cfg.distributed:  # before anything asks JAX for its devices
        jax.distributed.initialize()
    process_start()
    runs, resuming, batched = prepare_runs(cfg, given)
    announce(runs, batched)
    policy, trainer, batch = batch_engine(runs, batched)
    print(learner_line(trainer.cfg))
    several_methods = len(run_methods(runs)) > 1
    labels = [f"{r.cfg.method} seed {r.cfg.seed}: " if several_methods else f"seed {r.cfg.seed}: " if batched else ""
              for r in runs]
    state = resumed_state(batch, runs, labels) if resuming else batch.init()
    head, ppo = runs[0].cfg, trainer.cfg
    total = ppo.num_updates * ppo.steps_per_update
    if head.total_steps % ppo.steps_per_update:
        print(f"--total-steps {head.total_steps:,d} is not a multiple of one update's {ppo.steps_per_update:,d} "
              f"env steps: the run trains {total:,d}")
    evaluators = make_evaluators(runs, policy)
    eval_compiled = None
    if evaluators is not None and head.eval_every:
        eval_compiled = compile_beside(evaluators[0], batch.split(state)[0].params)
    compile_s = batch.compile(state)
    print(f"compile time: {compile_s:.1f} s")
    remaining = ppo.chunks_left(batch.done_updates(state))
    chunks = min(cfg.max_chunks, remaining) if cfg.max_chunks else remaining
    trackers = [make_tracker(cfg.track, r.dir) for r in runs]
    log = functools.partial(log_chunk, runs, labels, trackers, compile_s, wall_seconds(), total, time.perf_counter())
    evaluate = None if evaluators is None else functools.partial(log_eval, runs, labels, trackers, evaluators,
                                                                 eval_compiled)
    try:
        state, _ = fit(batch, state, chunks, [r.checkpoint for r in runs], head.checkpoint_every,
                       on_chunk=log, eval_every=head.eval_every, on_eval=evaluate)
    except NonFiniteLossError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        for tracker in trackers:
            tracker.close()
    if chunks < remaining:
        print(f"stopped after --max-chunks {cfg.max_chunks} at step "
              f"{batch.done_updates(state) * ppo.steps_per_update:,d}; continue with: "
              f"python -m gesjax.train --resume {resume_hint(cfg, runs)}")
        return 0
    if eval_compiled is not None:
        eval_compiled()   # the final evaluation runs the program compiled beside training
    if evaluators is not None:
        for r, label, evaluate_run, one in zip(runs, labels, evaluators, batch.split(state)):
            print(label, end="")
            write_final_eval(r, evaluate_run(one.params, method=r.cfg.method))
    for r in runs:
        print(f"done: {r.dir}")
    return 0


def announce(runs: list[Run], batched: bool) -> None:
    """The first lines: where the runs train, their dirs and their config."""
    if not batched:
        print(f"{where(runs[0].cfg)}; run dir {runs[0].dir}")
        print(json.dumps(dataclasses.asdict(runs[0].cfg), indent=2))
        return
    print(f"{where(runs[0].cfg)}; {len(runs)} runs batched in one jit; run dirs {', '.join(str(r.dir) for r in runs)}")
    print(json.dumps({**dataclasses.asdict(runs[0].cfg), "method": [r.cfg.method for r in runs],
                      "seed": [r.cfg.seed for r in runs], "run_dir": [str(r.dir) for r in runs]}, indent=2))


def resumed_state(batch: RunBatch, runs: list[Run], labels: list[str]):
    """The runs' stacked state from their checkpoints, their logs cut back to it and the
    config changes of this resume applied (``apply_resume_changes``)."""
    try:
        state = batch.load([r.checkpoint for r in runs])
    except ValueError as e:  # CheckpointError, or a batch's checkpoints at different steps
        raise ResumeError(f"--resume: {e}") from None
    ppo = batch.trainer.cfg
    done = batch.done_updates(state)
    done_steps = done * ppo.steps_per_update
    if done > ppo.num_updates:
        raise ResumeError(f"--total-steps {runs[0].cfg.total_steps:,d}: the run has already trained {done_steps:,d} "
                          "steps; give at least as many to resume it")
    for r, label in zip(runs, labels):
        apply_resume_changes(r, done, ppo)
        r.log.truncate_after(done_steps)
        print(f"{label}resumed from {r.checkpoint} at step {done_steps:,d}")
    return state


def make_evaluators(runs: list[Run], policy):
    """The validation evaluator of the runs, as one per run (None with
    --eval-episodes-per-scene 0): one compile, every episode of the split in one batch (a
    single device call), each run called under its own method; actions sampled with
    evaluate's default seed 0, so the numbers equal ``python -m gesjax.evaluate`` on the
    same split (an episode's numbers do not depend on its batch)."""
    head = runs[0].cfg
    if not head.eval_episodes_per_scene:
        return None
    evaluate_split = split_evaluator(head, policy, head.eval_split, head.eval_episodes_per_scene,
                                     batch_size=None, methods=run_methods(runs))
    return [evaluate_split] * len(runs)


def log_chunk(runs: list[Run], labels: list[str], trackers: list, compile_s: float, train_start_s: float,
              total: int, start: float, step: int, rows: list[dict]) -> None:
    """``fit``'s on_chunk: each run's metrics row appended to its log, given to its tracker
    (``--track``) and printed. A row carries the compile's seconds and when training began
    (``time/train_start_s``, seconds since the command started: its imports, env building and
    compiles, or their loading from the compilation cache)."""
    for r, label, tracker, m in zip(runs, labels, trackers, rows):
        row = {"step": m["env_steps"], "time/compile_s": compile_s, "time/train_start_s": train_start_s,
               "time/wall_s": wall_seconds(), **m}
        r.log.append(row)
        tracker.log(row["step"], row)
        print(label + progress_line(m, total, time.perf_counter() - start), flush=True)
    if len(rows) > 1:  # the runs share the device: their rates add up
        print(f"batch of {len(rows)} runs: {sum(m['charts/SPS'] for m in rows):,.0f} env steps/s together",
              flush=True)


def compile_beside(evaluator, params):
    """Compile the validation evaluator for ``params``' shapes on a thread of its own, beside
    the training program's compile and first chunks (XLA compiles without holding Python's
    lock), so that training does not wait for both. Returns a function that waits for the
    compile and returns its seconds, printing them the first time."""
    future = ThreadPoolExecutor(max_workers=1, thread_name_prefix="eval-compile").submit(evaluator.compile, params)

    @functools.cache
    def seconds() -> float:
        s = future.result()
        print(f"compile time of the validation evaluation: {s:.1f} s (beside training)", flush=True)
        return s
    return seconds


def log_eval(runs: list[Run], labels: list[str], trackers: list, evaluators, eval_compiled, step: int,
             states) -> None:
    """``fit``'s on_eval: each run's SR@1 and SPL@1 on --eval-split, logged, tracked and printed,
    with the evaluation's seconds (``time/eval_s``; its compile, beside training:
    ``compile_beside``, is ``time/eval_compile_s``) and the seconds since the command started
    (``time/wall_s``)."""
    compile_s = eval_compiled()
    split = runs[0].cfg.eval_split
    for r, label, tracker, evaluate_run, one in zip(runs, labels, trackers, evaluators, states):
        start = time.perf_counter()
        s = evaluate_run(one.params, method=r.cfg.method)["average"]["1"]
        row = {"step": step, f"eval/{split}_SR@1": s["SR"], f"eval/{split}_SPL@1": s["SPL"],
               "time/eval_s": time.perf_counter() - start, "time/eval_compile_s": compile_s,
               "time/wall_s": wall_seconds()}
        r.log.append(row)
        tracker.log(step, row)
        print(f"{label}eval on {split} at step {step:,d}: SR@1 {s['SR']:.1f}%  SPL@1 {s['SPL']:.1f}%", flush=True)
