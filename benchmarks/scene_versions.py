"""Env steps/s on two scene sets side by side in one run (e.g. version 1 against version 2),
through the ray kernel and physics that ``gesjax.train`` would use with the same flags.

    python benchmarks/scene_versions.py --scenes-dirs results/v1/scenes_mjcf scenes_mjcf \
        --num-envs 4096 --resolutions 64 224

Each row names its scene set's manifest version, its live world geoms (the most of any scene)
and its compile time apart from the steady rate; ``ratio`` is each set's rate over the first
set's at the same size. Results: ``benchmarks/results/scene_versions_<device>.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from env_throughput import device_name, measure_jax  # noqa: E402

from gesjax.errors import UserError, run  # noqa: E402
from gesjax.files import write_json_atomic, write_text_atomic  # noqa: E402
from gesjax.scenes import SceneError, load_scenes  # noqa: E402
from gesjax.scenes.loader import read_manifest  # noqa: E402
from gesjax.sim import EnvConfig, GesThorEnv  # noqa: E402
from gesjax.sim.camera import check_resolution  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def live_geoms(scenes) -> int:
    """The most world geoms any scene of the batch shows (not parked below the floor)."""
    world = np.asarray(scenes.mj_model.geom_bodyid) == 0
    pos = np.asarray(scenes.geom_fields["geom_pos"])
    return int((world[None] & (pos[..., 2] > -10.0)).sum(axis=1).max())


def measure(dirs, num_envs, resolutions, room_type, split, steps, repeats):
    rows = []
    sets = []
    for d in dirs:
        try:
            version = read_manifest(d).get("version")
            scenes = load_scenes(split, room_type, scenes_dir=d)
        except SceneError as e:
            raise UserError(str(e)) from None
        sets.append((str(d), version, scenes))
    for res in resolutions:
        for n in num_envs:
            first = None
            for d, version, scenes in sets:
                cfg = EnvConfig(room_type=room_type, split=split, num_envs=n, resolution=res)
                r = measure_jax(GesThorEnv, cfg, steps, repeats, scenes)
                first = first or r["steps_per_s"]
                row = {"scenes_dir": d, "scene_version": version, "live_geoms": live_geoms(scenes),
                       **r, "ratio": r["steps_per_s"] / first}
                rows.append(row)
                print(json.dumps(row), flush=True)
    return rows


def markdown(rows, device) -> str:
    lines = [f"# Env steps/s by scene set ({device})", "",
             "Same run, same flags; the default ray kernel and planar physics; random actions.", "",
             "| scenes | version | live geoms | envs | resolution | env steps/s | ratio | compile s |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| `{r['scenes_dir']}` | {r['scene_version']} | {r['live_geoms']} | "
                     f"{r['num_envs']} | {r['resolution']} | {r['steps_per_s']:,.0f} | "
                     f"{r['ratio']:.2f} | {r['compile_s']:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks/scene_versions.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes-dirs", type=Path, nargs="+", required=True)
    p.add_argument("--num-envs", type=int, nargs="+", default=[4096])
    p.add_argument("--resolutions", type=int, nargs="+", default=[64])
    p.add_argument("--room-type", default="all")
    p.add_argument("--split", default="train")
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out-dir", type=Path, default=RESULTS)
    a = p.parse_args(argv)
    for n in a.num_envs:
        if n < 1:
            raise UserError(f"--num-envs must be >= 1, got {n}")
    for res in a.resolutions:
        try:
            check_resolution(res)
        except (TypeError, ValueError) as e:
            raise UserError(f"--resolutions: {e}") from None
    if a.steps < 1 or a.repeats < 1:
        raise UserError("--steps and --repeats must be >= 1")
    rows = measure(a.scenes_dirs, a.num_envs, a.resolutions, a.room_type, a.split, a.steps,
                   a.repeats)
    device = device_name()
    slug = "".join(c if c.isalnum() else "_" for c in device.lower())
    out = {"device": device, "jax": jax.__version__, "room_type": a.room_type, "split": a.split,
           "steps": a.steps, "rows": rows}
    a.out_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(a.out_dir / f"scene_versions_{slug}.json", out)
    write_text_atomic(a.out_dir / f"scene_versions_{slug}.md", markdown(rows, device))
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
