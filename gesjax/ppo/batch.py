"""A batch of K training runs of one Trainer, and ``fit``, the one host loop that trains it.

``RunBatch(trainer, seeds)`` holds K runs (K = 1 for a plain run) as one stacked TrainState
(every leaf gains a leading [K] axis) and runs ``Trainer.run_chunk`` on all of them in one
compiled call, so K runs cost one compile and share the device. Each run still saves and
loads an ordinary single-run checkpoint (``Trainer.save`` / ``Trainer.load``), so a member of
a batch can be resumed or evaluated on its own.

Members may also differ in what their envs start with (``env_args``, e.g. the gesture
condition of an env that keeps it in its state): then one compiled chunk trains several
methods, each member checkpointing under its own ``run_configs`` record.

``fit(batch, state, on_chunk=..., eval_every=..., on_eval=...)`` runs chunks until the runs
are done, checks them for NaN/Inf, checkpoints them and reports progress through callbacks
(Brax's ``progress_fn``): ``on_chunk(step, metrics)`` after every chunk, ``on_eval(step,
states)`` every ``eval_every`` chunks.
"""

from __future__ import annotations

import time
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from gesjax.ppo.checkpoint import host_array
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
    """The K single-run TrainStates of a stacked one (leading axis K on every leaf), as host
    (numpy) arrays: indexing on the host compiles nothing, where eager indexing on the device
    would compile one op per leaf shape."""
    host = jax.tree.map(host_array, stacked)
    return [jax.tree.map(lambda x, i=i: x[i], host) for i in range(int(host.update.shape[0]))]


def stack_states(states: Sequence[TrainState], shardings=None) -> TrainState:
    """One TrainState with a leading run axis from single-run TrainStates of equal shapes.
    Concrete states are stacked on the host and put on the device (``shardings``: where each
    leaf goes); stacking on the device would compile one op per leaf shape. Traced ones
    (``jax.eval_shape`` of ``RunBatch.init``) are stacked by ``jnp.stack``."""
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(list(states))):
        return jax.tree.map(lambda *xs: jnp.stack(xs), *states)
    host = jax.tree.map(lambda *xs: np.stack([host_array(x) for x in xs]), *states)
    return jax.device_put(host, shardings)


def done_updates(stacked: TrainState) -> int:
    """The PPO updates done by the furthest member of a stacked TrainState."""
    return int(np.max(host_array(stacked.update)))


class RunBatch:
    """K runs of one Trainer trained together in one jitted chunk (one compile).

    A batch of several runs needs a Trainer without a mesh (its runs follow one another on one
    device); a batch of one run may be sharded over the Trainer's mesh (the per-env leaves
    over the mesh's axis behind the run axis). ``run_chunk`` donates its input state unless
    ``donate`` (default: the Trainer's) is off."""

    def __init__(self, trainer: Trainer, seeds: Sequence[int], donate: bool | None = None,
                 env_args: Sequence[dict] | None = None, run_configs: Sequence[dict] | None = None,
                 labels: Sequence[str] | None = None):
        self.trainer = trainer
        if env_args is None:
            self.seeds = check_seeds(seeds)
        else:
            self.seeds = [int(s) for s in seeds]
            check_seeds(sorted(set(self.seeds)))
        k = len(self.seeds)
        if trainer.mesh is not None and k > 1:
            raise ValueError("a batch of several runs runs every run on one device: it cannot batch runs of "
                             "a Trainer with a mesh (multi-device); use one device or train the runs separately")
        self.env_args = [None] * k if env_args is None else list(env_args)
        self.run_configs = [None] * k if run_configs is None else list(run_configs)
        self.labels = [f"seed {s}" for s in self.seeds] if labels is None else list(labels)
        for name, values in (("env_args", self.env_args), ("run_configs", self.run_configs),
                             ("labels", self.labels)):
            if len(values) != k:
                raise ValueError(f"{len(values)} {name} for {k} seeds {self.seeds}")
        if len(set(self.labels)) < k:
            raise ValueError(f"the members of a seed batch must be distinct, got {self.labels}")
        self.shardings = self._stacked_shardings()
        donate = trainer.donate if donate is None else donate
        metric = None if trainer.mesh is None else NamedSharding(trainer.mesh, PartitionSpec())
        self._chunk = jax.jit(self._run_chunks, donate_argnums=(0,) if donate else (),
                              in_shardings=None if self.shardings is None else (self.shardings,),
                              out_shardings=None if self.shardings is None else (self.shardings, metric))
        self._compiled = None

    def _run_chunks(self, stacked: TrainState):
        """``Trainer.run_chunk`` of every member. One member's state is taken out of its run
        axis and put back; several run one after another (``lax.map``), not vmapped: a vmap
        over per-member parameters makes every convolution a grouped one, far slower."""
        if self.size == 1:
            one = lambda tree: jax.tree.map(lambda x: x[None], tree)  # noqa: E731
            return one(self.trainer.run_chunk(jax.tree.map(lambda x: x[0], stacked)))
        return jax.lax.map(self.trainer.run_chunk, stacked)

    def _stacked_shardings(self):
        """The shardings of a stacked state on the Trainer's mesh (None without one)."""
        if self.trainer.mesh is None:
            return None
        return jax.tree.map(lambda s: NamedSharding(s.mesh, PartitionSpec(None, *s.spec)),
                            self.trainer.state_shardings())

    @property
    def size(self) -> int:
        return len(self.seeds)

    def init(self) -> TrainState:
        """A stacked fresh TrainState: member i starts bit for bit as
        ``trainer.init(PRNGKey(seeds[i]), env_args[i])`` (the trainer's compiled init, run once
        per member; a vmapped init never finished executing on XLA:CPU)."""
        return stack_states([self.trainer.init(jax.random.PRNGKey(s), a)
                             for s, a in zip(self.seeds, self.env_args)], self.shardings)

    def compile(self, stacked: TrainState) -> float:
        """Ahead-of-time compile the batched chunk for stacked's shapes; returns the seconds."""
        start = time.perf_counter()
        self._compiled = self._chunk.lower(stacked).compile()
        return time.perf_counter() - start

    def run_chunk(self, stacked: TrainState) -> tuple[TrainState, list[dict]]:
        """num_updates_per_chunk PPO updates of every member in one call (fewer where a run
        ends: ``Trainer._guarded_update``). Returns (stacked', one metrics dict per member):
        floats losses/*, charts/* (see ``Trainer.run_chunk``), params_finite and charts/SPS
        (each member's own rate), ints update and env_steps."""
        cfg = self.trainer.cfg
        fn = self._compiled or self._chunk
        before = host_array(stacked.update).astype(np.int64)  # read now: the call donates it
        start = time.perf_counter()
        stacked, metrics = fn(stacked)
        metrics = {k: host_array(v).astype(np.float64) for k, v in metrics.items()}
        seconds = time.perf_counter() - start
        update = host_array(stacked.update).astype(np.int64)
        sps = (update - before) * cfg.steps_per_update / seconds
        rows = [{**{k: float(v[i]) for k, v in metrics.items()}, "update": int(update[i]),
                 "env_steps": int(update[i]) * cfg.steps_per_update, "charts/SPS": float(sps[i])}
                for i in range(self.size)]
        return stacked, rows

    def split(self, stacked: TrainState) -> list[TrainState]:
        return split_states(stacked)

    def done_updates(self, stacked: TrainState) -> int:
        return done_updates(stacked)

    def save(self, paths: Sequence[str], stacked: TrainState) -> None:
        """One ordinary single-run checkpoint per member (each written atomically)."""
        self._check_paths(paths)
        for path, ts, rc in zip(paths, split_states(stacked), self.run_configs):
            self.trainer.save(path, ts, rc)

    def load(self, paths: Sequence[str]) -> TrainState:
        """Stack single-run checkpoints (validated by ``Trainer.load``); they must be at one step."""
        self._check_paths(paths)
        states = [self.trainer.load(p, rc) for p, rc in zip(paths, self.run_configs)]
        updates = [int(ts.update) for ts in states]
        if len(set(updates)) > 1:
            at = ", ".join(f"{p} at update {u}" for p, u in zip(paths, updates))
            raise ValueError(f"checkpoints of one seed batch must be at the same update: {at}; "
                             "resume them one at a time instead")
        return stack_states(states, self.shardings)

    def _check_paths(self, paths: Sequence[str]) -> None:
        if len(paths) != self.size:
            raise ValueError(f"{len(paths)} checkpoint paths for {self.size} seeds {self.seeds}")

    def check_finite(self, rows: list[dict], checkpoint_paths: Sequence[str] | None = None) -> None:
        """NonFiniteLossError naming the members whose loss or parameters are NaN/Inf."""
        bad = [f"{label} (loss {m['losses/loss']}, params finite: {bool(m['params_finite'])})"
               for label, m in zip(self.labels, rows)
               if not (np.isfinite(m["losses/loss"]) and m["params_finite"] == 1.0)]
        if bad:
            kept = f"; last good checkpoints kept at {', '.join(checkpoint_paths)}" if checkpoint_paths else ""
            raise NonFiniteLossError(f"training stopped: non-finite {', '.join(bad)} after update "
                                     f"{rows[0]['update']}{kept}")


def fit(batch: RunBatch, state: TrainState, num_chunks: int | None = None,
        checkpoint_paths: Sequence[str] | None = None, checkpoint_every: int = 1,
        on_chunk: Callable[[int, list[dict]], None] | None = None, eval_every: int = 0,
        on_eval: Callable[[int, list[TrainState]], None] | None = None):
    """Train ``batch`` from ``state`` for ``num_chunks`` chunks (default: until its runs are done).

    After every chunk: ``on_chunk(env steps per run, [metrics dict of each member])``. Every
    ``eval_every`` chunks (0: never), unless the chunk is the last: ``on_eval(env steps per run,
    [single-run TrainState of each member])``. Checkpoints (one per member, ``checkpoint_paths``)
    are written every ``checkpoint_every`` chunks of an evaluation period, at its end and at
    the end. Raises NonFiniteLossError when a member's loss or parameters are NaN/Inf; that
    chunk is saved for no member, so the last good checkpoints stay on disk.
    Returns (state, [per-chunk list of the members' metrics dicts])."""
    cfg = batch.trainer.cfg
    num_chunks = cfg.chunks_left(done_updates(state)) if num_chunks is None else num_chunks
    period = eval_every or max(num_chunks, 1)
    history = []
    for i in range(num_chunks):
        state, rows = batch.run_chunk(state)
        batch.check_finite(rows, checkpoint_paths)
        history.append(rows)
        step = rows[0]["env_steps"]
        if on_chunk is not None:
            on_chunk(step, rows)
        in_period = i % period + 1
        ends_period = in_period == period or i + 1 == num_chunks
        if checkpoint_paths and (in_period % checkpoint_every == 0 or ends_period):
            batch.save(checkpoint_paths, state)
        if on_eval is not None and eval_every and in_period == period and i + 1 < num_chunks:
            on_eval(step, batch.split(state))
    return state, history
