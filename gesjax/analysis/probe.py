"""Linear probes: does the GRU state encode where the target is?

Labels (documented choice): the target's bearing relative to the agent's heading at the pose
of the last observation the state has seen, as

- ``side``: 1 if the target is to the agent's left (bearing in (0°, 180°)), else 0 (right);
- ``sector8``: eight 45° sectors, sector 0 centred straight ahead, counting counter-clockwise
  (1 = ahead-left, 2 = left, ..., 4 = behind, ..., 7 = ahead-right).

The probe is a one-vs-rest ridge regression on standardized features (closed form, numpy),
its ridge strength picked by k-fold cross-validation inside the fitting half; it is fit on a
random half of the episodes and scored on the other half. Reported beside the accuracy: the
chance level (the majority class's share of the scoring half) and a control fit on shuffled
labels (which should score near chance).
"""

from __future__ import annotations

import numpy as np

LABELS = {"side": 2, "sector8": 8}
ALPHAS = (1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3, 1e4)


def relative_bearing(agent_xy, agent_yaw, target_xy) -> np.ndarray:
    """Radians in [-pi, pi): 0 straight ahead, positive to the agent's left."""
    d = np.asarray(target_xy, np.float64) - np.asarray(agent_xy, np.float64)
    angle = np.arctan2(d[..., 1], d[..., 0]) - np.asarray(agent_yaw, np.float64)
    return (angle + np.pi) % (2 * np.pi) - np.pi


def bearing_labels(bearing, kind: str) -> np.ndarray:
    """Integer classes of a relative bearing (see the module docstring)."""
    bearing = np.asarray(bearing, np.float64)
    if kind == "side":
        return (np.sin(bearing) > 0).astype(np.int64)
    if kind == "sector8":
        return np.floor((bearing + np.pi / 8) / (np.pi / 4)).astype(np.int64) % 8
    raise ValueError(f"unknown label kind {kind!r}; expected one of {tuple(LABELS)}")


def _standardize(fit: np.ndarray, *others: np.ndarray):
    mean, std = fit.mean(axis=0), fit.std(axis=0)
    std = np.where(std > 1e-8, std, 1.0)
    return [(x - mean) / std for x in (fit,) + others]


def ridge_fit(x: np.ndarray, y: np.ndarray, num_classes: int, alpha: float):
    """(weights [D, C], bias [C]) of ridge regression onto ±1 one-hot targets."""
    targets = np.where(np.arange(num_classes)[None] == y[:, None], 1.0, -1.0)
    bias = targets.mean(axis=0)
    xc = x - x.mean(axis=0)
    d = x.shape[1]
    if d <= len(x):
        w = np.linalg.solve(xc.T @ xc + alpha * np.eye(d), xc.T @ (targets - bias))
    else:  # the dual form: N x N instead of D x D
        w = xc.T @ np.linalg.solve(xc @ xc.T + alpha * np.eye(len(x)), targets - bias)
    return w, bias - x.mean(axis=0) @ w


def ridge_predict(model, x: np.ndarray) -> np.ndarray:
    w, b = model
    return np.argmax(x @ w + b, axis=1)


def choose_alpha(x: np.ndarray, y: np.ndarray, num_classes: int, folds: int = 5,
                 alphas=ALPHAS) -> float:
    """The ridge strength with the best k-fold accuracy (ties: the strongest)."""
    folds = max(2, min(folds, len(x)))
    fold = np.arange(len(x)) % folds
    best, best_acc = alphas[-1], -1.0
    for alpha in sorted(alphas, reverse=True):
        acc = np.mean([np.mean(ridge_predict(ridge_fit(x[fold != f], y[fold != f], num_classes, alpha),
                                             x[fold == f]) == y[fold == f]) for f in range(folds)])
        if acc > best_acc + 1e-12:
            best, best_acc = alpha, acc
    return float(best)


def probe_accuracy(features, labels, num_classes: int, seed: int = 0) -> dict:
    """Fit on a random half, score on the other: accuracy, chance, shuffled-label control."""
    x = np.asarray(features, np.float64).reshape(len(features), -1)
    y = np.asarray(labels, np.int64)
    if len(x) != len(y):
        raise ValueError(f"{len(x)} feature rows but {len(y)} labels")
    if len(x) < 8:
        raise ValueError(f"a probe needs at least 8 episodes, got {len(x)}")
    if y.min() < 0 or y.max() >= num_classes:
        raise ValueError(f"labels must lie in [0, {num_classes}), got [{y.min()}, {y.max()}]")
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(x))
    fit, test = order[: len(x) // 2], order[len(x) // 2:]
    x_fit, x_test = _standardize(x[fit], x[test])

    def scored(y_fit):
        alpha = choose_alpha(x_fit, y_fit, num_classes)
        return float(np.mean(ridge_predict(ridge_fit(x_fit, y_fit, num_classes, alpha), x_test) == y[test])), alpha

    accuracy, alpha = scored(y[fit])
    shuffled, _ = scored(rng.permutation(y[fit]))
    counts = np.bincount(y[test], minlength=num_classes)
    return {"accuracy": accuracy, "chance": float(counts.max() / len(test)),
            "shuffled_label_accuracy": shuffled, "alpha": alpha,
            "fit_episodes": int(len(fit)), "test_episodes": int(len(test)),
            "classes": int(num_classes)}


def hidden_state_probe(trajectories, target_xy, ks=(1, 3, 5), kinds=tuple(LABELS), seed: int = 0) -> dict:
    """``{kind: {k: probe_accuracy(...)}}``: decode the target's relative bearing from the GRU
    state after the first ``k`` steps (episodes shorter than ``k`` are left out)."""
    steps, yaw = trajectories.steps, trajectories.yaw
    out: dict = {}
    for kind in kinds:
        out[kind] = {}
        for k in ks:
            if k < 1:
                raise ValueError(f"probe steps must be >= 1, got {k}")
            keep = trajectories.length >= k
            bearing = relative_bearing(steps["xy"][keep, k - 1], yaw[keep, k - 1], np.asarray(target_xy)[keep])
            out[kind][str(k)] = probe_accuracy(steps["hidden"][keep, k - 1], bearing_labels(bearing, kind),
                                               LABELS[kind], seed=seed)
    return out
