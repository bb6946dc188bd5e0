"""What the gesture encoder makes of pointing gestures: its output for referencing gestures at
targets on a fan of bearings around the human, projected on its two principal components.

A trained referencing agent should lay the gestures out by where they point; how well the two
components predict the pointed direction is reported as R^2 of a linear fit of
(cos, sin) of the bearing, also after removing each persona's mean feature (personas differ in
handedness and style, which can dominate the first components).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.experiment import policy_config
from gesjax.gestures import load_personas, persona_at, reference
from gesjax.nn.policy import _gesture  # the policy's own gesture encoder

BEARINGS_DEG = tuple(range(-90, 91, 15))
TARGET_DISTANCE = 2.5   # metres from the human
TARGET_HEIGHT = 0.9     # metres above the floor (a counter-top object)


def targets_at(bearings_deg, distance: float = TARGET_DISTANCE, height: float = TARGET_HEIGHT) -> np.ndarray:
    """float32[B, 3]: points in the human's frame (x forward, y left) at the given bearings."""
    b = np.deg2rad(np.asarray(bearings_deg, np.float64))
    return np.stack([distance * np.cos(b), distance * np.sin(b), np.full_like(b, height)], -1).astype(np.float32)


def pointing_gestures(persona_split: str = "test", bearings_deg=BEARINGS_DEG, keys_per_persona: int = 2,
                      seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gestures float32[M, 100, 95], bearing in degrees [M], persona index [M]): every persona
    of the split points at every bearing with ``keys_per_persona`` noise draws each."""
    personas = load_personas(persona_split)
    num = int(jax.tree.leaves(personas)[0].shape[0])
    targets = targets_at(bearings_deg)
    p_idx, b_idx, k_idx = np.meshgrid(np.arange(num), np.arange(len(targets)), np.arange(keys_per_persona),
                                      indexing="ij")
    p_idx, b_idx, k_idx = p_idx.ravel(), b_idx.ravel(), k_idx.ravel()
    root = jax.random.PRNGKey(seed)

    @jax.jit
    def make(p, t, k):
        return jax.vmap(lambda p, t, k: reference(jax.random.fold_in(root, k), persona_at(personas, p), t))(p, t, k)

    keys = p_idx * keys_per_persona + k_idx
    gestures = make(jnp.asarray(p_idx), jnp.asarray(targets[b_idx]), jnp.asarray(keys))
    return np.asarray(gestures), np.asarray(bearings_deg, np.float64)[b_idx], p_idx


def encode_gestures(cfg, params, gestures, batch: int = 256) -> np.ndarray:
    """float32[M, gesture_dim]: the policy's gesture features (``params["encoder"]["gesture"]``)."""
    pcfg = policy_config(cfg)
    fn = jax.jit(lambda p, g: _gesture(p, pcfg, g))
    enc = params["encoder"]["gesture"]
    return np.concatenate([np.asarray(fn(enc, jnp.asarray(gestures[i:i + batch])))
                           for i in range(0, len(gestures), batch)])


def pca_2d(x) -> tuple[np.ndarray, np.ndarray]:
    """(coordinates [M, 2] on the first two principal components, their explained-variance
    ratios [2]) by SVD of the centred data."""
    x = np.asarray(x, np.float64)
    xc = x - x.mean(axis=0)
    _, s, vt = np.linalg.svd(xc, full_matrices=False)
    total = float((s ** 2).sum())
    var = s[:2] ** 2 / total if total > 0 else np.zeros(2)
    coords = xc @ vt[:2].T
    if coords.shape[1] < 2:
        coords = np.pad(coords, ((0, 0), (0, 2 - coords.shape[1])))
        var = np.pad(var, (0, 2 - len(var)))
    return coords, var


def bearing_r2(coords, bearing_deg) -> float:
    """R^2 of a least-squares linear fit of (cos, sin) of the bearing from ``coords``."""
    b = np.deg2rad(np.asarray(bearing_deg, np.float64))
    y = np.stack([np.cos(b), np.sin(b)], -1)
    a = np.concatenate([np.asarray(coords, np.float64), np.ones((len(y), 1))], -1)
    w, *_ = np.linalg.lstsq(a, y, rcond=None)
    ss_res = ((y - a @ w) ** 2).sum()
    ss_tot = ((y - y.mean(axis=0)) ** 2).sum()
    return float(1.0 - ss_res / ss_tot) if ss_tot > 0 else 0.0


def centred_per_group(x, group) -> np.ndarray:
    """``x`` minus the mean of its group's rows."""
    x, group = np.asarray(x, np.float64), np.asarray(group)
    out = x.copy()
    for g in np.unique(group):
        out[group == g] -= x[group == g].mean(axis=0)
    return out


def unit_activity(features) -> dict:
    """How much of the encoder's ReLU layer is alive for these gestures: ``active_units`` whose
    output varies at all across them, and ``active_per_gesture``, the mean number of units above
    zero for one gesture. Adam on a wide input with a large shared component (every gesture's
    mean pose) can push most units below zero for every gesture, where they stop learning."""
    f = np.asarray(features)
    return {"active_units": int((f.std(axis=0) > 1e-6).sum()),
            "active_per_gesture": float((f > 0).sum(axis=1).mean()), "gesture_dim": int(f.shape[1])}


def embedding_pca(cfg, params, gestures, bearing_deg, persona) -> dict:
    """PCA of the encoder's output for ``gestures``: coordinates, explained variance, R^2 of the
    bearing from the two components, with and without each persona's mean removed."""
    features = encode_gestures(cfg, params, gestures)
    coords, var = pca_2d(features)
    within, _ = pca_2d(centred_per_group(features, persona))
    return {"coords": coords, "bearing_deg": np.asarray(bearing_deg), "persona": np.asarray(persona),
            "explained_variance": var, "bearing_r2": bearing_r2(coords, bearing_deg),
            "bearing_r2_within_persona": bearing_r2(within, bearing_deg),
            **unit_activity(features)}
