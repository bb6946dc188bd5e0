"""Time to quality: wall-clock seconds from the start of ``python -m gesjax.train`` until the
validation SR@1 first reaches each target, for a list of training configurations.

Each configuration trains in its own subprocess of ``python -m gesjax.train`` (a cold compile
unless JAX's compilation cache already holds the program, as a user meets it; ``--fresh-cache``
gives each an empty cache) with validation evaluations every ``--eval-every-steps`` env steps
(one device call over the fixed val episodes), and stops at its last target or at
``--max-seconds``. The seconds are the train command's own (``time/wall_s`` of its metrics rows:
since its process started, before Python imported anything), so they include imports, env
building, the compiles (reported apart: the chunk's and the evaluation's), the evaluations and
the checkpoints written at each; ``train s`` leaves the evaluations' seconds out.

    python benchmarks/time_to_quality.py --configs e4096_t32 e4096_t32_tuned e16384_t32_sqrt
    python benchmarks/time_to_quality.py --configs "mine: --num-envs 2048 --num-steps 64" --max-seconds 300
    # a CPU smoke run (any flag this script does not know goes to every gesjax.train command):
    python benchmarks/time_to_quality.py --configs "cpu16x16: --num-envs 16 --num-steps 16" --room-type kitchen \\
        --resolution 32 --total-steps 20000 --eval-episodes-per-scene 4 --eval-every-steps 2048 \\
        --max-seconds 240 --targets 0.05,0.1 --out benchmarks/results/cpu/time_to_quality_smoke

Writes ``results/<device>/time_to_quality.{json,md}`` (``--out`` names another stem) after every
configuration, and ``.png`` (SR@1 against wall-clock seconds) where matplotlib is installed.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# The command only parses and checks flags: it must not take the GPU the trainings need.
CHILD_PLATFORMS = os.environ.get("JAX_PLATFORMS")
if __name__ == "__main__":
    os.environ["JAX_PLATFORMS"] = "cpu"

import numpy as np  # noqa: E402

from gesjax import REPO_ROOT, errors  # noqa: E402
from gesjax.errors import UserError  # noqa: E402
from gesjax.experiment import parse_train_args, ppo_config, resolve_defaults, validate  # noqa: E402
from gesjax.files import write_text_atomic  # noqa: E402
from train_program_size import results_dir  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

#: Named configurations (flags of gesjax.train on top of the GPU defaults: 1024 envs x 128
#: steps, 4 epochs x 4 minibatches, separate RGB and depth CNNs, GRU 512, 64x64, float32). A
#: minibatch holds envs x steps / minibatches env steps; --lr-scaling sqrt scales --lr by the
#: square root of that over 32,768 (the default's).
CONFIGS = {
    "e1024_t128": "",
    "e1024_t32": "--num-envs 1024 --num-steps 32",
    "e4096_t128": "--num-envs 4096",
    "e4096_t128_sqrt": "--num-envs 4096 --lr-scaling sqrt --norm-values",
    "e4096_t128_mb16": "--num-envs 4096 --num-minibatches 16",
    "e4096_t32": "--num-envs 4096 --num-steps 32",
    "e4096_t32_tuned": "--num-envs 4096 --num-steps 32 --lr-schedule cosine --lr-warmup 2 --norm-values",
    "e4096_t32_e2": "--num-envs 4096 --num-steps 32 --num-epochs 2",
    "e4096_t32_bf16": "--num-envs 4096 --num-steps 32 --compute-dtype bfloat16",
    "e4096_t32_rgbd": "--num-envs 4096 --num-steps 32 --image-encoder rgbd",
    "e16384_t32_sqrt": "--num-envs 16384 --num-steps 32 --lr-scaling sqrt --norm-values",
    "e16384_t16_mb8": "--num-envs 16384 --num-steps 16 --num-minibatches 8 --norm-values",
    "e16384_t32_rgbd_sqrt": "--num-envs 16384 --num-steps 32 --image-encoder rgbd --lr-scaling sqrt --norm-values",
}
#: gesjax.train flags of every configuration unless the command line or the configuration
#: gives its own: the kitchen with referencing, 50 val episodes a scene (250 in all).
BASE_FLAGS = ["--room-type", "kitchen", "--method", "referencing", "--eval-episodes-per-scene", "50"]
#: Seconds between looks at a running training's metrics.
POLL_S = 0.5


@dataclasses.dataclass
class Config:
    name: str
    flags: list[str]


def parse_config(text: str) -> Config:
    """A built-in name, or ``name: flags`` (flags of gesjax.train)."""
    if ":" not in text:
        if text not in CONFIGS:
            raise UserError(f"--configs: unknown configuration {text!r}; give one of {', '.join(CONFIGS)} "
                            "or 'name: --flag value ...'")
        return Config(text, shlex.split(CONFIGS[text]))
    name, flags = text.split(":", 1)
    name = name.strip()
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise UserError(f"--configs {text!r}: a configuration's name takes letters, digits, - and _")
    return Config(name, shlex.split(flags))


def parse_targets(text: str) -> list[float]:
    try:
        targets = sorted(float(t) for t in text.split(","))
    except ValueError:
        raise UserError(f"--targets: expected fractions such as 0.35,0.4, got {text!r}") from None
    if not targets or not all(0 < t <= 1 for t in targets):
        raise UserError(f"--targets: every target is a fraction in (0, 1], got {text!r}")
    return targets


def flag_names(argv: list[str]) -> set[str]:
    """The flags an argument list gives, in either form (``--flag value``, ``--flag=value``)."""
    return {f.split("=")[0] for f in argv if f.startswith("--")}


def common_flags(train_flags: list[str]) -> list[str]:
    """BASE_FLAGS (flag-value pairs) without those ``train_flags`` give, then ``train_flags``."""
    given = flag_names(train_flags)
    pairs = zip(BASE_FLAGS[::2], BASE_FLAGS[1::2])
    return [x for flag, value in pairs if flag not in given for x in (flag, value)] + list(train_flags)


def training_argv(config: Config, train_flags: list[str], backend: str, eval_every_steps: int) -> tuple[list, object]:
    """(gesjax.train's flags for ``config``, its resolved TrainConfig): ``common_flags``, then
    the configuration's (a later flag wins), then
    --eval-every in chunks of the resolved run (unless one of them gives it). Checked as
    gesjax.train checks them, so a bad configuration stops here, before anything runs."""
    argv = common_flags(train_flags) + config.flags
    cfg = resolve_defaults(parse_train_args(argv), backend)
    if "--eval-every" not in flag_names(argv):
        chunk = cfg.num_envs * cfg.num_steps * cfg.updates_per_chunk
        argv = argv + ["--eval-every", str(max(1, round(eval_every_steps / chunk)))]
        cfg = resolve_defaults(parse_train_args(argv), backend)
    try:
        validate(cfg)
    except UserError as e:
        raise UserError(f"--configs {config.name}: {e}") from None
    if not cfg.eval_episodes_per_scene or not cfg.eval_every:
        raise UserError(f"--configs {config.name}: needs validation evaluations (--eval-episodes-per-scene "
                        "and --eval-every > 0)")
    return argv, cfg


def device_name() -> str:
    """The GPU's name (nvidia-smi), else the CPU's."""
    if shutil.which("nvidia-smi"):
        done = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
                              capture_output=True, text=True)
        if done.returncode == 0 and done.stdout.strip():
            return done.stdout.strip().splitlines()[0]
    return f"cpu ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)"


def read_rows(path: Path, skip: int) -> list[dict]:
    """The complete rows of a metrics.jsonl after its first ``skip`` (a line still being
    written is left for the next look)."""
    if not path.is_file():
        return []
    lines = path.read_text().split("\n")[:-1]   # the last piece has no newline yet
    return [json.loads(line) for line in lines[skip:] if line.strip()]


def stop(proc: subprocess.Popen) -> None:
    """End the training (its own process group, which this script started)."""
    if proc.poll() is not None:
        return
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def train_until(config: Config, argv: list[str], run_dir: Path, targets: list[float], max_seconds: float,
                cache_dir: Path | None, first_chunk_only: bool = False) -> dict:
    """Run one configuration's training to its last target (or its end, or ``max_seconds``;
    with ``first_chunk_only``, to its first chunk's metrics row) and return its measurements."""
    env = {k: v for k, v in os.environ.items() if k != "JAX_PLATFORMS"}
    if CHILD_PLATFORMS is not None:
        env["JAX_PLATFORMS"] = CHILD_PLATFORMS
    if cache_dir is not None:
        env["GESJAX_CACHE_DIR"] = str(cache_dir)
    env["PYTHONUNBUFFERED"] = "1"
    command = [sys.executable, "-m", "gesjax.train", *argv, "--run-dir", str(run_dir)]
    log_path = run_dir.parent / f"{run_dir.name}.log"
    rows, reason = [], "finished"
    start = time.time()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, cwd=REPO_ROOT, env=env,
                                start_new_session=True)
        try:
            while True:
                rows += read_rows(run_dir / "metrics.jsonl", len(rows))
                sr = [r[k] for r in rows for k in r if k.endswith("_SR@1")]
                if sr and max(sr) >= 100 * targets[-1]:
                    reason = "target"
                    break
                if first_chunk_only and any("losses/loss" in r for r in rows):
                    reason = "first chunk"
                    break
                if proc.poll() is not None:
                    reason = "finished" if proc.returncode == 0 else f"failed (exit {proc.returncode})"
                    break
                if time.time() - start > max_seconds:
                    reason = "max_seconds"
                    break
                time.sleep(POLL_S)
        finally:
            stop(proc)
    rows += read_rows(run_dir / "metrics.jsonl", len(rows))
    tail = log_path.read_text().splitlines()[-5:]
    return {"name": config.name, "flags": config.flags, "argv": argv, "stopped": reason,
            "command_s": time.time() - start, **summarise(rows, targets), "log_tail": tail}


def summarise(rows: list[dict], targets: list[float]) -> dict:
    """Compile seconds, the first evaluation at or above each target (seconds, env steps,
    seconds spent evaluating until then), the curve, and the chunks' env steps/s."""
    chunks = [r for r in rows if "losses/loss" in r]
    evals = [r for r in rows if any(k.endswith("_SR@1") for k in r)]
    sr_key = next((k for r in evals for k in r if k.endswith("_SR@1")), None)
    curve = [{"wall_s": r["time/wall_s"], "step": r["step"], "sr1": r[sr_key],
              "spl1": r[sr_key.replace("_SR@1", "_SPL@1")], "eval_s": r["time/eval_s"]} for r in evals]
    reached = {}
    for t in targets:
        hit = next((i for i, c in enumerate(curve) if c["sr1"] >= 100 * t), None)
        if hit is None:
            reached[f"{t:g}"] = None
            continue
        spent = sum(c["eval_s"] for c in curve[:hit + 1])
        reached[f"{t:g}"] = {"wall_s": curve[hit]["wall_s"], "step": curve[hit]["step"], "eval_s": spent,
                             "train_s": curve[hit]["wall_s"] - spent}
    sps = [r["charts/SPS"] for r in chunks]
    return {"compile_s": chunks[0]["time/compile_s"] if chunks else None,
            "train_start_s": chunks[0].get("time/train_start_s") if chunks else None,
            "eval_compile_s": evals[0]["time/eval_compile_s"] if evals else None,
            "first_chunk_wall_s": chunks[0]["time/wall_s"] if chunks else None,
            "steps_per_s": float(np.median(sps)) if sps else None,
            "env_steps": chunks[-1]["step"] if chunks else 0,
            "eval_every_steps": curve[1]["step"] - curve[0]["step"] if len(curve) > 1 else None,
            "eval_s_median": float(np.median([c["eval_s"] for c in curve])) if curve else None,
            "final_sr1": curve[-1]["sr1"] if curve else None,
            "best_sr1": max(c["sr1"] for c in curve) if curve else None,
            "reached": reached, "curve": curve}


def learner_summary(cfg) -> dict:
    """What the resolved run is: its shapes and its learner."""
    ppo = ppo_config(cfg)
    return {"num_envs": cfg.num_envs, "num_steps": cfg.num_steps, "num_minibatches": cfg.num_minibatches,
            "num_epochs": cfg.num_epochs, "minibatch_samples": ppo.minibatch_samples, "updates": ppo.num_updates,
            "peak_lr": ppo.peak_lr, "lr_schedule": cfg.lr_schedule, "norm_values": cfg.norm_values,
            "image_encoder": cfg.image_encoder, "compute_dtype": cfg.compute_dtype, "resolution": cfg.resolution,
            "total_steps": cfg.total_steps, "eval_episodes_per_scene": cfg.eval_episodes_per_scene}


def fmt(x, spec="{:.0f}") -> str:
    return "–" if x is None else spec.format(x)


def to_markdown(result: dict) -> str:
    targets = result["targets"]
    lines = [f"# Time to quality: validation SR@1 of {result['room_type']} / {result['method']}", "",
             f"Device: **{result['device']}**. Seconds since `python -m gesjax.train` started (imports, "
             "compiles, evaluations and their checkpoints included; `train s` leaves the evaluations out); "
             f"each configuration stopped at SR@1 {100 * targets[-1]:g}% or after {result['max_seconds']:g} s. "
             f"Compilation cache: {result['compilation_cache']}.",
             f"Every configuration: `{' '.join(result['common_flags'])}`. `first chunk at`: the first chunk's "
             "end (imports, env building, the first state, both compiles and the chunk itself). `warm start`: "
             "when a second command with the same shapes began training, its programs loaded from the "
             "compilation cache the first one filled (– where not measured).", "",
             "| config | envs x steps / minibatches, epochs | peak lr | compile s (eval) | first chunk at s "
             "| training from s (warm start) "
             + "".join(f"| s to {100 * t:g}% (train s) | env steps at {100 * t:g}% " for t in targets)
             + "| final SR@1 | best SR@1 | env steps/s | eval s | stopped |",
             "|---|---|---:|---:|---:|---:|" + "---:|---:|" * len(targets) + "---:|---:|---:|---:|---|"]
    for r in result["rows"]:
        s = r["learner"]
        shape = f"{s['num_envs']} x {s['num_steps']} / {s['num_minibatches']}, {s['num_epochs']}"
        cells = [f"`{r['name']}`", shape, f"{s['peak_lr']:.3g}",
                 f"{fmt(r['compile_s'])} ({fmt(r['eval_compile_s'])})", fmt(r["first_chunk_wall_s"]),
                 f"{fmt(r.get('train_start_s'), '{:.1f}')} ({fmt((r.get('warm') or {}).get('train_start_s'), '{:.1f}')})"]
        for t in targets:
            hit = r["reached"].get(f"{t:g}")
            cells += ["–", "–"] if hit is None else [f"{hit['wall_s']:.0f} ({hit['train_s']:.0f})",
                                                      f"{hit['step']:,d}"]
        cells += [fmt(r["final_sr1"], "{:.1f}"), fmt(r["best_sr1"], "{:.1f}"), fmt(r["steps_per_s"], "{:,.0f}"),
                  fmt(r["eval_s_median"], "{:.2f}"), r["stopped"]]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Flags of each configuration (on top of the common ones):", ""]
    lines += [f"- `{r['name']}`: `{' '.join(r['flags']) or '(the defaults)'}`" for r in result["rows"]]
    return "\n".join(lines) + "\n"


def plot(result: dict, path: Path) -> bool:
    """SR@1 against wall-clock seconds, one line per configuration; False without matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for r in result["rows"]:
        if r["curve"]:
            ax.plot([c["wall_s"] for c in r["curve"]], [c["sr1"] for c in r["curve"]], marker=".", label=r["name"])
    for t in result["targets"]:
        ax.axhline(100 * t, color="grey", linestyle=":", linewidth=0.8)
    ax.set_xlim(left=0)
    ax.set_xlabel("seconds since the train command started")
    ax.set_ylabel("validation SR@1 (%)")
    ax.set_title(f"{result['room_type']} / {result['method']}, {result['device']}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def write(out: Path, result: dict, draw: bool) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out.with_suffix(".json"), json.dumps(result, indent=1) + "\n")
    write_text_atomic(out.with_suffix(".md"), to_markdown(result))
    if draw:
        plot(result, out.with_suffix(".png"))


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False,  # --eval-every is train's
                              epilog="Any other flag goes to every gesjax.train command (e.g. --total-steps "
                                     "10000000 --seed 2).")
    p.add_argument("--configs", nargs="+", default=["e4096_t32"],
                   help=f"built-in names ({', '.join(CONFIGS)}) or 'name: --flag value ...'")
    p.add_argument("--targets", default="0.35,0.4", help="validation SR@1 targets, fractions")
    p.add_argument("--max-seconds", type=float, default=300.0, help="stop a configuration after this long")
    p.add_argument("--eval-every-steps", type=int, default=1_048_576,
                   help="env steps between validation evaluations (rounded to whole chunks)")
    p.add_argument("--fresh-cache", action="store_true",
                   help="each configuration compiles into an empty compilation cache (cold, as a new machine)")
    p.add_argument("--warm-start", action="store_true",
                   help="after each configuration, run its command again to its first chunk on the compilation "
                        "cache the first filled, and report when it began training")
    p.add_argument("--backend", choices=("gpu", "cpu"), default="gpu" if shutil.which("nvidia-smi") else "cpu",
                   help="whose machine defaults the runs take (default: gpu where nvidia-smi is found)")
    p.add_argument("--work-dir", type=Path, default=None, help="where the runs go (default: a temporary folder)")
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--out", type=Path, default=None, help="output stem (default results/<device>/time_to_quality)")
    args, train_flags = p.parse_known_args(argv)
    targets = parse_targets(args.targets)
    if args.max_seconds <= 0 or args.eval_every_steps < 1:
        raise UserError("--max-seconds and --eval-every-steps must be > 0")
    configs = [parse_config(c) for c in args.configs]
    if len({c.name for c in configs}) < len(configs):
        raise UserError(f"--configs: the names repeat ({', '.join(c.name for c in configs)})")
    planned = [training_argv(c, train_flags, args.backend, args.eval_every_steps) for c in configs]
    device = device_name()
    out = args.out or RESULTS / results_dir(device.split(" (")[0]) / "time_to_quality"
    work = Path(args.work_dir or tempfile.mkdtemp(prefix="time_to_quality_"))
    work.mkdir(parents=True, exist_ok=True)
    head = planned[0][1]
    result = {"device": device, "backend": args.backend, "room_type": head.room_type, "method": head.method,
              "targets": targets, "max_seconds": args.max_seconds, "common_flags": common_flags(train_flags),
              "compilation_cache": "empty for each configuration" if args.fresh_cache else "the user's (warm where it "
                                   "holds a configuration's programs)",
              "python": platform.python_version(), "rows": []}
    for config, (train_argv, cfg) in zip(configs, planned):
        run_dir = work / config.name
        shutil.rmtree(run_dir, ignore_errors=True)
        cache = Path(tempfile.mkdtemp(prefix="jaxcache_", dir=work)) if args.fresh_cache else None
        print(f"{config.name}: python -m gesjax.train {' '.join(train_argv)}", flush=True)
        row = {**train_until(config, train_argv, run_dir, targets, args.max_seconds, cache),
               "learner": learner_summary(cfg)}
        if args.warm_start:
            warm_dir = work / f"{config.name}_warm"
            shutil.rmtree(warm_dir, ignore_errors=True)
            warm = train_until(config, train_argv, warm_dir, targets, args.max_seconds, cache, first_chunk_only=True)
            row["warm"] = {k: warm[k] for k in ("train_start_s", "compile_s", "eval_compile_s", "first_chunk_wall_s",
                                                "stopped")}
        result["rows"].append(row)
        print(json.dumps({k: v for k, v in row.items() if k not in ("curve", "log_tail")}), flush=True)
        write(out, result, not args.no_plot)   # after every configuration: a cut-off keeps what it measured
        if cache is not None:
            shutil.rmtree(cache, ignore_errors=True)
    if args.work_dir is None:
        shutil.rmtree(work, ignore_errors=True)
    print(to_markdown(result))


if __name__ == "__main__":
    sys.exit(errors.run(main))
