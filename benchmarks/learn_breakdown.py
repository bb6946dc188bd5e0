"""Where a PPO minibatch's time goes: forward + backward of each part of the policy alone.

The learning phase is most of a training update on the GPU (``train_throughput.py
--breakdown``), and it scales with the samples, so this times its parts on one minibatch of
real Ges-THOR observations ([T, B] = 128 x 256 by default, the minibatch of 1024 envs):

- ``expand``: the stored observation turned into network inputs (uint8/uint16 images back to
  floats, gestures synthesised from their specs at each episode start, one every
  ``EPISODE_STEPS`` steps, and shown at every step), forward only, as the learner runs it;
- one row per encoder branch (``rgb``, ``depth``, ``target``, ``gesture``, ``pose``; with
  ``--image-encoder rgbd`` one ``rgbd`` CNN in place of the first two): the gradient of its
  features' sum with respect to its parameters, on expanded inputs;
- ``gru``: the gradient through the GRU (input matmul once, then the scan over T) and heads,
  on features of the right width;
- ``policy``: the whole ``apply_sequence`` gradient as the learner computes it: the gesture
  of each episode made and encoded once (``encoded_sequence``), the rest expanded as in
  ``expand`` (the loss itself is a few elementwise ops on top);
- ``policy_per_step``: the same gradient with the gesture each step shows encoded at every
  step (``expand``, then ``apply_sequence``: ``PPOConfig(encode_per_episode=False)``).

Each row: compile time apart, then the best of ``--repeats`` timed calls, and its share of
``policy``. Writes ``benchmarks/results/learn_breakdown.{json,md}``.

    python benchmarks/learn_breakdown.py --num-steps 128 --batch 256 --compute-dtype float32 bfloat16
    python benchmarks/learn_breakdown.py --parts rgb depth policy --cnn-impl direct space_to_depth
    python benchmarks/learn_breakdown.py --parts rgb depth rgbd policy --image-encoder separate rgbd
    python benchmarks/learn_breakdown.py --parts gesture policy policy_per_step
"""

from __future__ import annotations

import sys
import json
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp

from gesjax import errors, flags
from gesjax.files import write_text_atomic
from gesjax.experiment import env_fns
from gesjax.ppo.rollout import encoded_sequence, expand_sequence
from gesjax.nn.layers import gru_inputs, gru_update
from gesjax.nn.policy import (BRANCHES, CNN_IMPLS, IMAGE_ENCODERS, RGBD_BRANCHES, PolicyConfig, branches,
                              encode_branch, make_policy)
from gesjax.sim import EnvConfig, GesThorEnv

RESULTS = Path(__file__).resolve().parent / "results"


def device_name() -> str:
    d = jax.devices()[0]
    return getattr(d, "device_kind", d.platform)


def timed(fn, *args, repeats: int) -> tuple[float, float]:
    """(compile seconds, best seconds of one call) of jit(fn)(*args)."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(compiled(*args))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    return compile_s, best


#: Steps between episode starts in the timed minibatch: where the learner synthesizes gestures.
EPISODE_STEPS = 50


def minibatch(env_cfg: EnvConfig, num_steps: int, batch: int, key, policy) -> tuple:
    """(expand, encoded, stored obs [T*B, ...], resets bool[T, B]): fresh episodes of ``batch``
    envs, each repeated over the T steps, a new episode (the same values) every EPISODE_STEPS
    steps. ``expand(stored) -> obs [T, B, ...]`` is the learner's ``expand_sequence``, which makes
    the gestures only at the episode starts (the rest of the cost does not depend on the
    values); ``encoded(params, stored)`` its ``encoded_sequence``, which also encodes them there."""
    fns = env_fns(GesThorEnv(env_cfg), policy)
    obs, _ = jax.jit(fns.reset)(key)
    flat = jax.tree.map(lambda x: jnp.tile(x, (num_steps,) + (1,) * (x.ndim - 1)), obs)
    resets = jnp.broadcast_to((jnp.arange(num_steps) % EPISODE_STEPS == 0)[:, None], (num_steps, batch))

    def unflat(stored):
        return jax.tree.map(lambda x: x.reshape((num_steps, batch) + x.shape[1:]), stored)

    def expand(stored):
        return expand_sequence(fns, unflat(stored), resets)

    def encoded(params, stored):
        return encoded_sequence(fns, params, unflat(stored), resets)

    return expand, encoded, flat, resets


def measure(num_steps: int, batch: int, resolution: int, method: str, room_type: str,
            compute_dtype: str, repeats: int, cnn_impl: str = "direct", parts=None,
            image_encoder: str = "separate") -> list[dict]:
    """One row per part (see the module docstring; ``parts``: only those) for one compute
    dtype, CNN implementation and image encoder."""
    cfg = PolicyConfig(compute_dtype=compute_dtype, cnn_impl=cnn_impl, image_encoder=image_encoder)
    policy = make_policy(cfg)
    k_params, k_env, k_feat = jax.random.split(jax.random.PRNGKey(0), 3)
    params = jax.jit(policy.init)(k_params)
    env_cfg = EnvConfig(room_type=room_type, method=method, resolution=resolution, num_envs=batch)
    expand, encoded, stored, resets = minibatch(env_cfg, num_steps, batch, k_env, policy)
    inputs = jax.tree.map(lambda x: x.reshape((num_steps * batch,) + x.shape[2:]), jax.jit(expand)(stored))

    def branch_grad(name):  # encode_branch reads only params[name]
        loss = lambda p, obs: jnp.sum(encode_branch({name: p}, cfg, obs, name))  # noqa: E731
        return jax.grad(loss), (params["encoder"][name], inputs)

    def gru_grad(p, features):
        def loss(p):
            gx = gru_inputs(p["gru"], features, policy.dtype).reshape(num_steps, batch, -1)

            def step(h, inputs):
                gx_t, reset = inputs
                h = gru_update(p["gru"], jnp.where(reset[:, None], 0.0, h), gx_t, policy.dtype)
                return h, h

            _, out = jax.lax.scan(step, policy.initial_hidden(batch), (gx, resets))
            logits, values = policy.heads(p, out)
            return jnp.sum(logits) + jnp.sum(values)

        return jax.grad(loss)(p)

    def policy_grad(p, stored, per_step=False):
        def loss(p):
            obs = expand(stored) if per_step else encoded(p, stored)
            _, logits, values = policy.apply_sequence(p, policy.initial_hidden(batch), obs, resets)
            return jnp.sum(logits) + jnp.sum(values)

        return jax.grad(loss)(p)

    features = jax.random.normal(k_feat, (num_steps * batch, cfg.feature_dim), jnp.float32)
    jobs = {"expand": lambda: (expand, (stored,))}
    jobs.update({name: (lambda name=name: branch_grad(name)) for name in branches(cfg)})
    jobs["gru"] = lambda: (gru_grad, (params, features))
    jobs["policy"] = lambda: (policy_grad, (params, stored))
    jobs["policy_per_step"] = lambda: (lambda p, s: policy_grad(p, s, per_step=True), (params, stored))
    rows = []
    for name in [n for n in jobs if parts is None or n in parts]:
        fn, args = jobs[name]()
        compile_s, best = timed(fn, *args, repeats=repeats)
        rows.append({"part": name, "compute_dtype": compute_dtype, "cnn_impl": cnn_impl,
                     "image_encoder": image_encoder, "num_steps": num_steps,
                     "batch": batch, "resolution": resolution, "method": method,
                     "compile_s": compile_s, "seconds": best,
                     "samples_per_s": num_steps * batch / best})
        print(json.dumps(rows[-1]), flush=True)
    total = next((r["seconds"] for r in rows if r["part"] == "policy"), float("nan"))
    for row in rows:
        row["share_of_policy"] = row["seconds"] / total
    return rows


def to_markdown(rows: list[dict], device: str) -> str:
    lines = ["# Learning-phase breakdown: forward + backward per part, one minibatch",
             "", f"Device: **{device}** (jax {jax.__version__}). Best of the timed calls; compile apart.",
             f"Minibatch: {rows[0]['num_steps']} steps x {rows[0]['batch']} envs, "
             f"{rows[0]['resolution']}x{rows[0]['resolution']} RGB-D, {rows[0]['method']} gestures.", "",
             "| part | dtype | CNN | image encoder | ms per minibatch | samples/s | share of the policy's "
             "gradient | vs direct | compile (s) |",
             "|---|---|---|---|---:|---:|---:|---:|---:|"]
    key = lambda r: (r["part"], r["compute_dtype"], r.get("image_encoder", "separate"))  # noqa: E731
    direct = {key(r): r["seconds"] for r in rows if r.get("cnn_impl", "direct") == "direct"}
    for r in rows:
        base = direct.get(key(r))
        speedup = f"{base / r['seconds']:.2f}x" if base else "-"
        lines.append(f"| {r['part']} | {r['compute_dtype']} | {r.get('cnn_impl', 'direct')} | "
                     f"{r.get('image_encoder', 'separate')} | "
                     f"{r['seconds'] * 1e3:.1f} | {r['samples_per_s']:,.0f} | {r['share_of_policy']:.0%} | "
                     f"{speedup} | {r['compile_s']:.1f} |")
    lines += ["", "`expand` is forward only; every other row is a gradient. `policy` includes `expand`, "
              "encoding each episode's gesture once; `policy_per_step` encodes the shown one every step.",
              "Shares are of the policy gradient with the same image encoder.",
              "`vs direct`: the direct CNN's time over this row's, same part, dtype and encoder, same run "
              "(`space_to_depth` computes the same function; see `gesjax.nn.layers.conv2d_space_to_depth`)."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--num-steps", type=flags.positive_int, default=128)
    p.add_argument("--batch", type=flags.positive_int, default=256, help="envs in the minibatch (num_envs / minibatches)")
    p.add_argument("--resolution", type=flags.resolution, default=64)
    p.add_argument("--method", type=flags.method, default="referencing")
    p.add_argument("--room-type", type=flags.room_type, default="kitchen")
    p.add_argument("--compute-dtype", nargs="+", default=["float32"])
    p.add_argument("--cnn-impl", nargs="+", default=["auto"], choices=CNN_IMPLS,
                   help="CNN implementation(s) to compare: auto (as training runs), direct and/or "
                        "space_to_depth (one set of rows each, named by the implementation it ran)")
    p.add_argument("--image-encoder", nargs="+", default=["separate"], choices=IMAGE_ENCODERS,
                   help="separate RGB and depth CNNs (the original's structure) and/or one rgbd CNN")
    p.add_argument("--parts", nargs="+",
                   choices=("expand",) + BRANCHES + RGBD_BRANCHES[:1] + ("gru", "policy", "policy_per_step"),
                   help="time only these parts (default: all)")
    p.add_argument("--repeats", type=flags.positive_int, default=5)
    p.add_argument("--out", type=Path, default=RESULTS / "learn_breakdown")
    args = p.parse_args(argv)
    impls = list(dict.fromkeys(PolicyConfig(cnn_impl=i).resolved_cnn_impl() for i in args.cnn_impl))
    device, rows = device_name(), []
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for dtype in args.compute_dtype:
        for impl in impls:
            for encoder in args.image_encoder:
                rows += measure(args.num_steps, args.batch, args.resolution, args.method,
                                args.room_type, dtype, args.repeats, impl, args.parts, encoder)
            # After every set of rows: a cut-off run keeps what it measured.
            write_text_atomic(args.out.with_suffix(".json"), json.dumps(
                {"device": device, "jax": jax.__version__, "host": platform.node(), "rows": rows}, indent=1))
            write_text_atomic(args.out.with_suffix(".md"), to_markdown(rows, device))
    print(to_markdown(rows, device))


if __name__ == "__main__":
    sys.exit(errors.run(main))
