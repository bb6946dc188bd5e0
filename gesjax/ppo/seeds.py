"""Several seeds of one Trainer side by side: one jit, vmapped over a leading seed axis.

``SeedBatch(trainer, seeds)`` stacks K TrainStates (every leaf gains a leading [K] axis)
and runs ``trainer._run_chunk`` on all of them in one compiled call, so K seeds cost one
compile and share the device. Each seed still saves and loads an ordinary single-seed
checkpoint (``Trainer.save`` / ``Trainer.load``), so a seed of a batch can be resumed or
evaluated on its own.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.ppo.trainer import NonFiniteLossError, Trainer, TrainState


def check_seeds(seeds: Sequence[int]) -> list[int]:
    """The seeds as a list of ints, or a ValueError naming the problem (empty, non-integer, duplicate)."""
    seeds = list(seeds)
    if not seeds:
        raise ValueError("a seed batch needs at least one seed")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
            raise ValueError(f"seeds must be integers, got {s!r}")
    repeated = sorted({int(s) for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise ValueError(f"duplicate seeds {repeated}: each seed of a batch must be distinct")
    return [int(s) for s in seeds]


def split_states(stacked: TrainState) -> list[TrainState]:
    """The K single-seed TrainStates of a stacked one (leading axis K on every leaf)."""
    k = int(stacked.update.shape[0])
    return [jax.tree.map(lambda x, i=i: x[i], stacked) for i in range(k)]


def stack_states(states: Sequence[TrainState]) -> TrainState:
    """One TrainState with a leading seed axis from single-seed TrainStates of equal shapes."""
    return jax.tree.map(lambda *xs: jnp.stack(xs), *states)


class SeedBatch:
    """K seeds of one Trainer trained together in one jitted, vmapped chunk.

    The Trainer must have no mesh (all seeds run on one device). ``run_chunk`` donates its
    input state. Metrics come back per seed: a dict of float arrays [K] (``run_chunk``) or
    a list of K ordinary metrics dicts (``per_seed``, ``train``'s log callback)."""

    def __init__(self, trainer: Trainer, seeds: Sequence[int], donate: bool = True):
        if trainer.mesh is not None:
            raise ValueError("SeedBatch runs every seed on one device: it cannot batch seeds of a "
                             "Trainer with a mesh (multi-device); use one device or train seeds separately")
        self.trainer, self.seeds = trainer, check_seeds(seeds)
        self._chunk = jax.jit(jax.vmap(trainer._run_chunk), donate_argnums=(0,) if donate else ())
        self._compiled = None

    @property
    def size(self) -> int:
        return len(self.seeds)

    def init(self) -> TrainState:
        """A stacked fresh TrainState: seed s starts bit for bit as ``trainer.init(PRNGKey(s))``
        (the trainer's compiled init, run once per seed; a vmapped init never finished
        executing on XLA:CPU with jax 0.10.2)."""
        return stack_states([self.trainer.init(jax.random.PRNGKey(s)) for s in self.seeds])

    def compile(self, stacked: TrainState) -> float:
        """Ahead-of-time compile the vmapped chunk for stacked's shapes; returns the seconds."""
        start = time.perf_counter()
        self._compiled = self._chunk.lower(stacked).compile()
        return time.perf_counter() - start

    def run_chunk(self, stacked: TrainState) -> tuple[TrainState, dict[str, np.ndarray]]:
        """num_updates_per_chunk PPO updates of every seed in one call. Metrics as
        ``Trainer.run_chunk``'s, each a float array [K]; charts/SPS is each seed's own rate."""
        cfg = self.trainer.cfg
        fn = self._compiled or self._chunk
        start = time.perf_counter()
        stacked, metrics = fn(stacked)
        metrics = {k: np.asarray(v, np.float64) for k, v in jax.device_get(metrics).items()}
        seconds = time.perf_counter() - start
        update = np.asarray(jax.device_get(stacked.update), np.int64)
        metrics["update"] = update
        metrics["env_steps"] = update * cfg.steps_per_update
        metrics["charts/SPS"] = np.full(self.size, cfg.num_updates_per_chunk * cfg.steps_per_update / seconds)
        return stacked, metrics

    def per_seed(self, metrics: dict[str, np.ndarray]) -> list[dict]:
        """K metrics dicts shaped like ``Trainer.run_chunk``'s (floats; update, env_steps ints)."""
        ints = ("update", "env_steps")
        return [{k: (int(v[i]) if k in ints else float(v[i])) for k, v in metrics.items()}
                for i in range(self.size)]

    def split(self, stacked: TrainState) -> list[TrainState]:
        return split_states(stacked)

    def save(self, paths: Sequence[str], stacked: TrainState) -> None:
        """One ordinary single-seed checkpoint per seed (each written atomically)."""
        self._check_paths(paths)
        for path, ts in zip(paths, split_states(jax.device_get(stacked))):
            self.trainer.save(path, ts)

    def load(self, paths: Sequence[str]) -> TrainState:
        """Stack single-seed checkpoints (validated by ``Trainer.load``); they must be at one step."""
        self._check_paths(paths)
        states = [self.trainer.load(p) for p in paths]
        updates = [int(ts.update) for ts in states]
        if len(set(updates)) > 1:
            at = ", ".join(f"{p} at update {u}" for p, u in zip(paths, updates))
            raise ValueError(f"checkpoints of one seed batch must be at the same update: {at}; "
                             "resume them one at a time instead")
        return stack_states(states)

    def _check_paths(self, paths: Sequence[str]) -> None:
        if len(paths) != self.size:
            raise ValueError(f"{len(paths)} checkpoint paths for {self.size} seeds {self.seeds}")

    def train(self, stacked: TrainState, num_chunks: int | None = None,
              checkpoint_paths: Sequence[str] | None = None, checkpoint_every: int = 1,
              log: Callable[[list[dict]], None] | None = None):
        """``Trainer.train`` for the batch: log(list of K metrics dicts) after each chunk and
        checkpoint every seed every ``checkpoint_every`` chunks and at the end.

        Raises NonFiniteLossError naming the seeds when any seed's loss or parameters are
        NaN/Inf; that chunk is saved for no seed, so the last good checkpoints stay on disk.
        Returns (stacked, list of per-chunk lists of K metrics dicts)."""
        cfg = self.trainer.cfg
        done = int(np.max(jax.device_get(stacked.update)))
        remaining = math.ceil(max(0, cfg.num_updates - done) / cfg.num_updates_per_chunk)
        num_chunks = remaining if num_chunks is None else num_chunks
        history = []
        for i in range(num_chunks):
            stacked, metrics = self.run_chunk(stacked)
            finite = np.isfinite(metrics["losses/loss"]) & (metrics["params_finite"] == 1.0)
            if not finite.all():
                bad = ", ".join(f"seed {s} (loss {metrics['losses/loss'][j]}, params finite: "
                                f"{bool(metrics['params_finite'][j])})"
                                for j, s in enumerate(self.seeds) if not finite[j])
                kept = f"; last good checkpoints kept at {', '.join(checkpoint_paths)}" if checkpoint_paths else ""
                raise NonFiniteLossError(f"training stopped: non-finite {bad} after update "
                                         f"{int(metrics['update'][0])}{kept}")
            rows = self.per_seed(metrics)
            history.append(rows)
            if log is not None:
                log(rows)
            if checkpoint_paths and ((i + 1) % checkpoint_every == 0 or i + 1 == num_chunks):
                self.save(checkpoint_paths, stacked)
        return stacked, history
