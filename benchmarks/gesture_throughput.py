"""Gestures synthesized per second (referencing and intervention), jit + vmap, one device.

    python benchmarks/gesture_throughput.py                 # batch 4096 (the GPU goal: >= 1M/s)
    python benchmarks/gesture_throughput.py --batch 256     # the CPU figure

Compile time is reported apart; steady-state rates are the median (and best) over repeats,
each call ending in ``block_until_ready``. Writes JSON + markdown to benchmarks/results/.
"""

from __future__ import annotations

import argparse
import sys
import json
import platform
import statistics
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from gesjax import errors, flags
from gesjax.files import write_text_atomic
from gesjax.gestures import intervention, load_personas, reference

RESULTS = Path(__file__).resolve().parent / "results"


def _inputs(batch: int, seed: int):
    rng = np.random.default_rng(seed)
    bearing = rng.uniform(-np.pi / 2, np.pi / 2, batch)
    dist = rng.uniform(1.0, 5.0, batch)
    target = np.stack([dist * np.cos(bearing), dist * np.sin(bearing), rng.uniform(0.2, 2.0, batch)], 1)
    return (jax.random.split(jax.random.key(seed), batch),
            jnp.asarray(rng.integers(0, 16, batch), jnp.int32),
            jnp.asarray(target, jnp.float32),
            jnp.asarray(rng.integers(0, 10, batch), jnp.int32))


def _measure(fn, args, repeats: int) -> dict:
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - t0
    compiled(*args).block_until_ready()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        compiled(*args).block_until_ready()
        times.append(time.perf_counter() - t0)
    batch = args[0].shape[0]
    return {"compile_s": round(compile_s, 3),
            "median_call_s": statistics.median(times),
            "gestures_per_s": batch / statistics.median(times),
            "best_gestures_per_s": batch / min(times)}


def main(argv=None) -> None:
    parser = errors.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch", type=flags.positive_int, default=4096)
    parser.add_argument("--repeats", type=flags.positive_int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tag", default=None, help="result file suffix (default: the platform)")
    args = parser.parse_args(argv)

    personas = load_personas("train")
    pick = lambda i: jax.tree.map(lambda x: x[i], personas)
    keys, pid, target, gid = _inputs(args.batch, args.seed)
    ref = jax.vmap(lambda k, i, t: reference(k, pick(i), t))
    itv = jax.vmap(lambda k, i, g: intervention(k, pick(i), g))
    device = jax.devices()[0]
    result = {
        "device": f"{device.platform}:{device.device_kind}",
        "platform": device.platform,
        "host": platform.node(),
        "cpu_count": __import__("os").cpu_count(),
        "jax": jax.__version__,
        "batch": args.batch,
        "repeats": args.repeats,
        "reference": _measure(ref, (keys, pid, target), args.repeats),
        "intervention": _measure(itv, (keys, pid, gid), args.repeats),
    }
    tag = args.tag or device.platform
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_text_atomic((RESULTS / f"gesture_throughput_{tag}.json"), json.dumps(result, indent=2) + "\n")
    lines = [f"# Gesture synthesis throughput ({result['device']}, batch {args.batch})", "",
             f"jax {result['jax']}, {args.repeats} timed calls after compilation; "
             "each call synthesizes `batch` gestures of 100 x 95 and blocks until ready.", "",
             "| gesture | compile (s) | median gestures/s | best gestures/s |",
             "| --- | ---: | ---: | ---: |"]
    for name in ("reference", "intervention"):
        r = result[name]
        lines.append(f"| {name} | {r['compile_s']:.2f} | {r['gestures_per_s']:,.0f} | "
                     f"{r['best_gestures_per_s']:,.0f} |")
    write_text_atomic((RESULTS / f"gesture_throughput_{tag}.md"), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(errors.run(main))
