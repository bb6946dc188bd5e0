"""The size of the training programs: ops of the init and chunk programs as lowered (StableHLO)
and after XLA's optimisation (HLO instructions), and the process CPU seconds of each compile.

Op counts do not depend on how busy the machine is, unlike compile seconds, so they compare two
versions of the learner run at different times (e.g. before and after a change, on a CPU):
``--compare OLD.json`` puts an earlier run's row beside this one, with the ratios.
Writes results/<device>/train_program_size_<method>.{json,md} unless --out names a stem.

    python benchmarks/train_program_size.py --method referencing --out /tmp/before   # old commit
    python benchmarks/train_program_size.py --method referencing --compare /tmp/before.json
"""

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import jax

from gesjax import errors, flags
from gesjax.files import write_text_atomic
from gesjax.errors import UserError
from train_throughput import build, device_name

RESULTS = Path(__file__).resolve().parent / "results"
STABLEHLO_OP = re.compile(r"= \"?stablehlo\.")


def stablehlo_ops(text: str) -> int:
    return sum(1 for line in text.splitlines() if STABLEHLO_OP.search(line))


def hlo_instructions(text: str) -> int:
    return sum(1 for line in text.splitlines() if " = " in line)


def compiled(lowered):
    """(compiled, process CPU seconds of the compile)."""
    start = time.process_time()
    out = lowered.compile()
    return out, time.process_time() - start


def add_program_args(p: argparse.ArgumentParser) -> None:
    """The settings of the measured training program (a tiny one by default)."""
    p.add_argument("--method", type=flags.method, default="referencing")
    p.add_argument("--room-type", type=flags.room_type, default="kitchen")
    p.add_argument("--num-envs", type=flags.positive_int, default=8)
    p.add_argument("--resolution", type=flags.resolution, default=32)
    p.add_argument("--num-steps", type=flags.positive_int, default=16)
    p.add_argument("--gru-size", type=flags.positive_int, default=32)
    p.add_argument("--num-minibatches", type=flags.positive_int, default=2)


def program_trainer(args):
    """The trainer of ``add_program_args``' settings (one update a chunk, float32)."""
    _, trainer = build(args.num_envs, args.resolution, args.num_steps, 1, args.method, args.room_type,
                       args.gru_size, "float32", args.num_minibatches)
    return trainer


def measure(args) -> dict:
    trainer = program_trainer(args)
    key = jax.random.PRNGKey(0)
    init_lowered = trainer._init.lower(key)
    init, init_cpu = compiled(init_lowered)
    chunk_lowered = jax.jit(trainer.run_chunk, donate_argnums=0).lower(init(key))
    chunk, chunk_cpu = compiled(chunk_lowered)
    return {"init_stablehlo_ops": stablehlo_ops(init_lowered.as_text()),
            "init_hlo_instructions": hlo_instructions(init.as_text()),
            "init_compile_cpu_s": round(init_cpu, 1),
            "chunk_stablehlo_ops": stablehlo_ops(chunk_lowered.as_text()),
            "chunk_hlo_instructions": hlo_instructions(chunk.as_text()),
            "chunk_compile_cpu_s": round(chunk_cpu, 1)}


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.splitlines()[0])
    add_program_args(p)
    p.add_argument("--compare", type=Path, default=None,
                   help="an earlier run's JSON (same settings): its row goes first, with ratios")
    p.add_argument("--out", type=Path, default=None, help="output stem (default results/<device>/...)")
    args = p.parse_args(argv)
    row = {"method": args.method, "num_envs": args.num_envs, "resolution": args.resolution,
           "num_steps": args.num_steps, "gru_size": args.gru_size, "commit": git_commit(), **measure(args)}
    rows = [row]
    if args.compare is not None:
        before = json.loads(args.compare.read_text())["rows"][-1]
        settings = ("method", "num_envs", "resolution", "num_steps", "gru_size")
        if any(before[k] != row[k] for k in settings):
            raise UserError(f"--compare {args.compare}: its settings differ from this run's ({settings})")
        rows = [before, row]
    device = device_name()
    out = args.out or RESULTS / results_dir(device) / f"train_program_size_{args.method}"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out.with_suffix(".json"), json.dumps({"device": device, "jax": jax.__version__, "rows": rows},
                                                   indent=1) + "\n")
    write_text_atomic(out.with_suffix(".md"), markdown(rows, device))
    print(json.dumps(row))


COLUMNS = ("init_stablehlo_ops", "init_hlo_instructions", "init_compile_cpu_s",
           "chunk_stablehlo_ops", "chunk_hlo_instructions", "chunk_compile_cpu_s")


def results_dir(device: str) -> str:
    """results/ subfolder of a device: cpu, h100, h200 (else the name, lower case, no spaces)."""
    for name in ("H100", "H200"):
        if name in device:
            return name.lower()
    return device.lower().replace(" ", "_")


def markdown(rows: list, device: str) -> str:
    r = rows[-1]
    lines = [f"# Training program size ({r['method']}, {r['num_envs']} envs, {r['resolution']}x{r['resolution']}, "
             f"GRU {r['gru_size']}, {r['num_steps']} steps)", "",
             f"Device: **{device}** (jax {jax.__version__}); compile seconds are process CPU time.", "",
             "| commit | " + " | ".join(COLUMNS) + " |", "|---|" + "---:|" * len(COLUMNS)]
    lines += ["| " + " | ".join(str(x[c]) for c in ("commit",) + COLUMNS) + " |" for x in rows]
    if len(rows) == 2:
        ratio = [f"{rows[1][c] / rows[0][c]:.2f}x" if rows[0][c] else "-" for c in COLUMNS]
        lines.append("| ratio | " + " | ".join(ratio) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(errors.run(main))
