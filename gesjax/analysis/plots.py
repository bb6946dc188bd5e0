"""Matplotlib figures of the analysis (headless: the caller picks the backend, e.g. Agg).

Each function returns a ``matplotlib.figure.Figure``; nothing is shown or saved here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gesjax.report import STOP_LIMITS
from gesjax.scenes import CATEGORIES, CELL_SIZE
from gesjax.scenes.show import furniture
from gesjax.sim.physics import ACTION_NAMES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PATH_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")


def _plt():
    import matplotlib.pyplot as plt
    return plt


def draw_room(ax, scenes, scene: int) -> None:
    """Top-down map of one scene of a SceneBatch on ``ax``: navigable cells and furniture
    (the boxes of ``gesjax.scenes.show``, from the scene's own geom fields)."""
    f = {k: np.asarray(v[scene]) for k, v in scenes.geom_fields.items()}
    geoms, lo, hi = furniture(scenes.mj_model, f)
    nav = np.asarray(scenes.navigable[scene])
    ox, oy = np.asarray(scenes.grid_origin[scene])
    gh, gw = nav.shape
    ax.imshow(np.where(nav, 0.97, 0.55), cmap="gray", vmin=0, vmax=1, origin="lower",
              extent=(ox - CELL_SIZE / 2, ox + (gw - 0.5) * CELL_SIZE,
                      oy - CELL_SIZE / 2, oy + (gh - 0.5) * CELL_SIZE), zorder=0)
    from matplotlib.patches import Rectangle
    for g in geoms:
        if hi[g, 2] < 0.05:
            continue  # rugs
        ax.add_patch(Rectangle((lo[g, 0], lo[g, 1]), hi[g, 0] - lo[g, 0], hi[g, 1] - lo[g, 1],
                               facecolor=(*f["geom_rgba"][g, :3], 0.8), edgecolor=(0.2, 0.2, 0.2),
                               lw=0.4, zorder=1))
    ax.set_xlim(lo[geoms, 0].min() - 0.1, hi[geoms, 0].max() + 0.1)
    ax.set_ylim(lo[geoms, 1].min() - 0.1, hi[geoms, 1].max() + 0.1)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def episode_marks(ax, scenes, episode) -> None:
    s, k = int(episode.scene), int(episode.instance)
    tx, ty = np.asarray(scenes.target_pos)[s, k, :2]
    ax.plot([tx], [ty], marker="*", ms=13, color="gold", mec="black", zorder=6)
    hx, hy = np.asarray(episode.human_xy)
    yaw = float(episode.human_yaw)
    ax.plot([hx], [hy], "o", ms=8, color="tab:brown", mec="black", zorder=6)
    ax.arrow(hx, hy, 0.35 * np.cos(yaw), 0.35 * np.sin(yaw), width=0.03, color="tab:brown", zorder=6)


def _path(ax, traj, i, colour, label) -> None:
    n = int(traj.length[i])
    xy = traj.steps["xy"][i, :n]
    ok = bool(traj.metrics["success"][i])
    ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=1.8, alpha=0.9, zorder=4,
            label=f"{label}: {'success' if ok else 'fail'}, {n} steps")
    ax.plot(xy[:1, 0], xy[:1, 1], "s", color=colour, ms=7, mec="black", zorder=5)
    ax.plot(xy[-1:, 0], xy[-1:, 1], "X" if not ok else "o", color=colour, ms=8, mec="black", zorder=5)


def plot_trajectories(scenes, runs: dict, indices, title: str = "") -> Figure:
    """One panel per episode index: every run's path over the map (square: start, circle:
    successful stop, cross: end without success), the target (star), the human (brown, with
    its facing). ``runs`` maps a label to ``Trajectories`` of the same episodes."""
    plt = _plt()
    indices = list(indices)
    first = next(iter(runs.values()))
    fig, axes = plt.subplots(1, len(indices), figsize=(4.2 * len(indices), 4.4), squeeze=False)
    for ax, i in zip(axes[0], indices):
        ep = first.episode(i)
        draw_room(ax, scenes, int(ep.scene))
        episode_marks(ax, scenes, ep)
        for (label, traj), colour in zip(runs.items(), PATH_COLOURS):
            _path(ax, traj, i, colour, label)
        ax.set_title(f"{scenes.names[int(ep.scene)]}: {CATEGORIES[int(ep.category)]} (episode {i})", fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_gesture_response(traj, i: int, away_deg, title: str = "") -> Figure:
    """An episode over time: the angle between the heading and the bearing to the target
    (``away_deg`` [T]), the action taken, and shading where a gesture was visible."""
    plt = _plt()
    n = int(traj.length[i])
    t = np.arange(n)
    visible = traj.steps["gesture_visible"][i, :n] > 0
    actions = traj.steps["action"][i, :n]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 4.2), sharex=True)
    for ax in (ax1, ax2):
        for s in t[visible]:
            ax.axvspan(s - 0.5, s + 0.5, color="tab:red", alpha=0.18, lw=0)
    ax1.plot(t, np.asarray(away_deg)[:n], "-o", ms=3, color="black")
    ax1.axhline(90, ls="--", color="tab:red", lw=1)
    ax1.set_ylabel("|heading - bearing to target| (deg)")
    ax1.set_ylim(0, 185)
    ax2.step(t, actions, where="mid", color="tab:blue")
    ax2.set_yticks(range(len(ACTION_NAMES)), ACTION_NAMES, fontsize=8)
    ax2.set_xlabel("step (red: rejective gesture visible)")
    ax1.set_title(title or f"episode {i}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_frames(rgb, depth, steps, marked=(), title: str = "") -> Figure:
    """First-person RGB (top) and depth (bottom) at the given steps; ``marked`` steps (e.g. a
    gesture visible) get a red frame."""
    plt = _plt()
    steps = list(steps)
    far = max(float(np.max(depth[steps])), 1e-3)  # one depth scale for the row (1 = 10 m)
    fig, axes = plt.subplots(2, len(steps), figsize=(1.9 * len(steps), 4.0), squeeze=False)
    for c, s in enumerate(steps):
        axes[0, c].imshow(np.clip(rgb[s], 0, 1))
        axes[1, c].imshow(depth[s, ..., 0], cmap="magma", vmin=0, vmax=far)
        axes[0, c].set_title(f"t={s}", fontsize=8, color="tab:red" if s in marked else "black")
        for r in range(2):
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
            if s in marked:
                for spine in axes[r, c].spines.values():
                    spine.set_edgecolor("tab:red")
                    spine.set_linewidth(2.5)
    axes[0, 0].set_ylabel("RGB")
    axes[1, 0].set_ylabel(f"depth (0-{10 * far:.1f} m)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_stop_limits(averages: dict) -> Figure:
    """SR and SPL (percent) against the number of stops allowed, one line per method;
    ``averages`` maps a method to ``{limit: {"SR", "SPL"}}``."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.3))
    x = np.arange(len(STOP_LIMITS))
    for (name, avg), colour in zip(averages.items(), PATH_COLOURS):
        for ax, metric in zip(axes, ("SR", "SPL")):
            ax.plot(x, [avg[lim][metric] for lim in STOP_LIMITS], "-o", color=colour, label=name)
    top = max([avg[lim][m] for avg in averages.values() for lim in STOP_LIMITS for m in ("SR", "SPL")] + [1.0])
    for ax, metric in zip(axes, ("SR", "SPL")):
        ax.set_ylim(0, 1.1 * top)
        ax.set_xticks(x, ["1", "2", "3", "∞"])
        ax.set_xlabel("stops allowed")
        ax.set_ylabel(f"{metric} (%)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_embedding(results: dict) -> Figure:
    """2-D PCA of gesture features coloured by the pointed bearing; one panel per agent
    (``results`` maps a label to ``embedding.embedding_pca`` output)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(results), figsize=(4.4 * len(results), 3.8), squeeze=False)
    for ax, (label, r) in zip(axes[0], results.items()):
        sc = ax.scatter(r["coords"][:, 0], r["coords"][:, 1], c=r["bearing_deg"], cmap="coolwarm", s=14,
                        vmin=-90, vmax=90)
        ev = r["explained_variance"]
        ax.set_xlabel(f"PC1 ({100 * ev[0]:.0f}%)")
        ax.set_ylabel(f"PC2 ({100 * ev[1]:.0f}%)")
        ax.set_title(f"{label}: R² of bearing from PCs {r['bearing_r2']:.2f} "
                     f"({r['bearing_r2_within_persona']:.2f} within persona)", fontsize=9)
        fig.colorbar(sc, ax=ax, label="pointed bearing (deg, + = human's left)")
    fig.tight_layout()
    return fig


def plot_probe(results: dict) -> Figure:
    """Probe accuracy against steps seen, with chance and the shuffled-label control; one
    panel per label kind, one line per agent (``results``: label -> hidden_state_probe)."""
    plt = _plt()
    kinds = list(next(iter(results.values())))
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.3), squeeze=False)
    for ax, kind in zip(axes[0], kinds):
        for (label, r), colour in zip(results.items(), PATH_COLOURS):
            ks = list(r[kind])
            ax.plot(ks, [100 * r[kind][k]["accuracy"] for k in ks], "-o", color=colour, label=label)
            ax.plot(ks, [100 * r[kind][k]["shuffled_label_accuracy"] for k in ks], ":", color=colour,
                    label=f"{label}, shuffled labels")
            ax.plot(ks, [100 * r[kind][k]["chance"] for k in ks], "--", color="gray", lw=1)
        ax.set_title(f"target bearing ({kind}); dashed: chance", fontsize=9)
        ax.set_xlabel("steps seen (k)")
        ax.set_ylabel("held-out accuracy (%)")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
