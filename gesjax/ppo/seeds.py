"""Several seeds of one Trainer side by side: one jit over a leading seed axis.

``SeedBatch(trainer, seeds)`` stacks K TrainStates (every leaf gains a leading [K] axis)
and runs ``trainer._run_chunk`` on all of them in one compiled call, so K seeds cost one
compile and share the device. Each seed still saves and loads an ordinary single-seed
checkpoint (``Trainer.save`` / ``Trainer.load``), so a seed of a batch can be resumed or
evaluated on its own.

Members may also differ in what their envs start with (``env_args``, e.g. the gesture
condition of an env that keeps it in its state): then one compiled chunk trains several
methods, each member checkpointing under its own ``run_configs`` record.
"""

from __future__ import annotations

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
    """The K single-seed TrainStates of a stacked one (leading axis K on every leaf), as host
    (numpy) arrays: eager indexing on the device compiles one op per leaf shape (4 s for a
    tiny 2-member batch on a CPU)."""
    host = jax.device_get(stacked)
    return [jax.tree.map(lambda x, i=i: x[i], host) for i in range(int(host.update.shape[0]))]


def stack_states(states: Sequence[TrainState]) -> TrainState:
    """One TrainState with a leading seed axis from single-seed TrainStates of equal shapes.
    Concrete states are stacked on the host and put on the device (an eager stack compiles one
    op per leaf shape, a jitted stack a program of its own: 4.4 s and 2 s for a tiny 2-member
    batch on a CPU); traced ones (``jax.eval_shape`` of ``SeedBatch.init``) by ``jnp.stack``."""
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(list(states))):
        return jax.tree.map(lambda *xs: jnp.stack(xs), *states)
    host = jax.device_get(list(states))
    return jax.device_put(jax.tree.map(lambda *xs: np.stack(xs), *host))


def done_updates(stacked: TrainState) -> int:
    """The PPO updates done by the furthest member of a stacked TrainState."""
    return int(np.max(jax.device_get(stacked.update)))


class SeedBatch:
    """K seeds of one Trainer trained together in one jitted chunk (one compile).

    The Trainer must have no mesh (all seeds run on one device). ``run_chunk`` donates its
    input state. Metrics come back per seed: a dict of float arrays [K] (``run_chunk``) or
    a list of K ordinary metrics dicts (``per_seed``, ``train``'s log callback)."""

    def __init__(self, trainer: Trainer, seeds: Sequence[int], donate: bool = True,
                 env_args: Sequence[dict] | None = None, run_configs: Sequence[dict] | None = None,
                 labels: Sequence[str] | None = None):
        if trainer.mesh is not None:
            raise ValueError("SeedBatch runs every seed on one device: it cannot batch seeds of a "
                             "Trainer with a mesh (multi-device); use one device or train seeds separately")
        self.trainer = trainer
        if env_args is None:
            self.seeds = check_seeds(seeds)
        else:
            self.seeds = [int(s) for s in seeds]
            check_seeds(sorted(set(self.seeds)))
        k = len(self.seeds)
        self.env_args = [None] * k if env_args is None else list(env_args)
        self.run_configs = [None] * k if run_configs is None else list(run_configs)
        self.labels = [f"seed {s}" for s in self.seeds] if labels is None else list(labels)
        for name, values in (("env_args", self.env_args), ("run_configs", self.run_configs),
                             ("labels", self.labels)):
            if len(values) != k:
                raise ValueError(f"{len(values)} {name} for {k} seeds {self.seeds}")
        if len(set(self.labels)) < k:
            raise ValueError(f"the members of a seed batch must be distinct, got {self.labels}")
        # The members run one after another inside the one program (lax.map), not vmapped:
        # vmapped, 2 members trained at 9.8k env steps/s each (19.5k together) on an H200,
        # against 69k for one run alone on an H100 (a vmap over per-member parameters makes
        # every convolution a grouped one, the likely cause).
        self._chunk = jax.jit(lambda stacked: jax.lax.map(trainer._run_chunk, stacked),
                              donate_argnums=(0,) if donate else ())
        self._compiled = None

    @property
    def size(self) -> int:
        return len(self.seeds)

    def init(self) -> TrainState:
        """A stacked fresh TrainState: seed s starts bit for bit as ``trainer.init(PRNGKey(s))``
        (the trainer's compiled init, run once per seed; a vmapped init never finished
        executing on XLA:CPU with jax 0.10.2)."""
        return stack_states([self.trainer.init(jax.random.PRNGKey(s), a)
                             for s, a in zip(self.seeds, self.env_args)])

    def compile(self, stacked: TrainState) -> float:
        """Ahead-of-time compile the batched chunk for stacked's shapes; returns the seconds."""
        start = time.perf_counter()
        self._compiled = self._chunk.lower(stacked).compile()
        return time.perf_counter() - start

    def run_chunk(self, stacked: TrainState) -> tuple[TrainState, dict[str, np.ndarray]]:
        """num_updates_per_chunk PPO updates of every seed in one call. Metrics as
        ``Trainer.run_chunk``'s, each a float array [K]; charts/SPS is each seed's own rate."""
        cfg = self.trainer.cfg
        fn = self._compiled or self._chunk
        before = np.asarray(jax.device_get(stacked.update), np.int64)  # read now: the call donates it
        start = time.perf_counter()
        stacked, metrics = fn(stacked)
        metrics = {k: np.asarray(v, np.float64) for k, v in jax.device_get(metrics).items()}
        seconds = time.perf_counter() - start
        update = np.asarray(jax.device_get(stacked.update), np.int64)
        metrics["update"] = update
        metrics["env_steps"] = update * cfg.steps_per_update
        metrics["charts/SPS"] = (update - before) * cfg.steps_per_update / seconds
        return stacked, metrics

    def per_seed(self, metrics: dict[str, np.ndarray]) -> list[dict]:
        """K metrics dicts shaped like ``Trainer.run_chunk``'s (floats; update, env_steps ints)."""
        ints = ("update", "env_steps")
        return [{k: (int(v[i]) if k in ints else float(v[i])) for k, v in metrics.items()}
                for i in range(self.size)]

    def split(self, stacked: TrainState) -> list[TrainState]:
        return split_states(stacked)

    def done_updates(self, stacked: TrainState) -> int:
        return done_updates(stacked)

    def save(self, paths: Sequence[str], stacked: TrainState) -> None:
        """One ordinary single-seed checkpoint per seed (each written atomically)."""
        self._check_paths(paths)
        for path, ts, rc in zip(paths, split_states(stacked), self.run_configs):
            self.trainer.save(path, ts, rc)

    def load(self, paths: Sequence[str]) -> TrainState:
        """Stack single-seed checkpoints (validated by ``Trainer.load``); they must be at one step."""
        self._check_paths(paths)
        states = [self.trainer.load(p, rc) for p, rc in zip(paths, self.run_configs)]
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
        num_chunks = cfg.chunks_left(done_updates(stacked)) if num_chunks is None else num_chunks
        history = []
        for i in range(num_chunks):
            stacked, metrics = self.run_chunk(stacked)
            finite = np.isfinite(metrics["losses/loss"]) & (metrics["params_finite"] == 1.0)
            if not finite.all():
                bad = ", ".join(f"{label} (loss {metrics['losses/loss'][j]}, params finite: "
                                f"{bool(metrics['params_finite'][j])})"
                                for j, label in enumerate(self.labels) if not finite[j])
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
