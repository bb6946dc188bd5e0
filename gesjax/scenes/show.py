"""Top-down map of a scene: furniture, labelled targets, navigable cells, success regions."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .. import SCENES_DIR
from .catalog import CATEGORIES, CELL_SIZE, ROOM_TYPES
from .loader import load_scenes, world_boxes
from .mjcf import PARK_Z


def furniture(m, fields=None):
    """The world geoms of a scene that stand in the room (not parked, floor or ceiling),
    lowest top first, and every geom's world box (lo, hi [G, 3]). ``m``: the scene's MjModel,
    or the template's with ``fields`` (the scene's ``geom_pos``/``geom_quat``/``geom_size``)."""
    f = {k: np.asarray(fields[k]) if fields is not None else getattr(m, k)
         for k in ("geom_pos", "geom_quat", "geom_size")}
    lo, hi = world_boxes(SimpleNamespace(geom_type=m.geom_type, **f))
    names = [m.geom(g).name for g in range(m.ngeom)]
    live = ((np.asarray(m.geom_bodyid) == 0) & (f["geom_pos"][:, 2] > PARK_Z + 1)
            & ~np.isin(names, ["floor", "ceiling"]))
    return sorted(np.flatnonzero(live), key=lambda g: hi[g, 2]), lo, hi


def draw_scene(name: str, out: Path | str, scenes_dir: Path | str = SCENES_DIR) -> Path:
    """Write a PNG map of scene ``name`` to ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    b = load_scenes(names=[name], scenes_dir=scenes_dir)
    m = b.mj_model
    geoms, lo, hi = furniture(m)
    navigable, start = b.navigable[0], b.start_mask[0]
    success = b.success_mask[0][b.target_valid[0]].any(axis=0)
    origin = b.grid_origin[0]
    gh, gw = navigable.shape

    extent_x = (lo[geoms, 0].min(), hi[geoms, 0].max())
    extent_y = (lo[geoms, 1].min(), hi[geoms, 1].max())
    w, d = extent_x[1] - extent_x[0], extent_y[1] - extent_y[0]
    fig, ax = plt.subplots(figsize=(2.0 + 1.3 * w, 0.8 + 1.3 * d), dpi=110)
    ax.set_facecolor((0.25, 0.25, 0.25))

    for i in range(gh):
        for j in range(gw):
            if not navigable[i, j]:
                continue
            x, y = origin + np.array([j, i]) * CELL_SIZE
            colour = ((0.55, 0.85, 0.55) if success[i, j] else
                      (0.97, 0.97, 0.99) if start[i, j] else (0.95, 0.75, 0.55))
            ax.add_patch(Rectangle((x - CELL_SIZE / 2, y - CELL_SIZE / 2), CELL_SIZE, CELL_SIZE,
                                   facecolor=(*colour, 0.9), edgecolor=(0.6, 0.6, 0.6), lw=0.3, zorder=1))

    target_geoms = set(np.flatnonzero(b.geom_instance[0] >= 0))
    for g in geoms:
        rgba = m.geom_rgba[g].copy()
        solid = m.geom_conaffinity[g] > 0
        alpha = 0.95 if solid else 0.85
        is_target = g in target_geoms
        flat = hi[g, 2] < 0.05 and not solid          # rugs: under the grid
        ax.add_patch(Rectangle(
            (lo[g, 0], lo[g, 1]), hi[g, 0] - lo[g, 0], hi[g, 1] - lo[g, 1],
            facecolor=(*rgba[:3], alpha), zorder=0.5 if flat else 2 + hi[g, 2] * 0.1,
            edgecolor=(0.85, 0.1, 0.1) if is_target else (0.2, 0.2, 0.2),
            lw=1.2 if is_target else 0.5))

    seen = {}
    for k in np.flatnonzero(b.target_valid[0]):
        cat = CATEGORIES[b.target_category[0, k]]
        seen[cat] = seen.get(cat, -1) + 1
        x, y, _ = b.target_pos[0, k]
        ax.plot([x], [y], "o", ms=3, color=(0.85, 0.1, 0.1), zorder=10)
        ax.annotate(f"{cat} {seen[cat]}", (x, y), xytext=(3, 3), textcoords="offset points",
                    fontsize=6.5, zorder=11, color="black",
                    bbox=dict(boxstyle="round,pad=0.15", fc=(1, 1, 1, 0.75), ec="none"))

    ax.set_xlim(extent_x[0] - 0.1, extent_x[1] + 0.1)
    ax.set_ylim(extent_y[0] - 0.1, extent_y[1] + 0.1)
    ax.set_aspect("equal")
    room = ROOM_TYPES[b.room_type[0]]
    n_t = int(b.target_valid[0].sum())
    ax.set_title(f"{name} ({room}, {w - 0.2:.2f} x {d - 0.2:.2f} m, {n_t} targets)\n"
                 "cells: green = success cell of some target, white = start, orange = navigable "
                 "but not a start; red outline = target", fontsize=7.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
