"""Plot the committed GPU results: env steps/s against num_envs per resolution, with the
renderer alone, training, and the peers as reference points.

    python benchmarks/plot_results.py          # writes benchmarks/results/h100/throughput.png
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


def main() -> Path:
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
            color="tab:orange", label="gesjax env, 224x224, planar, strip culling (session 29)")
    ax.plot([r["num_envs"] for r in latest_training], [r["sps_median"] for r in latest_training], "D",
            mfc="none", color="tab:green", label="PPO training, 64x64 (session 29)")
    for p in dev["peers"]:
        marker = "v" if p["peer"] == "mjx_ray" else "x"
        ax.plot([p.get("num_envs", 1)], [p["steps_per_s"]], marker, color="black",
                label=f"peer: {p['peer']}, {p['resolution']}x{p['resolution']}")
    ax.axhline(1e6, color="grey", lw=0.8, ls=":")
    ax.text(300, 1.1e6, "goal 1M (64x64)", color="grey", fontsize=8)
    ax.axhline(1e5, color="grey", lw=0.8, ls=":")
    ax.text(300, 1.1e5, "goal 100k (224x224)", color="grey", fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("num_envs")
    ax.set_ylabel("steps (or images) per second")
    ax.set_title(f"gesjax throughput on {env['device']}")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, which="both", alpha=0.3)
    out = RESULTS / "h100" / "throughput.png"
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


if __name__ == "__main__":
    print(main())
