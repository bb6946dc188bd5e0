"""Statistics of paired per-episode outcomes, shared by the episode records and the analyses."""

from __future__ import annotations

import numpy as np


def paired_difference(a, b, seed: int = 0, resamples: int = 2000) -> dict:
    """Mean of ``a - b`` over paired episodes (in percentage points for 0/1 or SPL values)
    with a 95% bootstrap interval."""
    diff = 100.0 * (np.asarray(a, np.float64) - np.asarray(b, np.float64))
    rng = np.random.default_rng(seed)
    means = diff[rng.integers(0, len(diff), (resamples, len(diff)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return {"mean": float(diff.mean()), "ci95": [float(lo), float(hi)], "episodes": int(len(diff))}
