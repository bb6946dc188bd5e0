"""Benchmark: load all 120 scenes into one batched SceneBatch on the CPU.

Times the whole ``load_scenes`` (MJCF compile, shared-structure check, nav grids, success
sets, geodesic fields, stacking), the MJCF compile alone, and ``stacked_model()``
(``mjx.put_model`` + stacking). Writes benchmarks/results/scene_loading.{json,md}.

    python benchmarks/scene_loading.py [--repeats 3]
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))    # run from a checkout

from gesjax import errors, flags  # noqa: E402
from gesjax.files import write_text_atomic  # noqa: E402


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv=None) -> dict:
    p = errors.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=flags.positive_int, default=3)
    args = p.parse_args(argv)

    import jax
    import mujoco

    from gesjax import SCENES_DIR
    from gesjax.scenes import load_scenes
    from gesjax.scenes.build import all_scene_names

    names = all_scene_names()
    full, compile_only = [], []
    batch = None
    for _ in range(args.repeats):
        t = time.perf_counter()
        batch = load_scenes(names=names)
        full.append(time.perf_counter() - t)
        t = time.perf_counter()
        for n in names:
            mujoco.MjModel.from_xml_path(str(SCENES_DIR / f"{n}.xml"))
        compile_only.append(time.perf_counter() - t)
    t = time.perf_counter()
    model, _ = batch.stacked_model()
    jax.block_until_ready(model.geom_pos)
    stack_s = time.perf_counter() - t
    splits = {}
    for split in ("train", "val", "test"):
        t = time.perf_counter()
        b = load_scenes(split, "all")
        splits[split] = {"scenes": len(b.names), "seconds": round(time.perf_counter() - t, 3)}

    result = {
        "benchmark": "scene_loading",
        "what": "load_scenes(names=all 120) -> SceneBatch (numpy), then stacked_model()",
        "scenes": len(batch.names),
        "ngeom": int(batch.mj_model.ngeom),
        "max_instances": int(batch.target_valid.shape[1]),
        "grid": list(batch.navigable.shape[1:]),
        "load_all_seconds": {"min": round(min(full), 3), "median": round(statistics.median(full), 3),
                             "runs": [round(x, 3) for x in full]},
        "mjcf_compile_only_seconds": round(min(compile_only), 3),
        "nav_and_checks_seconds": round(min(full) - min(compile_only), 3),
        "stacked_model_seconds": round(stack_s, 3),
        "per_split_all_rooms": splits,
        "target_seconds": 30.0,
        "machine": {"cpu": _cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
                    "mujoco": mujoco.__version__, "jax": jax.__version__,
                    "jax_backend": jax.default_backend()},
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_text_atomic((RESULTS / "scene_loading.json"), json.dumps(result, indent=1) + "\n")
    md = [
        "# Scene loading (CPU)",
        "",
        f"Machine: {result['machine']['cpu']}, {result['machine']['cores']} cores, "
        f"Python {result['machine']['python']}, MuJoCo {result['machine']['mujoco']}, "
        f"JAX {result['machine']['jax']} ({result['machine']['jax_backend']}).",
        "",
        "| what | seconds |",
        "| --- | --- |",
        f"| load all {result['scenes']} scenes into one SceneBatch (min of {args.repeats}) | "
        f"{result['load_all_seconds']['min']} |",
        f"| of which MJCF compile (plain MuJoCo) | {result['mjcf_compile_only_seconds']} |",
        f"| of which structure checks, nav grids, success sets, geodesics, stacking | "
        f"{result['nav_and_checks_seconds']} |",
        f"| `stacked_model()` (mjx.put_model + stacked fields) | {result['stacked_model_seconds']} |",
    ]
    for split, v in splits.items():
        md.append(f"| load_scenes('{split}', 'all'): {v['scenes']} scenes | {v['seconds']} |")
    md += ["", f"Target: < {result['target_seconds']:.0f} s for all 120. Shared structure: "
           f"{result['ngeom']} geoms per scene, up to {result['max_instances']} target instances, "
           f"nav grids padded to {result['grid'][0]} x {result['grid'][1]} cells.", ""]
    write_text_atomic((RESULTS / "scene_loading.md"), "\n".join(md))
    print("\n".join(md))
    return result


if __name__ == "__main__":
    sys.exit(errors.run(main))
