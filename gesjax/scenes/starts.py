"""Where episodes start: far (geodesic) from the target instance's success set.

No episode starts closer than ``MIN_START_GEODESIC`` to its success set. Where an instance
has start cells ``FAR_START_GEODESIC`` away, an episode starts among them with probability
``FAR_START_PROBABILITY`` and among all its honest cells otherwise, so starts stay spread over
the room while most are far. ``start_weights`` is that distribution over cells, the one the
env samples from (``gesjax.sim.episodes``) and the manifest summarises (``start_summary``).
"""

from __future__ import annotations

import numpy as np

from . import nav
from .catalog import UNREACHABLE

MIN_START_GEODESIC = 1.0
FAR_START_GEODESIC = 2.0
FAR_START_PROBABILITY = 0.9
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def honest_starts(start, geodesic, min_geodesic: float = MIN_START_GEODESIC) -> np.ndarray:
    """bool[I, GH, GW]: start cells at least ``min_geodesic`` from each instance's success set."""
    g = np.asarray(geodesic)
    return np.asarray(start, bool)[None] & (g >= min_geodesic) & (g < UNREACHABLE)


def far_start_share(res: nav.NavResult) -> float:
    """The share of target instances with a start cell ``FAR_START_GEODESIC`` away."""
    far = honest_starts(res.start, res.geodesic, FAR_START_GEODESIC)
    return float(far.reshape(far.shape[0], -1).any(axis=1).mean()) if far.shape[0] else 0.0


def start_weights(start, geodesic, success) -> np.ndarray:
    """float32[I, GH, GW]: the probability of each start cell for an episode of instance k
    (rows sum to 1). An instance with no honest cell (a test room too small for one) starts
    anywhere off its success set it can reach from, or anywhere at all."""
    start = np.asarray(start, bool)
    geodesic = np.asarray(geodesic)
    honest = honest_starts(start, geodesic)
    far = honest_starts(start, geodesic, FAR_START_GEODESIC)
    out = np.zeros(geodesic.shape, np.float64)
    for k in range(geodesic.shape[0]):
        if far[k].any() and honest[k].any():
            out[k] = (FAR_START_PROBABILITY * far[k] / far[k].sum()
                      + (1 - FAR_START_PROBABILITY) * honest[k] / honest[k].sum())
            continue
        for mask in (honest[k], start & (geodesic[k] < UNREACHABLE) & ~np.asarray(success[k]),
                     start):
            if mask.any():
                out[k] = mask / mask.sum()
                break
    return out.astype(np.float32)


def start_summary(res: nav.NavResult) -> dict:
    """Geodesic start distances of a scene's episodes (instances equally likely): quantiles,
    minimum and the share at least ``FAR_START_GEODESIC`` away (for the manifest)."""
    w = start_weights(res.start, res.geodesic, res.success).astype(np.float64)
    if not len(w):
        return {}
    w = w / len(w)
    d = np.asarray(res.geodesic, np.float64)
    sel = w > 0
    d, w = d[sel], w[sel]
    order = np.argsort(d, kind="stable")
    d, cum = d[order], np.cumsum(w[order])
    q = {f"q{int(p * 100):02d}": round(float(d[np.searchsorted(cum, p * cum[-1])]), 3)
         for p in QUANTILES}
    return {**q, "min": round(float(d[0]), 3),
            "far_share": round(float(w[order][d >= FAR_START_GEODESIC].sum() / cum[-1]), 3)}
