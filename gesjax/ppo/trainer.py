"""The recurrent PPO trainer of one run: rollout + GAE + minibatch epochs as nested lax.scans,
traced into the one chunk program that ``gesjax.ppo.batch.RunBatch`` compiles for K runs."""

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from gesjax.ppo.adam import AdamState, adam_init, adam_update, global_norm
from gesjax.ppo.checkpoint import load_checkpoint, save_checkpoint
from gesjax.ppo.config import PPOConfig
from gesjax.ppo.env import EnvFns
from gesjax.ppo.gae import gae
from gesjax.ppo.losses import ppo_loss
from gesjax.ppo.rollout import (Rollout, Runner, collect, empty_inputs, encodes_per_episode, encoded_sequence,
                               expand_sequence)
from gesjax.ppo.schedules import make_lr_schedule
from gesjax.ppo.value_norm import denormalise, init_value_norm, normalise, std_of, update_value_norm


class TrainState(NamedTuple):
    params: Any
    opt_state: AdamState
    key: jax.Array          # uint32[2] PRNG key
    runner: Runner          # per-env state (sharded over envs on a mesh)
    update: jax.Array       # int32: PPO updates done
    value_norm: Any = ()    # ValueNorm of the returns with PPOConfig.norm_values, else () (no leaves)


class NonFiniteLossError(RuntimeError):
    """Training produced a NaN/Inf loss or parameters; the last good checkpoint is kept."""


LOSS_NAMES = {"loss": "losses/loss", "pg_loss": "losses/policy_loss", "v_loss": "losses/value_loss",
              "entropy": "losses/entropy", "approx_kl": "losses/approx_kl", "clipfrac": "losses/clipfrac",
              "grad_norm": "losses/grad_norm"}


class Trainer:
    """Recurrent PPO for a batched env (EnvFns) and a RecurrentPolicy-like policy.

    The policy needs init(key), initial_hidden(batch), apply_step(params, h, obs, reset) and
    apply_sequence(params, h, obs_seq, resets) (see gesjax.nn.recurrent). With a `mesh`, the
    per-env state is sharded over its first axis and parameters are replicated; XLA then
    averages gradients across devices (the loss is a mean over all envs). It holds the pieces
    of one run (``init``, ``run_chunk``, ``rollout``, ``save``, ``load``); ``RunBatch`` and
    ``fit`` train runs with them, and ``donate`` says whether their chunk reuses its input's
    buffers.
    """

    def __init__(self, env: EnvFns, policy, cfg: PPOConfig, mesh: Mesh | None = None,
                 run_config: dict | None = None, donate: bool = True):
        self.env, self.policy, self.cfg, self.mesh = env, policy, cfg, mesh
        self.run_config = {"ppo": cfg.to_dict(), **(run_config or {})}
        if mesh is not None and cfg.num_envs % mesh.size:
            raise ValueError(f"PPOConfig.num_envs ({cfg.num_envs}) must be divisible by the "
                             f"number of devices in the mesh ({mesh.size})")
        self.schedule = lr_schedule(cfg)
        self.donate = donate
        self._init = jax.jit(self._init_state, out_shardings=self.state_shardings() if mesh is not None else None)
        self._rollout = jax.jit(self._collect_only)

    # ----- state -----------------------------------------------------------------------
    def _init_state(self, key, env_args=None) -> TrainState:
        k_params, k_env, k_train = jax.random.split(key, 3)
        params = self.policy.init(k_params)
        obs, env_state = self.env.reset(k_env, **(env_args or {}))
        n = self.cfg.num_envs
        for leaf in jax.tree.leaves(obs):
            if leaf.ndim == 0 or leaf.shape[0] != n:
                raise ValueError(f"env.reset returned an observation leaf of shape {leaf.shape}; "
                                 f"the batched env must give a leading axis of num_envs = {n}")
        runner = Runner(env_state, obs, self.policy.initial_hidden(n), jnp.ones((n,), bool),
                        jnp.zeros((n,), jnp.float32), jnp.zeros((n,), jnp.int32))
        runner = with_stale_inputs(self.env, runner)
        value_norm = init_value_norm() if self.cfg.norm_values else ()
        return TrainState(params, adam_init(params), k_train, runner, jnp.zeros((), jnp.int32), value_norm)

    def state_shardings(self) -> TrainState:
        """Where each leaf of a TrainState lives on the mesh: the per-env leaves split over its
        axis, everything else replicated."""
        shapes = jax.eval_shape(self._init_state, jax.random.PRNGKey(0))
        replicated = NamedSharding(self.mesh, PartitionSpec())
        batched = NamedSharding(self.mesh, PartitionSpec(self.mesh.axis_names[0]))
        n = self.cfg.num_envs

        def env_axis(leaf):
            return batched if leaf.ndim >= 1 and leaf.shape[0] == n else replicated

        return TrainState(jax.tree.map(lambda _: replicated, shapes.params),
                          jax.tree.map(lambda _: replicated, shapes.opt_state), replicated,
                          jax.tree.map(env_axis, shapes.runner), replicated,
                          jax.tree.map(lambda _: replicated, shapes.value_norm))

    def init(self, key: jax.Array, env_args: dict | None = None) -> TrainState:
        """A fresh TrainState: new params, Adam state, reset envs (every env at an episode start).
        ``env_args`` (arrays, traced: one compile serves all values) go to ``env.reset``, e.g.
        ``{"method": 1}`` for an env whose states carry their gesture condition."""
        return self._init(key, None if env_args is None else
                          {k: jnp.asarray(v) for k, v in env_args.items()})

    # ----- one update ------------------------------------------------------------------
    def _minibatch_loss(self, params, batch):
        buf, adv, ret = batch
        if self.cfg.encode_per_episode and encodes_per_episode(self.env):
            obs = encoded_sequence(self.env, params, buf.obs, buf.resets)
        else:
            obs = expand_sequence(self.env, buf.obs, buf.resets)
        _, logits, values = self.policy.apply_sequence(params, buf.hidden0, obs, buf.resets)
        return ppo_loss(logits, values, buf.actions, buf.logp, buf.values, adv, ret, self.cfg)

    def _value_scale(self, ts: TrainState):
        """The rollout's map from the critic's output to values: de-normalisation by the
        returns' statistics with PPOConfig.norm_values, else None (the output is the value)."""
        return (lambda v: denormalise(ts.value_norm, v)) if self.cfg.norm_values else None

    def _update(self, ts: TrainState):
        cfg = self.cfg
        key, k_roll, k_epochs = jax.random.split(ts.key, 3)
        runner, buf, sums = collect(self.policy, self.env, cfg.gamma, cfg.num_steps, ts.params, ts.runner, k_roll,
                                    cfg.final_value_capacity, self._value_scale(ts))
        adv, ret = gae(buf.rewards, buf.values, buf.dones, buf.last_value, cfg.gamma, cfg.gae_lambda)
        value_norm = ts.value_norm
        if cfg.norm_values:  # the critic's targets and the clipping's centre, normalised
            value_norm = update_value_norm(ts.value_norm, ret)
            ret = normalise(value_norm, ret)
            buf = buf._replace(values=normalise(value_norm, buf.values))
        grad_fn = jax.value_and_grad(self._minibatch_loss, has_aux=True)
        per_mb = cfg.num_envs // cfg.num_minibatches

        def minibatch(carry, env_idx):
            params, opt = carry
            take = lambda x: jnp.take(x, env_idx, axis=1)
            steps = lambda x: take(x)[:cfg.num_steps]  # obs: without obs_T  # noqa: E731
            mb_buf = buf._replace(obs=jax.tree.map(steps, buf.obs), resets=take(buf.resets),
                                  actions=take(buf.actions), logp=take(buf.logp), values=take(buf.values),
                                  rewards=take(buf.rewards), dones=take(buf.dones),
                                  hidden0=jnp.take(buf.hidden0, env_idx, axis=0),
                                  last_value=jnp.take(buf.last_value, env_idx, axis=0))
            (_, metrics), grads = grad_fn(params, (mb_buf, take(adv), take(ret)))
            metrics["grad_norm"] = global_norm(grads)
            params, opt, _ = adam_update(grads, opt, params, self.schedule, cfg.max_grad_norm, eps=cfg.adam_eps)
            return (params, opt), metrics

        def epoch(carry, k):
            order = jax.random.permutation(k, cfg.num_envs).reshape(cfg.num_minibatches, per_mb)
            return jax.lax.scan(minibatch, carry, order)

        (params, opt), metrics = jax.lax.scan(epoch, (ts.params, ts.opt_state),
                                              jax.random.split(k_epochs, cfg.num_epochs))
        metrics = {k: v.mean() for k, v in metrics.items()}
        return TrainState(params, opt, key, runner, ts.update + 1, value_norm), metrics, sums

    def _guarded_update(self, ts: TrainState):
        """``_update`` while ``ts.update < num_updates``, else ``ts`` unchanged with zero
        metrics (a ``lax.cond``): a chunk that reaches the end of the run (a last, shorter
        chunk, or a run resumed off the chunk grid) never performs more updates than
        ``num_updates``, nor one past its learning rate's decay. The metrics gain ``done``
        (1 or 0), to average over the updates done."""
        def update(ts):
            ts, metrics, sums = self._update(ts)
            return ts, {**metrics, "done": jnp.ones((), jnp.float32)}, sums

        shapes = jax.eval_shape(update, ts)[1:]
        skip = lambda ts: (ts, *jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes))  # noqa: E731
        return jax.lax.cond(ts.update < self.cfg.num_updates, update, skip, ts)

    def run_chunk(self, ts: TrainState):
        """num_updates_per_chunk PPO updates of one run (traced; ``RunBatch`` jits it over a
        batch of runs). Returns (ts', metrics): losses/* (means over the chunk's updates),
        charts/* (means over the episodes that ended in the chunk; NaN when none did) and
        params_finite."""
        def body(ts, _):
            ts, metrics, sums = self._guarded_update(ts)
            return ts, (metrics, sums)

        ts, (metrics, sums) = jax.lax.scan(body, ts, None, length=self.cfg.num_updates_per_chunk)
        sums = jax.tree.map(lambda x: x.sum(axis=0), sums)
        done = metrics.pop("done")
        out = {LOSS_NAMES[k]: (v * done).sum() / jnp.maximum(done.sum(), 1.0) for k, v in metrics.items()}
        count = sums["count"]
        mean = lambda s: jnp.where(count > 0, s / jnp.maximum(count, 1.0), jnp.nan)
        out["charts/episodes"] = count
        out["charts/episodic_return"] = mean(sums["return"])
        out["charts/episodic_length"] = mean(sums["length"])
        for name, total in sums.items():
            if name.startswith("episode/"):
                out["charts/" + name[len("episode/"):]] = mean(total)
        out["charts/learning_rate"] = jnp.asarray(self.schedule(ts.opt_state.count), jnp.float32)
        if self.cfg.norm_values:
            out["charts/return_mean"] = ts.value_norm.mean
            out["charts/return_std"] = std_of(ts.value_norm)
        finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(ts.params)]))
        out["params_finite"] = finite.astype(jnp.float32)
        return ts, out

    def _collect_only(self, ts: TrainState):
        key, k_roll = jax.random.split(ts.key)
        runner, buf, _ = collect(self.policy, self.env, self.cfg.gamma, self.cfg.num_steps, ts.params,
                                 ts.runner, k_roll, self.cfg.final_value_capacity, self._value_scale(ts))
        buf = buf._replace(obs=jax.tree.map(lambda x: x[:self.cfg.num_steps], buf.obs))
        return ts._replace(key=key, runner=runner), buf

    # ----- host side -------------------------------------------------------------------
    def rollout(self, ts: TrainState) -> tuple[TrainState, Rollout]:
        """One rollout without an update (jitted): (ts with advanced envs/key, the [T, N] buffer)."""
        return self._rollout(ts)

    def save(self, path: str, ts: TrainState, run_config: dict | None = None) -> None:
        """Atomic checkpoint of the whole TrainState (params, Adam, RNG, envs, step) and config
        (``run_config``: as make_trainer's, for a batch member with its own; default the trainer's)."""
        save_checkpoint(path, without_episode_inputs(ts), self._record(run_config))

    def load(self, path: str, run_config: dict | None = None) -> TrainState:
        """A TrainState read from `path`, validated against this trainer's config (or
        ``run_config``) and shapes."""
        template = jax.eval_shape(self._init_state, jax.random.PRNGKey(0))
        if self.mesh is not None:
            template = jax.tree.map(lambda s, sh: jax.ShapeDtypeStruct(s.shape, s.dtype, sharding=sh),
                                    template, self.state_shardings())
        # A resumed run may be given a new length (its schedule follows): total_steps may differ.
        stored = load_checkpoint(path, without_episode_inputs(template), self._record(run_config),
                                 may_differ=("ppo.total_steps",))
        ts = stored._replace(runner=with_stale_inputs(self.env, stored.runner))
        return ts if self.mesh is None else jax.device_put(ts, self.state_shardings())

    def _record(self, run_config: dict | None) -> dict:
        """What a checkpoint stores and must match: the PPO config and the run's record
        (``run_config`` replaces the trainer's own, e.g. for a member of a method batch)."""
        return self.run_config if run_config is None else {"ppo": self.cfg.to_dict(), **run_config}


def lr_schedule(cfg: PPOConfig):
    """count (Adam steps taken) -> the learning rate of ``cfg``: its ``lr_schedule`` from
    ``peak_lr`` over the run's Adam steps after ``lr_warmup_updates`` of warm-up; constant
    at ``peak_lr`` when ``anneal_lr`` is off."""
    return make_lr_schedule(cfg.schedule_name, cfg.peak_lr, cfg.optimizer_steps, cfg.warmup_steps)


def without_episode_inputs(ts: TrainState) -> TrainState:
    """ts without the runner's episode inputs, as checkpoints store it: a loaded runner marks
    them stale (``with_stale_inputs``), and the next step remakes them from the observations
    (they depend on the episode only), so a checkpoint is no bigger for them."""
    return ts._replace(runner=ts.runner._replace(episode_inputs=(), inputs_stale=()))


def with_stale_inputs(env: EnvFns, runner: Runner) -> Runner:
    """``runner`` with zero episode inputs, every env's marked stale (made at its next step)."""
    if env.episode is None:
        return runner
    n = runner.reset.shape[0]
    return runner._replace(episode_inputs=empty_inputs(env, runner.obs),
                           inputs_stale=jnp.ones((n,), bool))


def make_trainer(env: EnvFns, policy, cfg: PPOConfig, mesh: Mesh | None = None,
                 run_config: dict | None = None, donate: bool = True) -> Trainer:
    """A Trainer; run_config (JSON-able, e.g. env and policy configs) is stored in checkpoints
    and must match on load."""
    return Trainer(env, policy, cfg, mesh, run_config, donate)
