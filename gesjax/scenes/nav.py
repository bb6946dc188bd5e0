"""The 0.25 m navigation grid of a room: its cells, where the agent can stand, which cells
connect, and ``NavResult``, a room's navigation as the loader and the sidecars hold it.

Everything works on world axis-aligned boxes (``lo``, ``hi`` of shape [G, 3]). A cell is
navigable where the agent disc (radius 0.2 m, plus a small margin) at its centre clears the
footprint of every solid geom that reaches into the agent's height range; regions connect
over the 8-connected grid without corner cutting (a diagonal step needs both orthogonal
neighbours navigable). Success sets and geodesics come from ``sight``, the run-time test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .catalog import AGENT_HEIGHT, AGENT_RADIUS, CELL_SIZE

NAV_MARGIN = 0.02
#: The 8 grid moves (di, dj) and their lengths in metres.
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass
class NavResult:
    origin: np.ndarray          # float64[2], world xy of cell (0, 0)'s centre
    navigable: np.ndarray       # bool[GH, GW]
    success: np.ndarray         # bool[I, GH, GW]
    geodesic: np.ndarray        # float32[I, GH, GW]
    start: np.ndarray           # bool[GH, GW]
    main: np.ndarray            # bool[GH, GW], the largest connected navigable region
    reachable: np.ndarray       # bool[I], success set meets the main region


def grid_geometry(width: float, depth: float):
    """(origin xy, (GH, GW)) of the grid tiling a room centred on the origin."""
    gw, gh = int(round(width / CELL_SIZE)), int(round(depth / CELL_SIZE))
    origin = np.array([-width / 2 + CELL_SIZE / 2, -depth / 2 + CELL_SIZE / 2])
    return origin, (gh, gw)


def cell_centres(origin, shape) -> np.ndarray:
    """float64[GH, GW, 2] world xy of every cell centre: origin + (j, i) * CELL_SIZE."""
    gh, gw = shape
    j, i = np.meshgrid(np.arange(gw), np.arange(gh))
    return np.stack([origin[0] + j * CELL_SIZE, origin[1] + i * CELL_SIZE], axis=-1)


def _rect_distance(p, lo, hi):
    """Horizontal distance from points p [..., 2] to rectangles [B, 2] -> [..., B]."""
    d = np.maximum(np.maximum(lo[:, :2] - p[..., None, :], p[..., None, :] - hi[:, :2]), 0.0)
    return np.hypot(d[..., 0], d[..., 1])


def navigable_cells(origin, shape, lo, hi, solid) -> np.ndarray:
    cells = cell_centres(origin, shape)
    sel = solid & (lo[:, 2] < AGENT_HEIGHT) & (hi[:, 2] > 0.0)
    if not sel.any():
        return np.ones(shape, bool)
    d = _rect_distance(cells, lo[sel], hi[sel])
    return (d > AGENT_RADIUS + NAV_MARGIN).all(axis=-1)


def _edges(navigable):
    """Per move: bool[GH, GW] mask of cells whose neighbour along the move is a legal step."""
    gh, gw = navigable.shape
    pad = np.zeros((gh + 2, gw + 2), bool)
    pad[1:-1, 1:-1] = navigable

    def nb(di, dj):
        return pad[1 + di:gh + 1 + di, 1 + dj:gw + 1 + dj]

    out = []
    for di, dj in MOVES:
        ok = navigable & nb(di, dj)
        if di and dj:
            ok = ok & nb(di, 0) & nb(0, dj)
        out.append(ok)
    return out


def _shift(a, di, dj, fill):
    """b[..., i, j] = a[..., i + di, j + dj] (``fill`` outside)."""
    b = np.full_like(a, fill)
    gh, gw = a.shape[-2:]
    si = slice(max(di, 0), gh + min(di, 0))
    ti = slice(max(-di, 0), gh + min(-di, 0))
    sj = slice(max(dj, 0), gw + min(dj, 0))
    tj = slice(max(-dj, 0), gw + min(-dj, 0))
    b[..., ti, tj] = a[..., si, sj]
    return b


def components(navigable) -> np.ndarray:
    """int32[GH, GW] connected-region labels (same moves as the geodesic), -1 off the grid."""
    edges = _edges(navigable)
    gh, gw = navigable.shape
    lab = np.where(navigable, np.arange(gh * gw).reshape(gh, gw), -1)
    while True:
        new = lab
        for (di, dj), ok in zip(MOVES, edges):
            new = np.maximum(new, np.where(ok, _shift(lab, di, dj, -1), -1))
        if np.array_equal(new, lab):
            return lab.astype(np.int32)
        lab = new


