"""FLOPs and bytes per training env step, from XLA's cost analysis of the training programs at
the GPU's shapes (1024 envs x 128 steps, 64x64 RGB-D, GRU 512, 4 epochs x 4 minibatches), and
what a measured env steps/s makes of them against an H100's peaks.

The programs are lowered and compiled for the CPU backend (this script runs JAX on the CPU
whatever the machine): FLOP counts do not depend on the backend; the bytes are those of XLA:CPU's
fused program (each fusion's operands and results), a stand-in for the GPU's. XLA's analysis
counts a loop's body once, whatever its trip count, so every number comes from programs whose
loops run once:

- the rollout: one step of ``collect`` (its scan's body: the env step and the policy's
  forward for every env). Inside it, work done for selected envs only runs in groups of
  bounded size (``gesjax.selected.map_selected``): the success test of the envs that stop and,
  for the envs whose episode ends, a fresh episode, its final images, its gesture and V of its
  final observation. Lowered with one row a group, then with more rows for one kind at a time,
  the differences give each kind's cost per row, counted at ``--stop-rate`` per env step and
  once per ``--episode-length`` steps;
- the update: the gradient of the PPO loss on a minibatch of one step (its GRU scan runs once,
  and every sample starts an episode, so its gesture is made and encoded), times the epochs; the
  gesture's share (the gradient of the episode encodings alone, ``encoded_sequence``) counted
  only at the episode starts of a ``--num-steps`` rollout; plus Adam's step, once per
  minibatch. GAE (a few element-wise operations per sample) is left out.

The programs are compiled for the CPU unless JAX_PLATFORMS names another backend (e.g.
``JAX_PLATFORMS=cuda`` on a GPU machine: the bytes of the GPU's own fusion; its ray caster then
also reduces each group in one fused min-reduction, without a loop). FLOP counts are the same
on either; the bytes that XLA:CPU's fusion moves are far more than a GPU's (the images' rays
against every geom pass through memory between its fusions), an upper bound. Per-env costs
are checked against a second size (``--check-envs``). Writes
``results/<device>/learner_cost.{json,md}`` (``--out`` names another stem).

    python benchmarks/learner_cost.py --image-encoders separate rgbd --sps separate=120000
    JAX_PLATFORMS=cuda python benchmarks/learner_cost.py --out "$OUT/learner_cost"   # a GPU's bytes
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("JAX_PLATFORMS", "cpu")   # the CPU backend unless told otherwise

import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from gesjax import errors, flags, machine  # noqa: E402
from gesjax.errors import UserError  # noqa: E402
from gesjax.experiment import env_fns  # noqa: E402
from gesjax.files import write_text_atomic  # noqa: E402
from gesjax.nn.policy import CNN_IMPLS, IMAGE_ENCODERS, PolicyConfig, make_policy  # noqa: E402
from gesjax.ppo import PPOConfig, make_trainer  # noqa: E402
from gesjax.ppo.adam import adam_update  # noqa: E402
from gesjax.ppo.rollout import encoded_sequence  # noqa: E402
from gesjax.sim import EnvConfig, GesThorEnv  # noqa: E402
from train_program_size import results_dir  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

#: NVIDIA H100 SXM5 peaks (NVIDIA H100 Tensor Core GPU datasheet; dense, i.e. without the
#: datasheet's 2:4 sparsity doubling): FLOP/s by precision, and HBM3 bytes/s.
H100_SXM = {"fp32": 67e12, "tf32": 494.7e12, "bf16": 989.4e12, "hbm_bytes_per_s": 3.35e12}


def analysed(fn, *args) -> dict:
    """XLA's cost analysis of ``jit(fn)`` compiled for ``args`` (arrays or ShapeDtypeStructs):
    flops, transcendentals, bytes accessed, and the compile's seconds."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    seconds = time.perf_counter() - start
    ca = compiled.cost_analysis()
    ca = ca[0] if isinstance(ca, (list, tuple)) else ca
    return {"flops": float(ca.get("flops", 0.0)), "transcendentals": float(ca.get("transcendentals", 0.0)),
            "bytes": float(ca.get("bytes accessed", 0.0)), "compile_s": seconds}


def loop_free_caster() -> None:
    """The XLA ray caster of this backend reduces each geom group in one fused min-reduction
    (``caster_unroll`` 0, the CPU's default): a GPU's default keeps a running minimum in a
    loop, whose body XLA would count once."""
    machine.row()["caster_unroll"] = 0


def build(args, image_encoder: str, num_envs: int, method: str, stop_rows: int = 1, end_rows: int = 1):
    """A trainer of one-step rollouts over ``num_envs`` envs, its selected-row loops in groups
    of ``stop_rows`` (success tests) and ``end_rows`` (episode ends) rows."""
    env = GesThorEnv(EnvConfig(room_type=args.room_type, method=method, resolution=args.resolution,
                               num_envs=num_envs, ray_kernel="xla", cull_fraction=0.0,
                               stop_capacity=stop_rows, final_obs_capacity=end_rows))
    policy = make_policy(PolicyConfig(gru_size=args.gru_size, compute_dtype=args.compute_dtype,
                                      cnn_impl=args.cnn_impl, image_encoder=image_encoder))
    cfg = PPOConfig(num_envs=num_envs, num_steps=1, total_steps=num_envs, num_minibatches=1,
                    num_epochs=args.num_epochs, final_value_capacity=end_rows)
    fns = env_fns(env, policy)
    return fns, make_trainer(fns, policy, cfg)


def shapes(trainer):
    return jax.eval_shape(trainer._init_state, jax.random.PRNGKey(0))


def rollout_step(args, image_encoder: str, num_envs: int, stop_rows: int = 1, end_rows: int = 1) -> dict:
    """One rollout step of ``num_envs`` envs (``collect``'s loop body)."""
    _, trainer = build(args, image_encoder, num_envs, args.method, stop_rows, end_rows)
    return analysed(trainer._collect_only, shapes(trainer))


def env_step(args, num_envs: int) -> dict:
    """The env's batched step alone (one row a selected-row group)."""
    fns, trainer = build(args, "separate", num_envs, args.method)
    ts = shapes(trainer)
    action = jax.ShapeDtypeStruct((num_envs,), jnp.int32)
    return analysed(fns.step, jax.ShapeDtypeStruct((2,), jnp.uint32), ts.runner.env_state, action)


def minibatch(args, image_encoder: str, batch: int):
    """(trainer, parameters, one-step minibatch buffer) of ``batch`` envs, as shapes."""
    _, trainer = build(args, image_encoder, batch, args.method)
    ts = shapes(trainer)
    return trainer, ts.params, jax.eval_shape(trainer._collect_only, ts)[1]


def minibatch_gradient(args, image_encoder: str, batch: int) -> dict:
    """The PPO loss's value and gradient on a minibatch of ``batch`` envs x one step."""
    trainer, params, buf = minibatch(args, image_encoder, batch)
    target = jax.ShapeDtypeStruct((1, batch), jnp.float32)
    grad = jax.value_and_grad(trainer._minibatch_loss, has_aux=True)
    return analysed(grad, params, (buf, target, target))


def episode_encoding_gradient(args, image_encoder: str, batch: int) -> dict:
    """The part of ``minibatch_gradient`` done once per episode start: its episode inputs made
    and encoded (``encoded_sequence``'s encodings alone, forward and backward; every sample of
    a one-step minibatch starts an episode). The rest of the observation is never computed."""
    trainer, params, buf = minibatch(args, image_encoder, batch)

    def encodings(p, obs, resets):
        encoded = encoded_sequence(trainer.env, p, obs, resets)["encoded"]
        return sum(jnp.sum(v) for v in encoded.values())

    return analysed(jax.grad(encodings), params, buf.obs, buf.resets)


def adam_step(args, image_encoder: str) -> dict:
    """One clipped Adam step on the policy's parameters."""
    _, trainer = build(args, image_encoder, 8, args.method)
    ts, cfg = shapes(trainer), trainer.cfg

    def step(grads, opt, params):
        return adam_update(grads, opt, params, trainer.schedule, cfg.max_grad_norm, eps=cfg.adam_eps)[:2]

    return analysed(step, ts.params, ts.opt_state, ts.params)


KEYS = ("flops", "bytes", "transcendentals")


def per(cost: dict, n: float) -> dict:
    return {k: cost[k] / n for k in KEYS}


def combine(*terms) -> dict:
    """sum of weight x cost over (weight, cost) pairs."""
    return {k: sum(w * c[k] for w, c in terms) for k in KEYS}


def measure(args, image_encoder: str, shared: dict) -> dict:
    """Per env step costs of one image encoder. ``shared`` holds what depends on the env alone
    (the success test's cost per row, the env step), measured with the first encoder."""
    n, rows = args.num_envs, args.group_rows
    batch = n // args.num_minibatches
    programs = {"rollout": rollout_step(args, image_encoder, n),
                "rollout_end_rows": rollout_step(args, image_encoder, n, end_rows=rows),
                "gradient": minibatch_gradient(args, image_encoder, batch),
                "episode_encoding_gradient": episode_encoding_gradient(args, image_encoder, batch),
                "adam": adam_step(args, image_encoder)}
    base = programs["rollout"]
    if not shared:
        programs["rollout_stop_rows"] = rollout_step(args, image_encoder, n, stop_rows=rows)
        programs["env_step"] = env_step(args, n)
        shared["stop_row"] = combine((1 / (rows - 1), programs["rollout_stop_rows"]), (-1 / (rows - 1), base))
        shared["env_step"] = programs["env_step"]
    for name, c in programs.items():
        print(json.dumps({"image_encoder": image_encoder, "program": name, **c}), flush=True)
    stop_row = shared["stop_row"]
    end_row = combine((1 / (rows - 1), programs["rollout_end_rows"]), (-1 / (rows - 1), base))
    # the one-row groups every step of ``base`` runs, taken out: a step where nobody stops or ends
    plain = per(combine((1, base), (-1, stop_row), (-1, end_row)), n)
    rollout = combine((1, plain), (args.stop_rate, stop_row), (1 / args.episode_length, end_row))
    env = per(combine((1, shared["env_step"]), (-1, stop_row)), n)   # its end-row groups are tiny
    t = args.num_steps
    starts = 1 / t + (1 - 1 / t) / args.episode_length     # episode starts per sample of a minibatch
    gesture = per(programs["episode_encoding_gradient"], batch)
    sample = combine((1, per(programs["gradient"], batch)), (-(1 - starts), gesture))
    adam = per(programs["adam"], n * t / args.num_minibatches)   # one Adam step a minibatch
    update = combine((args.num_epochs, sample), (args.num_epochs, adam))
    parts = {"env_step": env, "policy_and_rest_of_rollout": combine((1, plain), (-1, env)),
             "stop_test_per_stop": stop_row, "episode_end_per_end": end_row, "rollout": rollout,
             "gradient_per_sample": sample, "gesture_per_episode_start": gesture, "adam_per_env_step": adam,
             "update": update, "total": combine((1, rollout), (1, update)),
             "learner": combine((1, rollout), (1, update), (-1, env))}
    return {"image_encoder": image_encoder, "programs": programs, "per_env_step": parts}


def size_check(args, image_encoder: str) -> dict:
    """Per-env flops and bytes of the rollout step and the minibatch gradient at --check-envs."""
    n = args.check_envs
    batch = n // args.num_minibatches
    return {"num_envs": n, "rollout": per(rollout_step(args, image_encoder, n), n),
            "gradient": per(minibatch_gradient(args, image_encoder, batch), batch)}


def against_peaks(total: dict, sps: float, dtype: str) -> dict:
    """What ``sps`` env steps/s make of ``total`` (per env step) on an H100 SXM."""
    flops_s, bytes_s = total["flops"] * sps, total["bytes"] * sps
    intensity = total["flops"] / total["bytes"]
    peaks = {"fp32": H100_SXM["fp32"], "tf32": H100_SXM["tf32"], "bf16": H100_SXM["bf16"]}
    matmul = "bf16" if dtype == "bfloat16" else "tf32"   # float32 matmuls run as TF32 by default
    ridge = peaks[matmul] / H100_SXM["hbm_bytes_per_s"]
    return {"sps": sps, "tflop_s": flops_s / 1e12, "tb_s": bytes_s / 1e12,
            "fraction_of_peak": {k: flops_s / v for k, v in peaks.items()},
            "fraction_of_hbm": bytes_s / H100_SXM["hbm_bytes_per_s"], "intensity": intensity,
            "matmul_peak": matmul, "ridge": ridge, "below_ridge": intensity < ridge,
            "sps_at_roofline": min(peaks[matmul] / total["flops"], H100_SXM["hbm_bytes_per_s"] / total["bytes"])}


def to_markdown(result: dict) -> str:
    a = result["settings"]
    cpu = result["backend"] == "cpu"
    bytes_note = ("bytes of XLA:CPU's fused program, an upper bound of a GPU's" if cpu
                  else "bytes of this backend's fused program")
    lines = ["# Learner cost per training env step (XLA cost analysis)", "",
             f"Compiled for the {result['backend']} backend ({result['device']}, jax {result['jax']}; FLOPs as on any "
             f"backend, {bytes_note}) at the GPU's shapes: "
             f"{a['num_envs']} envs x {a['num_steps']} steps, {a['resolution']}x{a['resolution']}, GRU {a['gru_size']}, "
             f"{a['num_epochs']} epochs x {a['num_minibatches']} minibatches, {a['compute_dtype']}, CNN {a['cnn_impl']}, "
             f"{a['method']}; episodes of {a['episode_length']:g} steps, a stop every {1 / a['stop_rate']:g} steps. "
             "The env is the XLA ray caster's (the Pallas kernel is one custom call, which XLA cannot count).",
             "", "| image encoder | part | MFLOP / env step | MB / env step | FLOP / byte |", "|---|---|---:|---:|---:|"]
    names = {"env_step": "env step (no stop, no episode end)", "policy_and_rest_of_rollout": "policy forward and the rest of the rollout",
             "rollout": "rollout (with stops and episode ends)", "update": "update (epochs x forward + backward, Adam)",
             "total": "**total**", "learner": "the total without the env step"}
    for r in result["rows"]:
        p = r["per_env_step"]
        for key, label in names.items():
            c = p[key]
            lines.append(f"| {r['image_encoder']} | {label} | {c['flops'] / 1e6:,.1f} | {c['bytes'] / 1e6:,.2f} | "
                         f"{c['flops'] / c['bytes']:,.1f} |")
    lines += ["", "Per occurrence: | image encoder | success test (per stop) | episode end (fresh episode, final "
              "images, gesture, V of the final obs) | gesture made + encoded, forward + backward (per episode start "
              "in the update) |", "|---|---:|---:|---:|"]
    for r in result["rows"]:
        p = r["per_env_step"]
        lines.append(f"| {r['image_encoder']} | {p['stop_test_per_stop']['flops'] / 1e6:,.1f} MFLOP | "
                     f"{p['episode_end_per_end']['flops'] / 1e6:,.1f} MFLOP | "
                     f"{p['gesture_per_episode_start']['flops'] / 1e6:,.1f} MFLOP |")
    if result["size_checks"]:
        lines += ["", "Per env, against a second size (rollout step / minibatch gradient per sample, MFLOP and MB):", "",
                  "| image encoder | envs | rollout MFLOP | rollout MB | gradient MFLOP | gradient MB |",
                  "|---|---:|---:|---:|---:|---:|"]
        for r, check in zip(result["rows"], result["size_checks"]):
            if check is None:
                continue
            main = {"num_envs": a["num_envs"], "rollout": per(r["programs"]["rollout"], a["num_envs"]),
                    "gradient": per(r["programs"]["gradient"], a["num_envs"] // a["num_minibatches"])}
            for c in (main, check):
                lines.append(f"| {r['image_encoder']} | {c['num_envs']} | {c['rollout']['flops'] / 1e6:,.2f} | "
                             f"{c['rollout']['bytes'] / 1e6:,.3f} | {c['gradient']['flops'] / 1e6:,.2f} | "
                             f"{c['gradient']['bytes'] / 1e6:,.3f} |")
    if result["peaks"]:
        h = H100_SXM
        lines += ["", f"Against an H100 SXM (datasheet, dense): FP32 {h['fp32'] / 1e12:g}, TF32 {h['tf32'] / 1e12:g}, "
                  f"BF16 {h['bf16'] / 1e12:g} TFLOP/s, HBM3 {h['hbm_bytes_per_s'] / 1e12:g} TB/s (float32 matmuls run "
                  "as TF32 by default):", "",
                  "| image encoder, part | measured env steps/s | TFLOP/s | of TF32 / BF16 / FP32 peak | TB/s | of HBM "
                  "| FLOP / byte | ridge | env steps/s at the roofline |",
                  "|---|---:|---:|---|---:|---:|---:|---:|---:|"]
        for name, q in result["peaks"].items():
            f = q["fraction_of_peak"]
            lines.append(f"| {name} | {q['sps']:,.0f} | {q['tflop_s']:.1f} | {f['tf32']:.1%} / {f['bf16']:.1%} / "
                         f"{f['fp32']:.0%} | {q['tb_s']:.2f} | {q['fraction_of_hbm']:.0%} | {q['intensity']:.0f} | "
                         f"{q['ridge']:.0f} ({q['matmul_peak']}) | {q['sps_at_roofline']:,.0f} |")
        if cpu:
            lines += ["", "The CPU's bytes are an upper bound of the GPU's: the HBM share above is an upper bound "
                      "(over 100%: the GPU cannot move that much, so it moves less), the intensity and the roofline's "
                      "env steps/s lower bounds. `JAX_PLATFORMS=cuda` on a GPU gives its own bytes."]
    return "\n".join(lines) + "\n"


def parse_sps(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            raise UserError(f"--sps: expected ENCODER=STEPS_PER_S such as separate=120000, got {item!r}") from None
        if name not in IMAGE_ENCODERS or not out[name] > 0:
            raise UserError(f"--sps {item}: the encoder is one of {', '.join(IMAGE_ENCODERS)}, the rate > 0")
    return out


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--image-encoders", nargs="+", choices=IMAGE_ENCODERS, default=["separate", "rgbd"])
    p.add_argument("--num-envs", type=flags.positive_int, default=1024)
    p.add_argument("--check-envs", type=int, default=256, help="a second size for the per-env check (0: none)")
    p.add_argument("--num-steps", type=flags.positive_int, default=128)
    p.add_argument("--num-minibatches", type=flags.positive_int, default=4)
    p.add_argument("--num-epochs", type=flags.positive_int, default=4)
    p.add_argument("--resolution", type=flags.resolution, default=64)
    p.add_argument("--gru-size", type=flags.positive_int, default=512)
    p.add_argument("--compute-dtype", choices=("float32", "bfloat16"), default="float32")
    p.add_argument("--cnn-impl", choices=CNN_IMPLS, default="space_to_depth", help="default: the GPU's")
    p.add_argument("--method", type=flags.method, default="referencing")
    p.add_argument("--room-type", type=flags.room_type, default="kitchen")
    p.add_argument("--episode-length", type=float, default=50.0, help="mean steps of an episode")
    p.add_argument("--stop-rate", type=float, default=0.04, help="Stop actions per env step")
    p.add_argument("--group-rows", type=int, default=33, help="rows of the larger selected-row groups")
    p.add_argument("--sps", nargs="*", default=[],
                   help="measured training env steps/s per image encoder (ENCODER=STEPS_PER_S), to set the "
                        "cost against the GPU's peaks (default: none)")
    p.add_argument("--out", type=Path, default=None, help="output stem (default results/<device>/learner_cost)")
    args = p.parse_args(argv)
    for n in (args.num_envs, args.check_envs):
        if n and n % args.num_minibatches:
            raise UserError(f"--num-envs and --check-envs must be divisible by --num-minibatches, got {n}")
    if not (args.episode_length >= 1 and 0 <= args.stop_rate <= 1 and 2 <= args.group_rows <= args.num_envs):
        raise UserError("--episode-length must be >= 1, --stop-rate in [0, 1], --group-rows in [2, --num-envs]")
    sps = parse_sps(args.sps)
    loop_free_caster()
    shared, rows, checks = {}, [], []
    for i, encoder in enumerate(args.image_encoders):
        rows.append(measure(args, encoder, shared))
        checks.append(size_check(args, encoder) if args.check_envs and i == 0 else None)
    peaks = {f"{r['image_encoder']}, {part}": against_peaks(r["per_env_step"][part], sps[r["image_encoder"]],
                                                            args.compute_dtype)
             for r in rows if r["image_encoder"] in sps for part in ("total", "learner")}
    device = jax.devices()[0]
    result = {"device": getattr(device, "device_kind", device.platform), "backend": jax.default_backend(),
              "jax": jax.__version__, "host": platform.node(),
              "settings": {k: v for k, v in vars(args).items() if k not in ("out", "sps")},
              "h100_sxm": H100_SXM, "rows": rows, "size_checks": checks, "peaks": peaks}
    out = args.out or RESULTS / results_dir(result["device"]) / "learner_cost"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out.with_suffix(".json"), json.dumps(result, indent=1, default=str) + "\n")
    write_text_atomic(out.with_suffix(".md"), to_markdown(result))
    print(to_markdown(result))


if __name__ == "__main__":
    sys.exit(errors.run(main))
