"""Convolution gradients as JAX derives them against their channels-last form
(``gesjax.nn.layers.conv_channels_last_grads``), at the top level of a jit and inside a
``lax.scan`` (where the PPO update computes them), for the Ges-THOR CNN's layers.

XLA's CPU backend runs JAX's own gradient convolutions, which read their operands in other
dimension orders, far slower inside a loop (jax-ml/jax#12868); ``conv2d`` and ``conv1d``
therefore use the channels-last form on the CPU. One row per layer and place: compile apart,
best of ``--repeats`` calls of the gradient for the input and the kernel, and the ratio of
the two forms in the same run. Writes ``results/<device>/conv_gradients.{json,md}``.

    python benchmarks/conv_gradients.py --batch 128 --resolution 32
"""

import sys
import json
import platform
from pathlib import Path

import jax
import jax.numpy as jnp

from gesjax import errors, flags
from gesjax.files import write_text_atomic
from gesjax.nn.layers import conv_channels_last_grads
from gesjax.nn.policy import PolicyConfig
from learn_breakdown import timed
from train_program_size import results_dir
from train_throughput import device_name

RESULTS = Path(__file__).resolve().parent / "results"
SCAN_LENGTH = 4


def jax_conv(x, w, strides, pads):
    return jax.lax.conv_general_dilated(x, w, strides, pads, dimension_numbers=("NHWC", "HWIO", "NHWC"),
                                        preferred_element_type=jnp.float32)


FORMS = {"jax": jax_conv, "channels_last": conv_channels_last_grads}


def layers(cfg: PolicyConfig, resolution: int, batch: int):
    """(name, x shape, kernel shape, stride, pads) of each conv layer of the policy's RGB CNN."""
    size, channels, out = resolution, 3, []
    for i, (c, k, s) in enumerate(zip(cfg.cnn_channels, cfg.cnn_kernels, cfg.cnn_strides)):
        pads = tuple(tuple(p) for p in jax.lax.padtype_to_pads((size, size), (k, k), (s, s), "SAME"))
        out.append((f"conv{i + 1} {k}x{k}/{s}, {channels}->{c} at {size}x{size}", (batch, size, size, channels),
                    (k, k, channels, c), s, pads))
        size, channels = -(-size // s), c
    return out


def gradient(form, strides, pads, in_scan: bool):
    conv = FORMS[form]

    def grads(x, w):
        return jax.grad(lambda x, w: jnp.sum(jax.nn.relu(conv(x, w, strides, pads))), (0, 1))(x, w)

    if not in_scan:
        return grads

    def scanned(x, w):
        def step(carry, _):
            gx, gw = grads(carry[0], carry[1])
            return (carry[0] - 1e-6 * gx, carry[1] - 1e-6 * gw), None
        return jax.lax.scan(step, (x, w), None, length=SCAN_LENGTH)[0]

    return scanned


def measure(batch: int, resolution: int, repeats: int) -> list[dict]:
    rows = []
    key = jax.random.PRNGKey(0)
    for name, x_shape, w_shape, stride, pads in layers(PolicyConfig(), resolution, batch):
        x = jax.random.uniform(key, x_shape)
        w = jax.random.normal(key, w_shape) * 0.1
        for place in ("top level", "in a scan"):
            times = {}
            for form in FORMS:
                compile_s, best = timed(gradient(form, (stride, stride), pads, place == "in a scan"), x, w, repeats=repeats)
                per_gradient = best / (SCAN_LENGTH if place == "in a scan" else 1)
                times[form] = per_gradient
                rows.append({"layer": name, "place": place, "form": form, "batch": batch,
                             "compile_s": compile_s, "seconds_per_gradient": per_gradient})
                print(json.dumps(rows[-1]), flush=True)
            rows[-1]["speedup_over_jax"] = times["jax"] / times["channels_last"]
    return rows


def to_markdown(rows: list[dict], device: str) -> str:
    lines = ["# Convolution gradients: JAX's own against channels-last (input + kernel)", "",
             f"Device: **{device}** (jax {jax.__version__}). Batch {rows[0]['batch']}; best of the timed calls, "
             "per gradient; compile apart.", "",
             "| layer | where | JAX's own (ms) | channels-last (ms) | speedup | compile (s), JAX / channels-last |",
             "|---|---|---:|---:|---:|---|"]
    for own, ours in zip(rows[::2], rows[1::2]):
        lines.append(f"| {own['layer']} | {own['place']} | {own['seconds_per_gradient'] * 1e3:.1f} | "
                     f"{ours['seconds_per_gradient'] * 1e3:.1f} | {ours['speedup_over_jax']:.2f}x | "
                     f"{own['compile_s']:.1f} / {ours['compile_s']:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--batch", type=flags.positive_int, default=128)
    p.add_argument("--resolution", type=flags.resolution, default=32)
    p.add_argument("--repeats", type=flags.positive_int, default=3)
    p.add_argument("--out", type=Path, default=None, help="output stem (default results/<device>/conv_gradients)")
    args = p.parse_args(argv)
    device = device_name()
    rows = measure(args.batch, args.resolution, args.repeats)
    out = args.out or RESULTS / results_dir(device) / "conv_gradients"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out.with_suffix(".json"), json.dumps({"device": device, "jax": jax.__version__,
                                                    "host": platform.node(), "rows": rows}, indent=1) + "\n")
    write_text_atomic(out.with_suffix(".md"), to_markdown(rows, device))
    print(to_markdown(rows, device))


if __name__ == "__main__":
    sys.exit(errors.run(main))
