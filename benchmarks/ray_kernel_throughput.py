"""Nearest-hit keys per second: the Pallas ray kernel (``gesjax.sim.ray_kernel``) against the
XLA caster (``Caster.nearest_keys`` vmapped), side by side on the same batch of views.

    python benchmarks/ray_kernel_throughput.py                      # GPU: 4096 and 16384 envs
    python benchmarks/ray_kernel_throughput.py --quick              # CPU smoke run (interpreted)

The views are those of a ``GesThorEnv`` batch just reset (every env its own scene, pose, human),
so each image loops over its own scene's geoms. Per kernel configuration (``--tiles`` x
``--warps``) it reports keys/s, compile time apart, the ratio to XLA, and how far its images
agree with XLA's: the share of pixels with the same nearest geom and the largest depth
difference where they agree (the two compilers may round a multiply-add differently).
Writes ``ray_kernel_throughput.json`` and ``.md`` (naming the device) to ``--out-dir``.
"""

import itertools
import json
import os
import platform
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import numpy as np  # noqa: E402

from gesjax import errors, flags  # noqa: E402
from gesjax.files import write_text_atomic  # noqa: E402
from gesjax.sim import EnvConfig, GesThorEnv, physics  # noqa: E402
from gesjax.sim.ray_kernel import BatchKernel  # noqa: E402


def views(env):
    """(geom, plan, x, y, yaw) of a freshly reset batch of ``env``."""
    _, state = jax.jit(env.batch_reset)(jax.random.PRNGKey(0))
    geom, plan = jax.jit(jax.vmap(env.view))(state)[:2]
    return geom, plan, state.xy[:, 0], state.xy[:, 1], physics.heading_angle(state.heading)


def timed(fn, args, repeats):
    """(compile s, best s per call, output) of jit(fn)(*args)."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    out = jax.block_until_ready(compiled(*args))
    compile_s = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    return compile_s, best, np.asarray(out)


def agreement(caster, keys, reference) -> dict:
    """Share of pixels with the same nearest geom, and the largest |t| difference there."""
    hit, gid, t = map(np.asarray, caster.decode(reference))
    _, got_gid, got_t = map(np.asarray, caster.decode(keys))
    same = got_gid == gid
    both = same & hit
    return {"same_geom_share": float(same.mean()),
            "max_t_diff": float(np.abs(got_t - t)[both].max()) if both.any() else 0.0}


def main(argv=None):
    p = errors.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--num-envs", type=flags.positive_int, nargs="+", default=[4096, 16384])
    p.add_argument("--resolutions", type=flags.resolution, nargs="+", default=[64])
    p.add_argument("--tiles", type=flags.positive_int, nargs="+", default=[16, 32, 64])
    p.add_argument("--warps", type=flags.positive_int, nargs="+", default=[4])
    p.add_argument("--cull-tiles", type=int, nargs="+", choices=[0, 1], default=[0, 1],
                   help="BatchKernel.cull_tiles values (0 off, 1 on)")
    p.add_argument("--max-pixels", type=flags.positive_int, default=4096 * 224 * 224,
                   help="skip (num_envs, resolution) pairs with more pixels a batch (memory)")
    p.add_argument("--room-type", type=flags.room_type, default="all")
    p.add_argument("--repeats", type=flags.positive_int, default=5)
    p.add_argument("--quick", action="store_true", help="8 envs, 32 px, tile 16 and 32 (CPU)")
    p.add_argument("--out-dir", default=os.path.join(os.path.dirname(__file__), "results"))
    a = p.parse_args(argv)
    if a.quick:
        a.num_envs, a.resolutions, a.tiles, a.warps, a.repeats = [8], [32], [16, 32], [4], 1
    dev = jax.devices()[0]
    results = {"device": f"{dev.platform}:{getattr(dev, 'device_kind', dev.platform)}",
               "jax": jax.__version__, "python": platform.python_version(),
               "room_type": a.room_type, "rows": []}
    for res in a.resolutions:
        for n in a.num_envs:
            if n * res * res > a.max_pixels:
                print(f"skip {n} envs at {res}: over --max-pixels", flush=True)
                continue
            env = GesThorEnv(EnvConfig(room_type=a.room_type, resolution=res, num_envs=n,
                                       cull_fraction=0.0, ray_kernel="xla"))
            args = views(env)

            def xla(geom, plan, x, y, yaw, res=res):
                return jax.vmap(lambda g, p, a, b, c: env.caster.nearest_keys(g, a, b, c, res, p))(
                    geom, plan, x, y, yaw)
            compile_s, sec, reference = timed(xla, args, a.repeats)
            base = {"resolution": res, "num_envs": n, "kernel": "xla", "compile_s": compile_s,
                    "ms": 1e3 * sec, "images_per_s": n / sec}
            results["rows"].append(base)
            print(json.dumps(base), flush=True)
            for tile, warps, cull in itertools.product(a.tiles, a.warps, a.cull_tiles):
                kernel = BatchKernel(env.caster, tile=tile, num_warps=warps, cull_tiles=bool(cull))

                def pallas(geom, plan, x, y, yaw, kernel=kernel, res=res):
                    return kernel.batch_keys(geom, x, y, yaw, res, plan)
                try:
                    compile_s, sec, keys = timed(pallas, args, a.repeats)
                except Exception as exc:  # noqa: BLE001 - a tile the compiler refuses: log, go on
                    print(f"failed tile={tile} warps={warps} cull={cull}: "
                          f"{type(exc).__name__}: {str(exc)[:300]}", flush=True)
                    continue
                row = {"resolution": res, "num_envs": n, "kernel": "pallas", "tile": tile,
                       "warps": warps, "cull_tiles": bool(cull), "compile_s": compile_s,
                       "ms": 1e3 * sec, "images_per_s": n / sec, "ratio": base["ms"] / (1e3 * sec),
                       **agreement(env.caster, keys, reference)}
                results["rows"].append(row)
                print(json.dumps(row), flush=True)
                write(results, a.out_dir)
    write(results, a.out_dir)
    return results


def write(results, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    write_text_atomic(os.path.join(out_dir, "ray_kernel_throughput.json"), json.dumps(results, indent=2))
    lines = [f"# Pallas ray kernel against the XLA caster on {results['device']}", "",
             f"jax {results['jax']}; nearest-hit keys of a reset `GesThorEnv` batch "
             f"(room type {results['room_type']}), best of the timed calls; compile apart.", "",
             "| resolution | num_envs | kernel | tile | warps | cull tiles | images/s | ms "
             "| compile s | pallas / xla | same geom | max t diff |",
             "| ---: | ---: | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in results["rows"]:
        extra = (f"{r['ratio']:.2f}x | {100 * r['same_geom_share']:.3f}% | {r['max_t_diff']:.2e}"
                 if r["kernel"] == "pallas" else " | | ")
        lines.append(f"| {r['resolution']} | {r['num_envs']} | {r['kernel']} | {r.get('tile', '')} "
                     f"| {r.get('warps', '')} | {r.get('cull_tiles', '')} | {r['images_per_s']:,.0f} | {r['ms']:.2f} "
                     f"| {r['compile_s']:.1f} | {extra} |")
    write_text_atomic(os.path.join(out_dir, "ray_kernel_throughput.md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(errors.run(main))
