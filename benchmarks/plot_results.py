"""Plot the committed GPU results, one figure per card type: env steps/s against num_envs per
resolution, with the renderer alone, training, and the peers as reference points.

    python benchmarks/plot_results.py   # writes benchmarks/results/{h100,h200}/throughput.png
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def _load(name: str) -> dict:
    return json.loads((RESULTS / name).read_text())


def plot_h100() -> Path:
    """The H100's sweep over batch sizes and resolutions through the XLA caster."""
    env = _load("h100/env_throughput.json")
    dev = _load("env_throughput_h100_dev.json")
    render = _load("raycast_throughput.json")
    trainer = _load("h100/train_throughput.json")
    culled = [r for r in _load("h100/env_throughput_224_cull.json")["gesjax"] if r["cull_fraction"]]
    latest_training = _load("h100/train_throughput_gesture_encoding.json")["rows"]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for res, colour in ((64, "tab:blue"), (224, "tab:orange")):
        # one line per physics: rows from before the flag existed ran MJX
        for physics, style in (("mjx", "o-"), ("planar", "^-")):
            rows = sorted((r for r in env["gesjax"] if r["resolution"] == res
                           and r.get("physics", "mjx") == physics), key=lambda r: r["num_envs"])
            if rows:
                ax.plot([r["num_envs"] for r in rows], [r["steps_per_s"] for r in rows], style,
                        color=colour, label=f"gesjax env, {res}x{res} RGB-D, {physics} physics")
        best = {}
        for r in render["rows"]:
            if r["resolution"] == res and r["method"].startswith("fused+plan"):
                best[r["num_envs"]] = max(best.get(r["num_envs"], 0), r["images_per_s"])
        if best:
            ax.plot(sorted(best), [best[n] for n in sorted(best)], "s--", color=colour, alpha=0.5,
                    label=f"renderer alone, {res}x{res}")
    ax.plot([r["num_envs"] for r in trainer["rows"]], [r["sps_median"] for r in trainer["rows"]],
            "D", color="tab:green", label="PPO training, 64x64 (end to end)")
    ax.plot([r["num_envs"] for r in culled], [r["steps_per_s"] for r in culled], "*", ms=11,
            color="tab:orange", label="gesjax env, 224x224, planar, strip culling 0.35")
    ax.plot([r["num_envs"] for r in latest_training], [r["sps_median"] for r in latest_training], "D",
            mfc="none", color="tab:green", label="PPO training, 64x64, gesture encoded once an episode")
    for p in dev["peers"]:
        marker = "v" if p["peer"] == "mjx_ray" else "x"
        ax.plot([p.get("num_envs", 1)], [p["steps_per_s"]], marker, color="black",
                label=f"peer: {p['peer']}, {p['resolution']}x{p['resolution']}")
    ax.axhline(1e6, color="grey", lw=0.8, ls=":")
    ax.text(300, 1.1e6, "goal 1M (64x64)", color="grey", fontsize=8)
    ax.axhline(1e5, color="grey", lw=0.8, ls=":")
    ax.text(300, 1.1e5, "goal 100k (224x224)", color="grey", fontsize=8)
    return _finish(fig, ax, f"gesjax throughput on {env['device']}", RESULTS / "h100" / "throughput.png")


def plot_h200() -> Path:
    """The H200's env at 64x64 (through the XLA caster, posed by mjx.kinematics or by the geom
    poser, and through the Pallas ray kernel) and end-to-end training with two CNNs or one
    RGB-D CNN (through the XLA caster, and one RGB-D CNN through the kernel)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    env_rows = (("h200/env_throughput_cull.json", "o--", None, "XLA caster, mjx.kinematics posing"),
                ("h200/env_throughput_posing.json", "o-", None, "XLA caster"),
                ("h200/env_throughput_ray_kernel.json", "^-", "pallas", "Pallas ray kernel"))
    for name, style, kernel, label in env_rows:
        rows = sorted((r for r in _load(name)["gesjax"] if r["resolution"] == 64 and not r["cull_fraction"]
                       and r.get("ray_kernel") == kernel), key=lambda r: r["num_envs"])
        ax.plot([r["num_envs"] for r in rows], [r["steps_per_s"] for r in rows], style, color="tab:blue",
                label=f"gesjax env, 64x64 RGB-D, planar physics ({label})")
    through_kernel = [r for r in _load("h200/train_throughput_ray_kernel.json")["rows"]
                      if r["ray_kernel"] == "pallas"]
    ax.plot([r["num_envs"] for r in through_kernel], [r["sps_median"] for r in through_kernel], "*",
            ms=11, color="tab:green", label="PPO training, one RGB-D CNN, Pallas ray kernel")
    training = (_load("h200/train_throughput_image_encoder_2048.json")["rows"]
                + _load("h200/train_throughput_rgbd_4096.json")["rows"]
                + _load("h200/train_throughput_separate_4096.json")["rows"])
    for encoder, style, label in (("separate", "D-", "RGB and depth CNNs (default)"),
                                  ("rgbd", "D--", "one RGB-D CNN")):
        rows = sorted((r for r in training if r["image_encoder"] == encoder), key=lambda r: r["num_envs"])
        ax.plot([r["num_envs"] for r in rows], [r["sps_median"] for r in rows], style, color="tab:green",
                mfc="none" if encoder == "rgbd" else None, label=f"PPO training, 64x64, {label}, XLA caster")
    ax.axhline(1e6, color="grey", lw=0.8, ls=":")
    ax.text(2100, 1.03e6, "goal 1M (env, 64x64)", color="grey", fontsize=8)
    ax.axhline(2e5, color="grey", lw=0.8, ls=":")
    ax.text(2100, 2.05e5, "goal 200k (training)", color="grey", fontsize=8)
    return _finish(fig, ax, "gesjax throughput on NVIDIA H200", RESULTS / "h200" / "throughput.png")


def _finish(fig, ax, title: str, out: Path) -> Path:
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("num_envs")
    ax.set_ylabel("steps (or images) per second")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def main() -> list[Path]:
    return [plot_h100(), plot_h200()]


if __name__ == "__main__":
    print(main())
