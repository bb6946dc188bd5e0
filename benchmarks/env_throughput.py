"""Env steps/s of gesjax's GesThorEnv with random actions, against num_envs and resolution.

    python benchmarks/env_throughput.py                       # full grid (GPU)
    python benchmarks/env_throughput.py --quick               # small smoke run (CPU ok)
    python benchmarks/env_throughput.py --num-envs 4096 --resolutions 64 224
    python benchmarks/env_throughput.py --physics mjx planar  # both physics, planar/mjx ratio
    python benchmarks/env_throughput.py --humans rigid articulated   # both humans, their ratio

Each configuration jit-compiles a ``lax.scan`` of ``--steps`` batched env steps (physics,
auto-reset, RGB-D from the fused ray caster, success tests); compile time (first call) is
reported apart from the steady state (best of ``--repeats`` later calls). ``--physics``
names the agent physics to measure (``EnvConfig.physics``: mjx, planar or both; with both,
each configuration runs under each and the planar/mjx ratio is reported). ``--humans`` names
the humans in the scene (``EnvConfig.human``: rigid, articulated or both; with both, each
configuration runs under each, on the same scenes loaded with each human, and the
articulated/rigid ratio of env steps/s is reported with both compile times). Side by side, in
the same run and on the same scenes (with the first ``--physics``, the rigid human):

- ``mjx_ray``: the same env with its images rendered the generic way (``mjx.ray`` vmapped
  over pixels of the posed scene, flat colours: ``MjxRayRenderer``), for ``--peer-envs`` envs;
- ``mjx_kinematics_posing``: the same env with its geom poses from ``mjx.kinematics`` of the
  whole model (the generic path that ``gesjax.sim.posing.GeomPoser`` replaces), for
  ``--peer-envs`` envs;
- ``cpu_mujoco``: the classic loop, one env at a time on the CPU: plain MuJoCo ``mj_step``
  (the same substeps and settings) + ``mj_multiRay`` for the R×R camera rays.

Every row names the ray kernel and cull fraction it cast with, as ``gesjax.machine.ray_setup``
resolves the flags; the default row casts as ``gesjax.train`` does at the same resolution.

Writes ``env_throughput.json`` and ``env_throughput.md`` (naming the device) to ``--out-dir``,
rewritten after every configuration so a cut-off run keeps what it measured.
"""

import itertools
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

from gesjax import errors, flags, machine
from gesjax.files import write_text_atomic
from gesjax.mjx_import import mjx  # noqa: E402
from gesjax.sim import EnvConfig, GesThorEnv, camera, human, physics  # noqa: E402
from gesjax.sim.env import load_env_scenes  # noqa: E402
from gesjax.sim.human_body import HUMANS  # noqa: E402
from gesjax.sim.methods import visual_methods  # noqa: E402
from gesjax.sim.config import PHYSICS, RAY_KERNELS  # noqa: E402
from gesjax.sim.raycast import mjx_reference_cast  # noqa: E402
from gesjax.sim.render import MAX_DEPTH  # noqa: E402
from gesjax.sim.renderer import Renderer  # noqa: E402

DEFAULT_ENVS = (256, 1024, 4096, 16384)
DEFAULT_RES = (32, 64, 128, 224)
PEERS = ("mjx_ray", "mjx_kinematics_posing", "cpu_mujoco")


class MjxRayRenderer(Renderer):
    """Images from ``mjx.ray`` vmapped over the pixels of each view's posed scene (flat
    colours), every batch view by view; made from the env it renders for."""

    def __init__(self, env):
        super().__init__(env.caster, env.cfg.resolution)
        self.env = env

    def one(self, view):
        env = self.env
        m = env.scene_model(view.scene)
        d = env.data0.replace(geom_xpos=view.geom.xpos, geom_xmat=view.geom.xmat.reshape(-1, 3, 3))
        t, gid = mjx_reference_cast(m, d, view.x, view.y, view.yaw, self.resolution,
                                    bodyexclude=env.layout.body)
        hit = gid >= 0
        rgb = jnp.where(hit[..., None], view.geom.rgba[jnp.maximum(gid, 0), :3], 0.0)
        depth = jnp.where(hit, jnp.clip(t, 0.0, MAX_DEPTH) / MAX_DEPTH, 1.0)
        return {"rgb": rgb.astype(jnp.float32), "depth": depth[..., None].astype(jnp.float32)}


def mjx_ray_env(cfg, scenes=None):
    """The env whose images come from ``MjxRayRenderer``."""
    return GesThorEnv(cfg, scenes, renderer=MjxRayRenderer)


class KinematicsPoser:
    """Geom poses from ``mjx.kinematics`` of the whole model each time (the generic path that
    ``GeomPoser`` replaces), with ``GeomPoser.pose``'s signature; made from the env it poses
    for."""

    def __init__(self, env):
        self.env = env

    def pose(self, scene, agent_xy, agent_yaw, human_xy, human_yaw):
        env = self.env
        d = physics.set_pose_yaw(env.layout, env.data0, agent_xy, agent_yaw)
        d = mjx.kinematics(env.scene_model(scene), human.place(d, env.mocap, human_xy, human_yaw))
        return d.geom_xpos, d.geom_xmat.reshape(-1, 9)


def kinematics_posed_env(cfg, scenes=None):
    """The env whose geom poses come from ``KinematicsPoser``; everything else is the same."""
    return GesThorEnv(cfg, scenes, poser=KinematicsPoser)


def rollout_fn(env, steps):
    """jit(state, key) -> (state, reward sum): ``steps`` batched steps with random actions."""
    n = env.cfg.num_envs

    def body(carry, key):
        state, total = carry
        k_act, k_step = jax.random.split(key)
        action = jax.random.randint(k_act, (n,), 0, physics.NUM_ACTIONS)
        obs, state, reward, term, trunc, info = env.batch_step(k_step, state, action)
        # Touch the images so nothing is dead-code eliminated.
        total = total + reward.sum() + 1e-9 * (obs["depth"].mean() + obs["rgb"].mean()
                                               + info["final_obs"]["depth"].mean())
        return (state, total), None

    @jax.jit
    def run(state, key):
        (state, total), _ = jax.lax.scan(body, (state, jnp.zeros(())), jax.random.split(key, steps))
        return state, total

    return run


def breakdown(cfg, steps, scenes):
    """Steps/s of parts of a step alone, same batch: the physics+reward half
    (``batch_advance``), the observation (``batch_observe``: kinematics + RGB-D render), the
    render alone (geometry posed once; both cast as the env casts), and fresh episodes sampled
    for every env."""
    env = GesThorEnv(cfg, scenes=scenes)
    _, state = jax.jit(env.batch_reset)(jax.random.PRNGKey(0))
    n = cfg.num_envs
    observe = env.batch_observe
    views = jax.jit(jax.vmap(env.view))(state)

    def phys(state, key):
        def body(s, k):
            a = jax.random.randint(k, (n,), 0, physics.NUM_ACTIONS)
            after = env.batch_advance(s, a)[0]
            return after._replace(t=jnp.zeros_like(after.t)), None
        return jax.lax.scan(body, state, jax.random.split(key, steps))[0]

    def headings(k):
        return jax.random.randint(k, (n,), 0, physics.NUM_HEADINGS)

    def look(state, key):
        def body(total, k):
            return total + observe(state._replace(heading=headings(k)))["depth"].mean(), None
        return jax.lax.scan(body, jnp.zeros(()), jax.random.split(key, steps))[0]

    def draw(state, key):
        def body(total, k):
            images = env.renderer.batch(views._replace(yaw=physics.heading_angle(headings(k))))
            return total + images["depth"].mean(), None
        return jax.lax.scan(body, jnp.zeros(()), jax.random.split(key, steps))[0]

    def sample(state, key):
        def body(total, k):
            fresh = jax.vmap(env.fresh)(jax.random.split(k, n), state)
            return total + fresh.xy.mean(), None
        return jax.lax.scan(body, jnp.zeros(()), jax.random.split(key, steps))[0]

    out = {}
    for name, fn in (("physics_steps_per_s", phys), ("observe_steps_per_s", look),
                     ("render_steps_per_s", draw), ("episode_sampling_steps_per_s", sample)):
        f = jax.jit(fn)
        jax.block_until_ready(f(state, jax.random.PRNGKey(1)))
        t0 = time.perf_counter()
        jax.block_until_ready(f(state, jax.random.PRNGKey(2)))
        out[name] = n * steps / (time.perf_counter() - t0)
    return out


def peak_memory_gb():
    try:
        stats = jax.devices()[0].memory_stats() or {}
        return round(stats.get("peak_bytes_in_use", 0) / 2**30, 3)
    except Exception:  # noqa: BLE001 - not every backend reports memory
        return None


def measure_jax(env_cls, cfg, steps, repeats, scenes):
    env = env_cls(cfg, scenes=scenes)
    t0 = time.perf_counter()
    reset = jax.jit(env.batch_reset)
    _, state = reset(jax.random.PRNGKey(0))
    jax.block_until_ready(state)
    run = rollout_fn(env, steps).lower(state, jax.random.PRNGKey(1)).compile()
    state, total = run(state, jax.random.PRNGKey(1))
    jax.block_until_ready(total)
    compile_s = time.perf_counter() - t0
    best = float("inf")
    for r in range(repeats):
        t0 = time.perf_counter()
        state, total = run(state, jax.random.PRNGKey(2 + r))
        jax.block_until_ready(total)
        best = min(best, time.perf_counter() - t0)
    return {"num_envs": cfg.num_envs, "resolution": cfg.resolution,
            "steps_per_s": cfg.num_envs * steps / best, "compile_s": compile_s,
            "step_ms": 1e3 * best / steps, "peak_gpu_gb": peak_memory_gb(),
            "program_gb": program_memory_gb(run),
            "finite": bool(np.isfinite(float(total)))}


def program_memory_gb(compiled):
    """GB the compiled rollout needs (arguments, outputs and temporaries, by XLA's own
    accounting): unlike the device's peak, which never comes down, one number per program."""
    try:
        m = compiled.memory_analysis()
        used = (m.argument_size_in_bytes + m.output_size_in_bytes - m.alias_size_in_bytes
                + m.temp_size_in_bytes)
        return round(used / 2**30, 3)
    except Exception:  # noqa: BLE001 - not every backend reports it
        return None


def measure_cpu_mujoco(env, resolution, seconds):
    """The classic way: one env, plain MuJoCo mj_step + mj_multiRay, random actions."""
    m = env.mj_model
    d = mujoco.MjData(m)
    layout = env.layout
    episode = jax.tree.map(np.asarray, env.sample_episode(jax.random.PRNGKey(0)))
    scene = int(episode.scene)
    for field, values in env.scenes.geom_fields.items():
        if hasattr(m, field):
            getattr(m, field)[:] = values[scene]
    d.qpos[list(layout.qpos)] = [*episode.start_xy, np.deg2rad(15.0 * int(episode.start_heading))]
    d.mocap_pos[env.mocap] = [*episode.human_xy, 0.0]
    y = float(episode.human_yaw)
    d.mocap_quat[env.mocap] = [np.cos(y / 2), 0, 0, np.sin(y / 2)]
    mujoco.mj_forward(m, d)
    u, v = camera.pixel_offsets(resolution)
    n = resolution * resolution
    geomid, dist = np.zeros(n, np.int32), np.zeros(n, np.float64)
    rng = np.random.default_rng(0)
    heading, steps, brightness = int(episode.start_heading), 0, 0.0
    substeps, dt = env.cfg.physics_substeps, m.opt.timestep
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        action = int(rng.integers(physics.NUM_ACTIONS))
        heading = (heading + (action == 1) - (action == 2)) % physics.NUM_HEADINGS
        yaw = np.deg2rad(15.0 * heading)
        d.qpos[layout.qpos[2]] = yaw
        speed = physics.MOVE_DISTANCE / (substeps * dt) if action == 0 else 0.0
        cmd = [speed * np.cos(yaw), speed * np.sin(yaw), 0.0]
        for k in range(substeps + 1):
            c = cmd if k < substeps else [0.0, 0.0, 0.0]
            d.ctrl[list(layout.actuator)] = c
            d.qvel[list(layout.dof)] = c
            mujoco.mj_step(m, d)
        d.qvel[:] = 0
        d.qpos[layout.qpos[2]] = yaw
        mujoco.mj_kinematics(m, d)
        c, s = np.cos(yaw), np.sin(yaw)
        fwd, right, up = np.array([c, s, 0]), np.array([s, -c, 0]), np.array([0, 0, 1.0])
        dirs = (fwd[None, None] + u[None, :, None] * right + v[:, None, None] * up).reshape(-1)
        origin = np.array([d.qpos[layout.qpos[0]], d.qpos[layout.qpos[1]], camera.CAMERA_HEIGHT])
        mujoco.mj_multiRay(m, d, origin, dirs, None, 1, layout.body, geomid, dist, None, n,
                           MAX_DEPTH)
        rgb = m.geom_rgba[np.maximum(geomid, 0), :3]          # the flat-colour image
        brightness += float(rgb[0, 0])
        steps += 1
    return {"resolution": resolution, "steps_per_s": steps / (time.perf_counter() - t0)}


def device_name():
    dev = jax.devices()[0]
    return f"{dev.platform}:{getattr(dev, 'device_kind', dev.platform)}"


def write(results, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    write_text_atomic(os.path.join(out_dir, "env_throughput.json"), json.dumps(results, indent=2))
    # A physics column only where something other than the default mjx was measured, a human
    # column only where the articulated human was.
    named = results["physics"] != ["mjx"]
    humans = results.get("humans", ["rigid"]) != ["rigid"]
    col, rule = (" physics | cull | ray kernel |", " --- | ---: | --- |") if named else ("", "")
    cell = ((lambda r: f" {r['physics']} | {r.get('cull_fraction', 0)} | "
                       f"{r.get('ray_kernel') or 'default'} |") if named else (lambda r: ""))
    if humans:
        col, rule, named_cell = col + " human |", rule + " --- |", cell
        cell = lambda r: named_cell(r) + f" {r.get('human', 'rigid')} |"  # noqa: E731
    lines = [f"# GesThorEnv throughput on {results['device']}", "",
             f"jax {results['jax']}, mujoco {results['mujoco']}, scenes {results['scenes']}, "
             f"{results['steps']} steps per timed call, random actions, method "
             f"{results['method']}, physics substeps {results['physics_substeps']}+1"
             + (f", physics {', '.join(results['physics'])}." if named else "."), "",
             f"|{col} num_envs | resolution | env steps/s | compile s | ms/step | program GB "
             "| peak GPU GB so far |",
             f"|{rule} ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in results["gesjax"]:
        lines.append(f"|{cell(r)} {r['num_envs']} | {r['resolution']} | {r['steps_per_s']:,.0f} | "
                     f"{r['compile_s']:.1f} | {r['step_ms']:.2f} | {r.get('program_gb', 'n/a')} "
                     f"| {r['peak_gpu_gb']} |")
    parts = [r for r in results["gesjax"] if "physics_steps_per_s" in r]
    if parts:
        lines += ["", "Parts of a step alone (steps/s; observation and render cast as the env casts):", "",
                  f"|{col} num_envs | resolution | physics + reward | observation (kinematics + "
                  "render) | render alone | fresh episodes for every env |",
                  f"|{rule} ---: | ---: | ---: | ---: | ---: | ---: |"]
        lines += [f"|{cell(r)} {r['num_envs']} | {r['resolution']} | {r['physics_steps_per_s']:,.0f} | "
                  f"{r['observe_steps_per_s']:,.0f} | {r.get('render_steps_per_s', 0):,.0f} | "
                  f"{r.get('episode_sampling_steps_per_s', 0):,.0f} |" for r in parts]
    if results.get("physics_ratio"):
        halves = any("planar_physics_steps_per_s" in r for r in results["physics_ratio"])
        lines += ["", "Planar against MJX physics (same run, same scenes and batch):", "",
                  "| num_envs | resolution | mjx env steps/s | planar env steps/s | planar / mjx |"
                  + (" mjx physics + reward | planar physics + reward | planar / mjx |" if halves else ""),
                  "| ---: | ---: | ---: | ---: | ---: |" + (" ---: | ---: | ---: |" if halves else "")]
        for r in results["physics_ratio"]:
            line = (f"| {r['num_envs']} | {r['resolution']} | {r['mjx_steps_per_s']:,.0f} | "
                    f"{r['planar_steps_per_s']:,.0f} | {r['ratio']:.2f}x |")
            if halves:
                line += (f" {r['mjx_physics_steps_per_s']:,.0f} | {r['planar_physics_steps_per_s']:,.0f} | "
                         f"{r['physics_ratio']:.2f}x |" if "planar_physics_steps_per_s" in r
                         else " n/a | n/a | n/a |")
            lines.append(line)
    if results.get("human_ratio"):
        lines += ["", "The articulated human against the rigid one (same run, same scenes and batch; "
                  "compile time apart):", "",
                  "| physics | num_envs | resolution | rigid steps/s | articulated steps/s | "
                  "articulated / rigid | rigid compile s | articulated compile s |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
        lines += [f"| {r['physics']} | {r['num_envs']} | {r['resolution']} | "
                  f"{r['rigid_steps_per_s']:,.0f} | {r['articulated_steps_per_s']:,.0f} | "
                  f"{r['ratio']:.3f}x | {r['rigid_compile_s']:.1f} | {r['articulated_compile_s']:.1f} |"
                  for r in results["human_ratio"]]
    if results.get("cull_ratio"):
        lines += ["", "Strip culling against the full cast (same run; images unchanged):", "",
                  "| physics | num_envs | resolution | cull | full steps/s | culled steps/s | culled / full |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
        lines += [f"| {r['physics']} | {r['num_envs']} | {r['resolution']} | {r['cull_fraction']} | "
                  f"{r['full_steps_per_s']:,.0f} | {r['culled_steps_per_s']:,.0f} | {r['ratio']:.2f}x |"
                  for r in results["cull_ratio"]]
    if results.get("kernel_ratio"):
        lines += ["", "The Pallas ray kernel against the XLA caster (same run; images the same):", "",
                  "| physics | num_envs | resolution | xla cull | xla steps/s | pallas steps/s "
                  "| pallas / xla |", "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
        lines += [f"| {r['physics']} | {r['num_envs']} | {r['resolution']} | {r['cull_fraction']} | "
                  f"{r['xla_steps_per_s']:,.0f} | {r['pallas_steps_per_s']:,.0f} | {r['ratio']:.2f}x |"
                  for r in results["kernel_ratio"]]
    if results["peers"]:
        lines += ["", "Peers in the same run (same scenes, same physics):", "",
                  "| peer | num_envs | resolution | steps/s | gesjax steps/s | gesjax / peer |",
                  "| --- | ---: | ---: | ---: | ---: | ---: |"]
        for p in results["peers"]:
            ratio = f"{p['ratio']:.2f}x" if p.get("ratio") else "n/a"
            ours = f"{p['gesjax_steps_per_s']:,.0f}" if p.get("gesjax_steps_per_s") else "n/a"
            lines.append(f"| {p['peer']} | {p.get('num_envs', 1)} | {p['resolution']} | "
                         f"{p['steps_per_s']:,.0f} | {ours} | {ratio} |")
    write_text_atomic(os.path.join(out_dir, "env_throughput.md"), "\n".join(lines) + "\n")


def main(argv=None):
    p = errors.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--num-envs", type=flags.positive_int, nargs="+", default=list(DEFAULT_ENVS))
    p.add_argument("--resolutions", type=flags.resolution, nargs="+", default=list(DEFAULT_RES))
    p.add_argument("--steps", type=flags.positive_int, default=50, help="batched steps per timed call")
    p.add_argument("--repeats", type=flags.positive_int, default=3)
    p.add_argument("--room-type", type=flags.room_type, default="all")
    p.add_argument("--split", type=flags.split, default="train")
    p.add_argument("--method", type=flags.method, default="referencing")
    p.add_argument("--physics-substeps", type=int, default=EnvConfig.physics_substeps)
    p.add_argument("--solver-iterations", type=int, default=EnvConfig.solver_iterations)
    p.add_argument("--physics", nargs="+", choices=PHYSICS, default=[EnvConfig.physics],
                   help="agent physics to measure (EnvConfig.physics); with mjx and planar both, "
                        "each configuration runs under each and the planar/mjx ratio is reported")
    p.add_argument("--humans", type=flags.human, nargs="+", default=[EnvConfig.human],
                   help=f"humans in the scene to measure (EnvConfig.human, of {', '.join(HUMANS)}); "
                        "with both, each configuration runs under each and the articulated/rigid "
                        "ratio is reported (the peers run with the rigid human)")
    p.add_argument("--cull-fractions", type=float, nargs="+", default=None,
                   help="EnvConfig.cull_fraction values to measure (default: the backend's default "
                        "at each resolution); with 0 and another, each configuration runs under "
                        "both and the culled/full ratio is reported")
    p.add_argument("--ray-kernels", nargs="+", choices=RAY_KERNELS, default=None,
                   help="EnvConfig.ray_kernel values to measure (default: the backend's default); "
                        "with xla and pallas both, each configuration runs under each (pallas "
                        "unculled) and the pallas/xla ratio is reported")
    p.add_argument("--final-obs-capacity", type=int, default=EnvConfig.final_obs_capacity,
                   help="finished envs whose final images one step renders (0: num_envs//8)")
    p.add_argument("--peer-envs", type=flags.positive_int, default=1024, help="num_envs of the mjx.ray peer")
    p.add_argument("--peer-resolutions", type=flags.resolution, nargs="*", default=[32, 64],
                   help="resolutions for the peers (mjx.ray gets slow at large ones)")
    p.add_argument("--cpu-seconds", type=float, default=5.0)
    p.add_argument("--peers", nargs="*", choices=PEERS, default=list(PEERS),
                   help="peers to measure beside gesjax (none: --peers with no names)")
    p.add_argument("--no-peers", action="store_true", help="the same as --peers with no names")
    p.add_argument("--breakdown", action="store_true",
                   help="also time physics alone and observation alone per configuration")
    p.add_argument("--quick", action="store_true", help="256 envs, 32 px, 5 steps")
    p.add_argument("--out-dir", default=os.path.join(os.path.dirname(__file__), "results"))
    a = p.parse_args(argv)
    a.physics = list(dict.fromkeys(a.physics))
    a.humans = list(dict.fromkeys(a.humans))
    if visual_methods([a.method]):
        p.error(f"--method {a.method} is only seen, and the peers run the rigid human: measure its "
                "gesture as referencing or intervention does with --humans articulated")
    if a.cull_fractions is not None:
        a.cull_fractions = list(dict.fromkeys(a.cull_fractions))
    if a.quick:
        a.num_envs, a.resolutions, a.steps, a.repeats = [256], [32], 5, 1
        a.peer_envs, a.peer_resolutions, a.cpu_seconds = 64, [32], 1.0
    base = EnvConfig(room_type=a.room_type, split=a.split, method=a.method,
                     physics_substeps=a.physics_substeps, solver_iterations=a.solver_iterations,
                     final_obs_capacity=a.final_obs_capacity, physics=a.physics[0])
    # The same scenes loaded with each human measured (the peers' rigid ones included).
    loaded = {h: load_env_scenes(EnvConfig(**{**base.__dict__, "human": h}))
              for h in dict.fromkeys(a.humans + ["rigid"])}
    scenes = loaded["rigid"]
    results = {"device": device_name(), "platform": platform.platform(), "jax": jax.__version__,
               "mujoco": mujoco.__version__, "scenes": f"{a.split}/{a.room_type} "
               f"({len(scenes.names)} scenes, {scenes.mj_model.ngeom} geoms"
               + "".join(f"; {loaded[h].mj_model.ngeom} with the {h} human" for h in a.humans
                         if h != "rigid") + ")",
               "steps": a.steps, "method": a.method,
               "physics_substeps": base.physics_substeps,
               "solver_iterations": base.solver_iterations, "physics": a.physics,
               "humans": a.humans, "gesjax": [], "peers": []}
    if len(a.physics) > 1:
        results["physics_ratio"] = []
    if len(a.humans) > 1:
        results["human_ratio"] = []
    results["cull_ratio"] = []
    results["kernel_ratio"] = []
    ours = {}

    def variants_at(res):
        """(cull fraction, ray kernel) pairs to measure, as ``machine.ray_setup`` resolves each
        pair of flags (what gesjax.train casts with for the same flags); the first counts as
        ours. The Pallas kernel does not cull, so it runs once, unculled."""
        out = []
        for kernel in a.ray_kernels or [None]:
            for fraction in a.cull_fractions or [None]:
                resolved, frac = machine.ray_setup(res, kernel, fraction)
                if (frac, resolved) not in out:
                    out.append((frac, resolved))
        return out

    first = a.humans[0]
    for res in a.resolutions:
        variants = variants_at(res)
        fractions = [f for f, k in variants if k != "pallas"]
        for n in a.num_envs:
            row = {}
            for phys in a.physics:
                for (frac, kernel), who in itertools.product(variants, a.humans):
                    cfg = EnvConfig(**{**base.__dict__, "num_envs": n, "resolution": res,
                                       "physics": phys, "cull_fraction": frac,
                                       "ray_kernel": kernel, "human": who})
                    try:
                        r = {"physics": phys, "cull_fraction": frac, "ray_kernel": kernel,
                             "human": who,
                             **measure_jax(GesThorEnv, cfg, a.steps, a.repeats, loaded[who])}
                    except Exception as exc:  # noqa: BLE001 - the opt-in kernel may not compile
                        if kernel != "pallas":
                            raise
                        print(f"failed ray_kernel=pallas at {n} envs, {res}x{res}: "
                              f"{type(exc).__name__}: {str(exc)[:300]}", flush=True)
                        continue
                    if a.breakdown:
                        r.update(breakdown(cfg, a.steps, loaded[who]))
                    if phys == base.physics and (frac, kernel) == variants[0] and who == "rigid":
                        ours[(n, res)] = r["steps_per_s"]
                    row[phys, frac, kernel, who] = r
                    results["gesjax"].append(r)
                    print(json.dumps(r), flush=True)
                    write(results, a.out_dir)
                    if who == a.humans[-1] and len(a.humans) > 1 and all(
                            (phys, frac, kernel, h) in row for h in HUMANS):
                        rigid, art = (row[phys, frac, kernel, h] for h in HUMANS)
                        results["human_ratio"].append(
                            {"num_envs": n, "resolution": res, "physics": phys,
                             "cull_fraction": frac, "ray_kernel": kernel,
                             "rigid_steps_per_s": rigid["steps_per_s"],
                             "articulated_steps_per_s": art["steps_per_s"],
                             "ratio": art["steps_per_s"] / rigid["steps_per_s"],
                             "rigid_compile_s": rigid["compile_s"],
                             "articulated_compile_s": art["compile_s"]})
                        print(json.dumps(results["human_ratio"][-1]), flush=True)
                        write(results, a.out_dir)
                xla_kernel = [k for f, k in variants if k != "pallas"]
                if 0 in fractions and len(fractions) > 1 and (phys, 0.0, "xla", first) in row:
                    culled = [f for f in fractions if f][0]
                    full, cut = row[phys, 0.0, "xla", first], row[phys, culled, "xla", first]
                    results["cull_ratio"].append(
                        {"num_envs": n, "resolution": res, "physics": phys, "cull_fraction": culled,
                         "full_steps_per_s": full["steps_per_s"],
                         "culled_steps_per_s": cut["steps_per_s"],
                         "ratio": cut["steps_per_s"] / full["steps_per_s"]})
                    print(json.dumps(results["cull_ratio"][-1]), flush=True)
                    write(results, a.out_dir)
                if (phys, 0.0, "pallas", first) in row and xla_kernel:
                    xla = row[phys, fractions[0], "xla", first]
                    pallas = row[phys, 0.0, "pallas", first]
                    results["kernel_ratio"].append(
                        {"num_envs": n, "resolution": res, "physics": phys,
                         "cull_fraction": fractions[0], "xla_steps_per_s": xla["steps_per_s"],
                         "pallas_steps_per_s": pallas["steps_per_s"],
                         "ratio": pallas["steps_per_s"] / xla["steps_per_s"]})
                    print(json.dumps(results["kernel_ratio"][-1]), flush=True)
                    write(results, a.out_dir)
            if len(a.physics) > 1:
                mj, pl = (row[(phys,) + variants[0] + (first,)] for phys in ("mjx", "planar"))
                ratio = {"num_envs": n, "resolution": res, "mjx_steps_per_s": mj["steps_per_s"],
                         "planar_steps_per_s": pl["steps_per_s"],
                         "ratio": pl["steps_per_s"] / mj["steps_per_s"]}
                if a.breakdown:
                    ratio.update(mjx_physics_steps_per_s=mj["physics_steps_per_s"],
                                 planar_physics_steps_per_s=pl["physics_steps_per_s"],
                                 physics_ratio=pl["physics_steps_per_s"] / mj["physics_steps_per_s"])
                results["physics_ratio"].append(ratio)
                print(json.dumps(ratio), flush=True)
                write(results, a.out_dir)
    peers = [] if a.no_peers else a.peers
    for name, peer_cls in (("mjx_ray", mjx_ray_env), ("mjx_kinematics_posing", kinematics_posed_env)):
        if name in peers:
            for res in a.peer_resolutions:
                cfg = EnvConfig(**{**base.__dict__, "num_envs": a.peer_envs, "resolution": res,
                                   "cull_fraction": variants_at(res)[0][0],
                                   "ray_kernel": variants_at(res)[0][1]})
                r = measure_jax(peer_cls, cfg, a.steps, a.repeats, scenes)
                mine = ours.get((a.peer_envs, res)) or measure_jax(
                    GesThorEnv, cfg, a.steps, a.repeats, scenes)["steps_per_s"]
                ours[(a.peer_envs, res)] = mine
                results["peers"].append({"peer": name, **r, "gesjax_steps_per_s": mine,
                                         "ratio": mine / r["steps_per_s"]})
                print(json.dumps(results["peers"][-1]), flush=True)
                write(results, a.out_dir)
    if "cpu_mujoco" in peers:
        for res in a.peer_resolutions:
            env = GesThorEnv(EnvConfig(**{**base.__dict__, "resolution": res}), scenes=scenes)
            r = measure_cpu_mujoco(env, res, a.cpu_seconds)
            best = max((v for (n, rr), v in ours.items() if rr == res), default=None)
            results["peers"].append({"peer": "cpu_mujoco (1 env, 1 core)", "num_envs": 1, **r,
                                     "gesjax_steps_per_s": best,
                                     "ratio": best / r["steps_per_s"] if best else None})
            print(json.dumps(results["peers"][-1]), flush=True)
            write(results, a.out_dir)
    return results


if __name__ == "__main__":
    sys.exit(errors.run(main))
