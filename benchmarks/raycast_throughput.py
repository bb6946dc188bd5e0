"""RGB-D images/s of gesjax's fused ray caster against ``mjx.ray`` vmapped over pixels.

    python benchmarks/raycast_throughput.py                 # full grid on the GPU
    python benchmarks/raycast_throughput.py --quick         # small CPU smoke run

Every env renders its own view (random pose, its own copy of the scene geometry, as the env
does) in one jit; compile time is reported apart from steady-state throughput. The scene is a
room like gesjax's (floor, wall segments, multi-box furniture with yaw, a few tilted boxes,
targets as spheres/ellipsoids, a capsule human, parked slots below the floor), or the first
real scene from ``gesjax.scenes.load_scenes`` when that package is present.
Writes ``raycast_throughput.json`` and ``.md`` (naming the device) to ``--out-dir``.
"""

import json
import os
import platform
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from gesjax import errors, flags  # noqa: E402
from gesjax.files import write_text_atomic  # noqa: E402
from gesjax.scenes.mjcf import agent_body_lines  # noqa: E402
from gesjax.sim import raycast, render  # noqa: E402

PARKED_Z = -50.0


def synthetic_room_xml(seed=0, parked=80) -> str:
    """A 6 m x 5 m room shaped like gesjax's scenes (every slot kind), as MJCF."""
    rng = np.random.default_rng(seed)
    geoms = ['<geom name="floor" type="box" size="3.2 2.7 0.05" pos="0 0 -0.05" rgba=".6 .6 .6 1"/>']
    for side, (length, fixed, axis) in enumerate([(6, 2.5, "x"), (6, -2.5, "x"),
                                                  (5, 3.0, "y"), (5, -3.0, "y")]):
        for k in range(length):
            c = -length / 2 + 0.5 + k
            pos = (c, fixed) if axis == "x" else (fixed, c)
            size = "0.5 0.05 1.3" if axis == "x" else "0.05 0.5 1.3"
            geoms.append(f'<geom name="wall{side}_{k}" type="box" size="{size}" '
                         f'pos="{pos[0]} {pos[1]} 1.3" rgba=".85 .8 .7 1"/>')
    for f in range(12):
        x, y, yaw = rng.uniform(-2.4, 2.4), rng.uniform(-1.9, 1.9), rng.uniform(0, 180)
        w, dpt, h = rng.uniform(0.3, 0.7), rng.uniform(0.2, 0.5), rng.uniform(0.3, 1.0)
        col = " ".join(f"{c:.2f}" for c in rng.uniform(0.2, 1.0, 3))
        geoms.append(f'<geom name="top{f}" type="box" size="{w} {dpt} 0.04" '
                     f'pos="{x} {y} {2 * h}" euler="0 0 {yaw}" rgba="{col} 1"/>')
        for leg in range(2):
            lx = x + (leg - 0.5) * w * np.cos(np.deg2rad(yaw))
            ly = y + (leg - 0.5) * w * np.sin(np.deg2rad(yaw))
            geoms.append(f'<geom name="leg{f}_{leg}" type="box" size="0.04 {dpt} {h}" '
                         f'pos="{lx} {ly} {h}" euler="0 0 {yaw}" rgba="{col} 1"/>')
    for k in range(2):
        geoms.append(f'<geom name="tilted{k}" type="box" size="0.2 0.15 0.3" '
                     f'pos="{-1 + 2 * k} 1.2 0.6" euler="25 15 {40 * k}" rgba=".9 .3 .3 1"/>')
    for k in range(8):
        x, y, z = rng.uniform(-2.4, 2.4), rng.uniform(-1.9, 1.9), rng.uniform(0.2, 1.2)
        if k % 2:
            geoms.append(f'<geom name="target{k}" type="sphere" size="0.12" pos="{x} {y} {z}" '
                         f'rgba=".2 .4 .9 1"/>')
        else:
            geoms.append(f'<geom name="target{k}" type="ellipsoid" size="0.15 0.1 0.08" '
                         f'pos="{x} {y} {z}" euler="0 0 {30 * k}" rgba=".2 .9 .4 1"/>')
    for k in range(parked):
        geoms.append(f'<geom name="parked{k}" type="box" size="0.1 0.1 0.1" '
                     f'pos="{k * 0.3 - 12} 0 {PARKED_Z}" rgba=".5 .5 .5 1"/>')
    human = ['<geom name="human_head" type="sphere" size="0.11" pos="0 0 1.6"/>',
             '<geom name="human_torso" type="capsule" size="0.14" fromto="0 0 0.95 0 0 1.4"/>']
    for s in (-1, 1):
        human += [f'<geom name="human_thigh{s}" type="capsule" size="0.07" '
                  f'fromto="0 {0.1 * s} 0.9 0 {0.1 * s} 0.5"/>',
                  f'<geom name="human_shin{s}" type="capsule" size="0.06" '
                  f'fromto="0 {0.1 * s} 0.5 0 {0.1 * s} 0.08"/>',
                  f'<geom name="human_upperarm{s}" type="capsule" size="0.05" '
                  f'fromto="0 {0.2 * s} 1.4 0.05 {0.23 * s} 1.1"/>',
                  f'<geom name="human_forearm{s}" type="capsule" size="0.04" '
                  f'fromto="0.05 {0.23 * s} 1.1 0.3 {0.25 * s} 1.0"/>']
    return f"""<mujoco>
  <asset><material name="agent_mat" rgba="1 1 1 1"/></asset>
  <worldbody>
    {chr(10).join(geoms)}
    <body name="human" mocap="true" pos="1.5 -1.0 0">{''.join(human)}</body>
{chr(10).join(agent_body_lines('material="agent_mat"'))}
  </worldbody>
</mujoco>"""


def load_model():
    """(model, name, free-space sampler): the first real scene if gesjax.scenes loads, else
    the synthetic room. The sampler draws n camera positions where the agent can stand."""
    try:
        from gesjax.scenes import CELL_SIZE, load_scenes
        batch = load_scenes("train", "kitchen")
    except Exception as exc:  # noqa: BLE001 - any failure falls back to the synthetic room
        print(f"using the synthetic room ({type(exc).__name__}: {exc})")
        model = mujoco.MjModel.from_xml_string(synthetic_room_xml())
        return model, "synthetic room", lambda rng, n: (rng.uniform(-2, 2, n),
                                                        rng.uniform(-1.5, 1.5, n))
    cells = np.argwhere(batch.navigable[0])

    def sample(rng, n):
        ij = cells[rng.integers(0, len(cells), n)]
        xy = batch.grid_origin[0] + ij[:, ::-1] * CELL_SIZE
        return xy[:, 0], xy[:, 1]
    return batch.mj_model, f"gesjax scene {batch.names[0]}", sample


def time_call(fn, args, min_time=0.5, max_iters=50):
    """(compile seconds, steady-state seconds per call, planned device bytes)."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    try:
        mem = compiled.memory_analysis()
        nbytes = int(mem.temp_size_in_bytes + mem.argument_size_in_bytes + mem.output_size_in_bytes)
    except Exception:  # noqa: BLE001 - not every backend reports it
        nbytes = -1
    jax.block_until_ready(compiled(*args))
    iters, start = 0, time.perf_counter()
    while iters < max_iters and (iters < 3 or time.perf_counter() - start < min_time):
        jax.block_until_ready(compiled(*args))
        iters += 1
    return compile_s, (time.perf_counter() - start) / iters, nbytes


def main(argv=None):
    ap = errors.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolutions", type=flags.resolution, nargs="+", default=[64, 224, 32, 128])
    ap.add_argument("--num-envs", type=flags.positive_int, nargs="+", default=[4096, 16384, 1024])
    ap.add_argument("--unroll", type=int, nargs="+", default=[0, 4, 8, 16],
                    help="Caster unroll settings to try first (at 64x64, 4096 envs); the "
                         "fastest is used for the grid")
    ap.add_argument("--mjx-max-rays", type=float, default=2 ** 22,
                    help="skip mjx.ray where num_envs * R * R exceeds this")
    ap.add_argument("--max-pixels", type=float, default=2 ** 28,
                    help="skip configurations with more pixels than this (memory)")
    ap.add_argument("--time-budget", type=float, default=1e9, help="stop starting new rows after")
    ap.add_argument("--ablations", action="store_true",
                    help="also time all geoms (no plan), boxes without the yaw fast path, exact "
                         "math, recomputed t and the min-reduction alone (4096 envs, R 64, 224)")
    ap.add_argument("--quick", action="store_true", help="small CPU smoke run")
    ap.add_argument("--out-dir", default=os.path.join(os.path.dirname(__file__), "results"))
    args = ap.parse_args(argv)
    if args.quick:
        args.resolutions, args.num_envs, args.mjx_max_rays = [32], [8], 2 ** 14
        args.unroll = args.unroll[:2]
    t_begin = time.perf_counter()

    mj_model, scene_name, sample_xy = load_model()
    mj_data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, mj_data)
    agent = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, "agent_geom")
    agent_body = int(mj_model.geom_bodyid[agent])
    on_world = mj_model.geom_bodyid == 0       # parked world slots drop out, as in the env
    active = ~(on_world & (mj_data.geom_xpos[:, 2] < PARKED_Z / 2))[None]
    make = lambda **kw: raycast.Caster(mj_model, exclude_geoms=[agent], **kw)  # noqa: E731
    base = make()
    plan_of = lambda c: {k: jnp.asarray(v[0]) for k, v in c.plan(active).items()}  # noqa: E731
    plan = plan_of(base)
    geom = raycast.geometry_from_data(mj_data, mj_model.geom_size, mj_model.geom_rgba)
    scene = {"name": scene_name, "ngeom": int(mj_model.ngeom), "active_geoms": int(active.sum()),
             "groups": {k: int(len(v)) for k, v in base.groups.items()},
             "plan_groups": {k: int(v.shape[0]) for k, v in plan.items()}}
    print(json.dumps(scene))

    from gesjax.mjx_import import mjx
    mjx_model, mjx_data = mjx.put_model(mj_model), mjx.put_data(mj_model, mj_data)

    def inputs(res, n):
        rng = np.random.default_rng(res + n)
        x, y = sample_xy(rng, n)
        g = jax.tree.map(lambda a: jnp.broadcast_to(a, (n,) + a.shape).copy(), geom)
        return (g, jnp.asarray(x, jnp.float32), jnp.asarray(y, jnp.float32),
                jnp.asarray(rng.uniform(-np.pi, np.pi, n), jnp.float32))

    def batched_render(caster, res, p):
        def fn(g, x, y, yaw):
            one = lambda gg, a, b, c: render.render(caster, gg, a, b, c, res, p)  # noqa: E731
            return jax.vmap(one)(g, x, y, yaw)
        return fn

    rows = []

    def record(method, res, n, fn, fargs):
        if time.perf_counter() - t_begin > args.time_budget:
            print(f"skip {method} {res} {n}: time budget")
            return None
        try:
            compile_s, sec, nbytes = time_call(fn, fargs)
        except Exception as exc:  # noqa: BLE001 - e.g. out of device memory: log and go on
            print(f"failed {method} {res} {n}: {type(exc).__name__}: {str(exc)[:300]}")
            return None
        row = {"method": method, "resolution": res, "num_envs": n, "compile_s": round(compile_s, 2),
               "ms_per_batch": round(sec * 1e3, 3), "images_per_s": n / sec,
               "rays_per_s": n * res * res / sec, "device_bytes": nbytes}
        rows.append(row)
        print(json.dumps(row), flush=True)
        write(args.out_dir, scene, rows)
        return row

    # 1. Pick the loop structure: one fused reduction per type group, or unrolled chunks.
    tune_res = 64 if 64 in args.resolutions else args.resolutions[0]
    tune_n = 4096 if 4096 in args.num_envs else args.num_envs[0]
    tune_in = inputs(tune_res, tune_n)
    speed = {}
    for unroll in args.unroll:
        caster = make(unroll=unroll)
        row = record(f"fused+plan unroll={unroll}", tune_res, tune_n,
                     batched_render(caster, tune_res, plan), tune_in)
        if row:
            speed[unroll] = row["images_per_s"]
    best = max(speed, key=speed.get) if speed else 0
    scene["chosen_unroll"] = best
    fused = make(unroll=best)
    ablations = {"fused_no_yaw_path+plan": make(unroll=best, yaw_boxes=()),
                 "fused_exact_math+plan": make(unroll=best, fast_math=False),
                 "fused_exact_t+plan": make(unroll=best, exact_t=True)}

    # 2. The generic mjx.ray path on the small configurations (before the time budget runs out).
    for res in sorted(args.resolutions):
        for n in sorted(args.num_envs):
            if n * res * res <= args.mjx_max_rays:
                def mjx_depth(x, y, yaw, res=res):
                    return jax.vmap(lambda a, b, c: raycast.mjx_reference_cast(
                        mjx_model, mjx_data, a, b, c, res, agent_body))(x, y, yaw)
                record("mjx.ray (depth only)", res, n, mjx_depth, inputs(res, n)[1:])
                if not (res == tune_res and n == tune_n):
                    record(f"fused+plan unroll={best}", res, n, batched_render(fused, res, plan),
                           inputs(res, n))

    # 3. The grid, and the ablations at 4096 envs.
    done = {(r["resolution"], r["num_envs"]) for r in rows if r["method"].startswith("fused+plan")}
    for res in args.resolutions:
        for n in args.num_envs:
            if n * res * res > args.max_pixels:
                print(f"skip {res} {n}: over --max-pixels")
                continue
            fargs = inputs(res, n)
            if (res, n) not in done:
                record(f"fused+plan unroll={best}", res, n, batched_render(fused, res, plan), fargs)
            if args.ablations and n == tune_n and res in (64, 224, tune_res):
                record("fused_all_geoms", res, n, batched_render(fused, res, None), fargs)
                for method, caster in ablations.items():
                    record(method, res, n, batched_render(caster, res, plan_of(caster)), fargs)
                keys = jax.vmap(lambda gg, a, b, c: fused.nearest_keys(gg, a, b, c, res, plan))
                record("fused+plan min-reduce only", res, n, keys, fargs)
    write(args.out_dir, scene, rows)


def write(out_dir, scene, rows):
    os.makedirs(out_dir, exist_ok=True)
    dev = jax.devices()[0]
    meta = {"device": f"{dev.platform}: {dev.device_kind}", "jax": jax.__version__,
            "mujoco": mujoco.__version__, "python": platform.python_version(), "scene": scene,
            "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    write_text_atomic(os.path.join(out_dir, "raycast_throughput.json"), json.dumps({**meta, "rows": rows}, indent=1))
    lines = [f"# Ray-cast throughput on {meta['device']}", "",
             f"jax {meta['jax']}, mujoco {meta['mujoco']}; scene: {scene['name']} "
             f"({scene['ngeom']} geoms, {scene['active_geoms']} active; groups {scene['groups']}; "
             f"per-scene plan {scene['plan_groups']}). One RGB-D image per env, each env its own "
             "pose and geometry copy; compile time apart.", "",
             "| method | R | envs | images/s | G rays/s | ms/batch | compile s | device MB |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['resolution']} | {r['num_envs']} | "
                     f"{r['images_per_s']:,.0f} | {r['rays_per_s'] / 1e9:.2f} | "
                     f"{r['ms_per_batch']:.2f} | {r['compile_s']:.1f} | "
                     f"{r['device_bytes'] / 2 ** 20:,.0f} |")
    write_text_atomic(os.path.join(out_dir, "raycast_throughput.md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(errors.run(main))
