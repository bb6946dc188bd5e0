"""End-to-end training throughput: env steps/s of recurrent PPO on the Ges-THOR env.

One row per num_envs: compile time of a chunk apart, then steady-state env steps/s over the
timed chunks (rollout + GAE + 4 epochs of minibatch updates, everything inside one jit),
and the device's peak memory. Writes ``benchmarks/results/train_throughput.{json,md}``.

    python benchmarks/train_throughput.py --num-envs 1024 4096 --resolution 64
    python benchmarks/train_throughput.py --num-envs 1024 --batch-methods baseline,referencing

``--batch-methods`` adds a row per num_envs for those methods trained as one batch (the
program of ``gesjax.train --methods``): its env steps/s are all the runs' together.
``--gesture-encoding episode step`` trains with the update encoding each episode's gesture
once (the default) and, side by side, encoding the shown gesture at every step.

    python benchmarks/train_throughput.py --num-envs 2048 --gesture-encoding episode step

Every row trains the program ``gesjax.train`` compiles for the same flags (its TrainConfig,
built by ``gesjax.runs.prepare.config_engine``). ``--scenes-dirs`` trains on each scene set in
turn (e.g. version 1's kept in results/v1/scenes_mjcf against scenes_mjcf/), each row naming
its set's version, with the ratio to the first set.

    python benchmarks/train_throughput.py --num-envs 1024 --scenes-dirs results/v1/scenes_mjcf scenes_mjcf
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import platform
import sys
import time
from pathlib import Path

import jax
import numpy as np

from gesjax import errors, flags, machine
from gesjax.experiment import TrainConfig, env_ray_kernel, resolve_defaults
from gesjax.files import write_text_atomic
from gesjax.nn.policy import CNN_IMPLS, IMAGE_ENCODERS, PolicyConfig
from gesjax.ppo import make_trainer
from gesjax.ppo.batch import RunBatch, split_states
from gesjax.runs.prepare import config_engine
from gesjax.scenes import SceneError, load_scenes
from gesjax.scenes.loader import read_manifest
from gesjax.sim import METHODS
from gesjax.sim.config import RAY_KERNELS

RESULTS = Path(__file__).resolve().parent / "results"


def device_name() -> str:
    d = jax.devices()[0]
    return getattr(d, "device_kind", d.platform)


def peak_memory_gb() -> float | None:
    stats = jax.devices()[0].memory_stats() or {}
    peak = stats.get("peak_bytes_in_use")
    return None if peak is None else peak / 2**30


def rollout_seconds(trainer, ts, repeats: int = 3) -> float:
    """Best wall time of one rollout alone (env steps + policy inference, no update)."""
    ts, buf = trainer.rollout(ts)
    jax.block_until_ready(buf)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        ts, buf = trainer.rollout(ts)
        jax.block_until_ready(buf)
        best = min(best, time.perf_counter() - t0)
    return best


def train_config(num_envs, resolution, num_steps, updates_per_chunk, method, room_type, gru_size,
                 compute_dtype, num_minibatches, cnn_impl, image_encoder, ray_kernel) -> TrainConfig:
    """The resolved TrainConfig of ``python -m gesjax.train`` with these flags (every other
    flag at its default: flipping, centred gestures, planar physics, the paper's 10M steps)."""
    return resolve_defaults(TrainConfig(
        room_type=room_type, method=method, total_steps=10_000_000, num_envs=num_envs, num_steps=num_steps,
        resolution=resolution, updates_per_chunk=updates_per_chunk, gru_size=gru_size,
        compute_dtype=compute_dtype, num_minibatches=num_minibatches, cnn_impl=cnn_impl,
        image_encoder=image_encoder, ray_kernel=ray_kernel))


def build(cfg: TrainConfig, batch_methods=None, gesture_encoding="episode", scenes=None):
    """(PPO config, trainer, RunBatch) as ``gesjax.train`` builds them for ``cfg`` (with
    ``batch_methods``: as ``--methods``, one run per method; ``scenes``: another scene set's
    batch). ``gesture_encoding`` "step" swaps in the learner that encodes the shown gesture at
    every step."""
    cfgs = ([dataclasses.replace(cfg, method=m) for m in batch_methods] if batch_methods else [cfg])
    policy, trainer, engine = config_engine(cfgs, scenes=scenes)
    if gesture_encoding != "episode":
        ppo = dataclasses.replace(trainer.cfg, encode_per_episode=False)
        trainer = make_trainer(trainer.env, policy, ppo, run_config=trainer.run_config)
        engine = RunBatch(trainer, engine.seeds, env_args=engine.env_args, run_configs=engine.run_configs,
                          labels=engine.labels)
    return trainer.cfg, trainer, engine


def measure(cfg: TrainConfig, chunks: int, breakdown: bool = False, batch_methods=None,
            gesture_encoding: str = "episode", scenes=None, scenes_dir: str | None = None) -> dict:
    """One row; with ``batch_methods`` the runs of those methods train as one batch
    (``RunBatch``, one program) and ``sps_*`` count all of their env steps together."""
    ppo, trainer, engine = build(cfg, batch_methods, gesture_encoding, scenes)
    runs = engine.size
    t0 = time.perf_counter()
    ts = engine.init()
    jax.block_until_ready(ts)
    init_s = time.perf_counter() - t0
    compile_s = engine.compile(ts)
    ts, _ = engine.run_chunk(ts)  # warm-up (first execution)
    sps = []
    for _ in range(chunks):
        ts, rows = engine.run_chunk(ts)
        sps.append(sum(m["charts/SPS"] for m in rows))  # a batch: every run's rate, added up
    row = {}
    if breakdown and not batch_methods:
        # Rollout alone vs the whole update: the rest of a chunk is GAE + the PPO epochs.
        t_roll = rollout_seconds(trainer, jax.device_put(split_states(ts)[0]))
        t_update = ppo.steps_per_update / float(np.median(sps))
        row = {"rollout_sps": ppo.steps_per_update / t_roll, "rollout_s": t_roll,
               "learn_s": max(t_update - t_roll, 0.0)}
    if scenes_dir is not None:
        row |= {"scenes_dir": scenes_dir, "scene_version": read_manifest(scenes_dir).get("version")}
    return {**row, "num_envs": cfg.num_envs, "resolution": cfg.resolution, "num_steps": cfg.num_steps,
            "num_minibatches": cfg.num_minibatches, "updates_per_chunk": cfg.updates_per_chunk,
            "method": ",".join(batch_methods) if batch_methods else cfg.method, "runs": runs,
            "room_type": cfg.room_type, "gru_size": cfg.gru_size, "compute_dtype": cfg.compute_dtype,
            "cnn_impl": PolicyConfig(cnn_impl=cfg.cnn_impl).resolved_cnn_impl(),
            "image_encoder": cfg.image_encoder, "gesture_encoding": gesture_encoding,
            "ray_kernel": trainer_ray_kernel(cfg), "flip": cfg.flip, "init_s": init_s,
            "compile_s": compile_s, "sps_median": float(np.median(sps)), "sps_all": sps,
            "seconds_per_10M_steps": 1e7 / float(np.median(sps)),
            "peak_memory_gb": peak_memory_gb()}


def trainer_ray_kernel(cfg: TrainConfig) -> str:
    """The ray kernel the run's env casts with (``--ray-kernel auto`` resolved)."""
    return env_ray_kernel(cfg) or machine.default("ray_kernel")


def scene_sets(dirs, split: str, room_type: str) -> list:
    """[(dir or None, scene batch or None)]: the scene sets to measure (None: scenes_mjcf/, as
    ``gesjax.train`` loads it)."""
    if not dirs:
        return [(None, None)]
    try:
        return [(str(d), load_scenes(split, room_type, scenes_dir=d)) for d in dirs]
    except SceneError as e:
        raise errors.UserError(str(e)) from None


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--num-envs", type=flags.positive_int, nargs="+", default=[1024, 4096])
    p.add_argument("--resolution", type=flags.resolution, default=64)
    p.add_argument("--num-steps", type=flags.positive_int, default=128)
    p.add_argument("--chunks", type=flags.positive_int, default=3, help="timed chunks after the warm-up")
    p.add_argument("--updates-per-chunk", type=flags.positive_int, default=2)
    p.add_argument("--method", type=flags.method, default="referencing")
    p.add_argument("--room-type", type=flags.room_type, default="kitchen")
    p.add_argument("--gru-size", type=flags.positive_int, default=512)
    p.add_argument("--compute-dtype", nargs="+", default=["float32"],
                   help="policy compute dtype(s): float32 and/or bfloat16 (one row each)")
    p.add_argument("--cnn-impl", nargs="+", default=["auto"], choices=CNN_IMPLS,
                   help="CNN implementation(s): auto (as training runs), direct and/or space_to_depth "
                        "(one row each, named by the implementation it ran)")
    p.add_argument("--image-encoder", nargs="+", default=["separate"], choices=IMAGE_ENCODERS,
                   help="image encoder(s): separate RGB and depth CNNs (the original's) and/or one "
                        "RGB-D CNN (one row each)")
    p.add_argument("--ray-kernel", nargs="+", default=["auto"], choices=("auto", *RAY_KERNELS),
                   help="EnvConfig.ray_kernel value(s): the XLA caster and/or the Pallas kernel "
                        "(gesjax/sim/ray_kernel.py; with both, the pallas/xla ratio is reported; "
                        "default: the backend's)")
    p.add_argument("--num-minibatches", type=flags.positive_int, default=4)
    p.add_argument("--gesture-encoding", nargs="+", default=["episode"], choices=GESTURE_ENCODINGS,
                   help="the update encodes each episode's gesture once, or the shown one every step (one row each)")
    p.add_argument("--breakdown", action="store_true",
                   help="also time the rollout alone (the rest of an update is learning)")
    p.add_argument("--batch-methods", default="",
                   help="comma-separated methods: also a row of them trained as one batch (gesjax.train --methods)")
    p.add_argument("--scenes-dirs", nargs="+", default=[],
                   help="scene folders to train on side by side (e.g. results/v1/scenes_mjcf scenes_mjcf; "
                        "one row each, with the ratio to the first); default: scenes_mjcf/ as gesjax.train")
    p.add_argument("--out", default=str(RESULTS / "train_throughput"))
    args = p.parse_args(argv)
    batch = [m.strip() for m in args.batch_methods.split(",") if m.strip()]
    unknown = [m for m in batch if m not in METHODS]
    if unknown or len(batch) == 1:
        p.error(f"--batch-methods: expected two or more of {', '.join(METHODS)}, got {args.batch_methods!r}")
    impls = list(dict.fromkeys(PolicyConfig(cnn_impl=i).resolved_cnn_impl() for i in args.cnn_impl))
    sets = scene_sets(args.scenes_dirs, "train", args.room_type)
    rows = []
    for n in args.num_envs:
        for dtype in args.compute_dtype:
            for impl, images, encoding, kernel, methods, (scenes_dir, scenes) in itertools.product(
                    impls, args.image_encoder, args.gesture_encoding, args.ray_kernel,
                    [None] + ([batch] if batch else []), sets):
                cfg = train_config(n, args.resolution, args.num_steps, args.updates_per_chunk, args.method,
                                   args.room_type, args.gru_size, dtype, args.num_minibatches, impl,
                                   images, kernel)
                row = measure(cfg, args.chunks, args.breakdown, methods, encoding, scenes, scenes_dir)
                print(json.dumps(row), flush=True)
                rows.append(row)
                write(Path(args.out), rows, args)  # after every row: a cut-off run keeps what it measured


def write(out: Path, rows: list, args) -> None:
    result = {"device": device_name(), "backend": jax.default_backend(), "jax": jax.__version__,
              "python": platform.python_version(), "rows": rows}
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out.with_suffix(".json"), json.dumps(result, indent=2) + "\n")
    lines = [f"# Training throughput (recurrent PPO, {args.method}, {args.resolution}x{args.resolution} RGB-D)",
             "", f"Device: **{result['device']}** (jax {jax.__version__}). Steady state excludes compile.", "",
             "| num_envs | runs | scenes | dtype | CNN | images | gesture encoded per | ray kernel | minibatches "
             "| env steps/s | 10M steps in | rollout alone steps/s | learn s/update | compile (s) "
             "| peak GPU memory (GB) |",
             "|---:|---|---|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        mem = "–" if r["peak_memory_gb"] is None else f"{r['peak_memory_gb']:.1f}"
        roll = f"{r['rollout_sps']:,.0f}" if "rollout_sps" in r else "–"
        learn = f"{r['learn_s']:.2f}" if "learn_s" in r else "–"
        runs = "1" if r.get("runs", 1) == 1 else f"{r['runs']} ({r['method']})"
        scenes = "scenes_mjcf" if "scenes_dir" not in r else f"{r['scenes_dir']} (v{r['scene_version']})"
        lines.append(f"| {r['num_envs']} | {runs} | {scenes} | {r['compute_dtype']} | {r.get('cnn_impl', 'direct')} "
                     f"| {r.get('image_encoder', 'separate')} | {r.get('gesture_encoding', 'step')} "
                     f"| {r.get('ray_kernel', 'xla')} | {r['num_minibatches']} "
                     f"| {r['sps_median']:,.0f} | {r['seconds_per_10M_steps']:.0f} s | {roll} | {learn} "
                     f"| {r['compile_s']:.1f} | {mem} |")
    lines += (option_ratios(rows, "image_encoder", "rgbd", "separate")
              + option_ratios(rows, "gesture_encoding", "episode", "step")
              + option_ratios(rows, "ray_kernel", "pallas", "xla"))
    dirs = list(dict.fromkeys(r["scenes_dir"] for r in rows if "scenes_dir" in r))
    for d in dirs[1:]:
        lines += option_ratios(rows, "scenes_dir", d, dirs[0])
    write_text_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")


#: Row options, and their value in rows written before the option existed.
OPTIONS = {"num_envs": None, "compute_dtype": None, "cnn_impl": "direct", "image_encoder": "separate",
           "gesture_encoding": "step", "ray_kernel": "xla", "method": None, "scenes_dir": None}
GESTURE_ENCODINGS = ("episode", "step")


def option_ratios(rows: list, option: str, value: str, base: str) -> list[str]:
    """Markdown lines: env steps/s with ``option`` = ``value`` over ``option`` = ``base``, for
    each setting of the other options measured both ways in this run."""
    def setting(r):
        return tuple((k, r.get(k, d)) for k, d in OPTIONS.items() if k != option)

    based = {setting(r): r["sps_median"] for r in rows if r.get(option, OPTIONS[option]) == base}
    lines = [f"- {option} {value} / {base} at {', '.join(str(v) for _, v in key)}: "
             f"**{r['sps_median'] / based[key]:.2f}x** env steps/s"
             for r in rows if r.get(option, OPTIONS[option]) == value
             for key in [setting(r)] if key in based]
    return [""] + lines if lines else []


if __name__ == "__main__":
    sys.exit(errors.run(main))
