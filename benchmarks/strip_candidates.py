"""How many geoms each strip of an image can show: what strip culling's budgets must hold.

For fresh episodes of a split (the agent at its start pose, the human in the room), counts per
image strip the geoms of each group whose bounding sphere meets the strip's view pyramid
(``StripCuller.candidate_counts``), against the group's plan width (its most geoms in one
scene). For each cull fraction it reports the share of strips that overflow the budget and are
cast again against all geoms: a culled image's per-pixel work follows the budgets, and the
recast strips add to it. No timing, so it runs on any backend and gives the same numbers.

    python benchmarks/strip_candidates.py [--resolutions 64 224] [--episodes 512]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))    # run from a checkout

from gesjax import errors, flags  # noqa: E402
from gesjax.files import write_text_atomic  # noqa: E402

FRACTIONS = (0.2, 0.25, 0.3, 0.35, 0.5)


def strip_counts(env, episodes: int, seed: int) -> dict:
    """{group: int[episodes, strips]} candidate counts over fresh episodes of ``env``."""
    import jax

    from gesjax.sim import physics
    from gesjax.sim.culling import StripCuller

    keys = env.renderer.keys
    culler = keys if isinstance(keys, StripCuller) else StripCuller(env.caster, env.plan, 1.0)
    _, states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(seed), episodes))
    geom, plan = jax.jit(jax.vmap(env.view))(states)[:2]
    yaw = physics.heading_angle(states.heading)
    counts = jax.jit(jax.vmap(culler.candidate_counts, in_axes=(0, 0, 0, 0, None, 0)),
                     static_argnums=4)(geom, states.xy[:, 0], states.xy[:, 1], yaw,
                                       env.cfg.resolution, plan)
    return {g: np.asarray(c) for g, c in counts.items()}


def summarise(counts: dict, widths: dict, budgets: dict) -> dict:
    """Per group: width, mean/p99/max count and overflow share per cull fraction; and per
    fraction the share of strips recast (any group over its budget). ``budgets``: {fraction:
    StripCuller.budget}."""
    recast = {}
    for f, budget in budgets.items():
        over = np.zeros(next(iter(counts.values())).shape, bool)
        for g, c in counts.items():
            over |= c > budget[g]
        recast[str(f)] = float(over.mean())
    groups = {g: {"width": widths[g], "mean": float(c.mean()), "p99": float(np.percentile(c, 99)),
                  "max": int(c.max()),
                  "overflow": {str(f): float(np.mean(c > b[g])) for f, b in budgets.items()}}
              for g, c in counts.items()}
    return {"groups": groups, "recast_share": recast}


def markdown(results: dict) -> str:
    fr = results["fractions"]
    lines = [f"# Strip culling candidates ({results['scenes']}, {results['episodes']} fresh episodes, "
             f"strips of {results['strip_width']} columns)", ""]
    for res, r in results["by_resolution"].items():
        lines += [f"## {res}×{res}", "",
                  "| group | plan width | mean | p99 | max | " + " | ".join(f"over at {f}" for f in fr) + " |",
                  "|---|---:|---:|---:|---:|" + "---:|" * len(fr)]
        for g, s in r["groups"].items():
            lines.append(f"| {g} | {s['width']} | {s['mean']:.1f} | {s['p99']:.0f} | {s['max']} | "
                         + " | ".join(f"{100 * s['overflow'][str(f)]:.1f}%" for f in fr) + " |")
        lines.append("| strips recast | | | | | "
                     + " | ".join(f"{100 * r['recast_share'][str(f)]:.1f}%" for f in fr) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> dict:
    p = errors.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--resolutions", type=flags.resolution, nargs="+", default=[64, 224])
    p.add_argument("--episodes", type=flags.positive_int, default=512)
    p.add_argument("--room-type", type=flags.room_type, default="all")
    p.add_argument("--split", type=flags.split, default="train")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(RESULTS / "cpu" / "strip_candidates"),
                   help="output path without extension (.json and .md are written)")
    a = p.parse_args(argv)

    from gesjax.sim import EnvConfig, GesThorEnv
    from gesjax.sim.culling import STRIP_WIDTH, StripCuller
    from gesjax.sim.raycast import GROUPS

    results = {"fractions": list(FRACTIONS), "episodes": a.episodes, "strip_width": STRIP_WIDTH,
               "by_resolution": {}}
    for res in a.resolutions:
        env = GesThorEnv(EnvConfig(room_type=a.room_type, split=a.split, resolution=res, num_envs=1))
        results["scenes"] = f"{a.split}/{a.room_type}, {len(env.scenes.names)} scenes"
        widths = {g: int(env.plan[g].shape[-1]) for g in GROUPS}
        budgets = {f: StripCuller(env.caster, env.plan, f).budget for f in FRACTIONS}
        results["by_resolution"][str(res)] = summarise(strip_counts(env, a.episodes, a.seed),
                                                       widths, budgets)
        print(json.dumps({str(res): results["by_resolution"][str(res)]["recast_share"]}), flush=True)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out.with_suffix(".json"), json.dumps(results, indent=2) + "\n")
    write_text_atomic(out.with_suffix(".md"), markdown(results))
    print(markdown(results))
    return results


if __name__ == "__main__":
    sys.exit(errors.run(main))
