"""The learner's knobs for large batches (``PPOConfig`` fields, ``gesjax.train`` flags): the
learning rate's scaling with the minibatch and its schedules by formula, value-target
normalisation's running statistics against numpy and the trainer's own rollout, its exact
resume, the flags reaching PPOConfig, and checkpoint records unchanged at the defaults."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from cartpole import make_env, make_mlp_policy
from gesjax.experiment import parse_train_args, ppo_config, resolve_defaults
from gesjax.ppo import PPOConfig, RunBatch, fit, lr_schedule, make_trainer
from gesjax.ppo.adam import linear_schedule
from gesjax.ppo.batch import split_states, stack_states
from gesjax.ppo.gae import gae
from gesjax.ppo.rollout import collect
from gesjax.ppo.schedules import make_lr_schedule
from gesjax.ppo.value_norm import denormalise, init_value_norm, normalise, update_value_norm

BASE = dict(num_envs=1024, num_steps=128, num_minibatches=4, total_steps=10_000_000)


@pytest.mark.parametrize("envs, steps, minibatches, scaling, factor", [
    (1024, 128, 4, "sqrt", 1.0),          # the reference minibatch itself
    (4096, 128, 4, "sqrt", 2.0),          # 4x the samples
    (4096, 128, 4, "linear", 4.0),
    (16384, 32, 4, "sqrt", 2.0),          # 131,072 samples a minibatch
    (256, 32, 4, "sqrt", 0.25),           # 2,048: 1/16 of the reference
    (256, 32, 4, "linear", 1 / 16),
    (4096, 128, 16, "linear", 1.0),       # more minibatches, the same minibatch size
    (4096, 128, 4, "none", 1.0),
])
def test_peak_learning_rate_scales_with_the_minibatch(envs, steps, minibatches, scaling, factor):
    cfg = PPOConfig(num_envs=envs, num_steps=steps, num_minibatches=minibatches, total_steps=10_000_000,
                    lr=3e-4, lr_scaling=scaling)
    assert cfg.minibatch_samples == envs * steps // minibatches
    assert cfg.peak_lr == pytest.approx(3e-4 * factor, rel=1e-12)
    # the reference is a setting: halving it doubles the linear rule's rate
    half = dataclasses.replace(cfg, lr_reference_samples=16384)
    expected = {"none": 1.0, "sqrt": math.sqrt(2), "linear": 2.0}[scaling]
    assert half.peak_lr == pytest.approx(cfg.peak_lr * expected, rel=1e-12)


def test_default_schedule_is_the_linear_decay_of_before():
    cfg = PPOConfig(**BASE)
    new, old = lr_schedule(cfg), linear_schedule(cfg.lr, 0.0, cfg.optimizer_steps)
    counts = jnp.arange(0, cfg.optimizer_steps + 5, 7)
    np.testing.assert_array_equal(jax.jit(jax.vmap(new))(counts), jax.jit(jax.vmap(old))(counts))
    constant = lr_schedule(dataclasses.replace(cfg, anneal_lr=False))
    assert float(constant(123)) == cfg.lr


def test_cosine_and_constant_schedules_by_formula():
    steps = 1000
    cosine = make_lr_schedule("cosine", 1e-3, steps)
    ref = optax.cosine_decay_schedule(1e-3, steps)
    for c in (0, 1, 250, 500, 999, 1000, 1500):
        assert float(cosine(c)) == pytest.approx(float(ref(c)), rel=1e-5, abs=1e-9)
        assert float(cosine(c)) == pytest.approx(1e-3 * 0.5 * (1 + math.cos(math.pi * min(c, steps) / steps)),
                                                 rel=1e-5, abs=1e-9)
    assert float(make_lr_schedule("constant", 1e-3, steps)(700)) == 1e-3


@pytest.mark.parametrize("name", ["linear", "cosine", "constant"])
def test_warmup_rises_to_the_peak_then_follows_the_schedule(name):
    peak, total, warm = 2e-3, 1000, 100
    s = make_lr_schedule(name, peak, total, warm)
    ramp = [float(s(c)) for c in range(warm)]
    np.testing.assert_allclose(ramp, peak * (np.arange(warm) + 1) / warm, rtol=1e-6)
    after = make_lr_schedule(name, peak, total - warm)   # the schedule over what is left
    for c in (warm, warm + 1, 400, total - 1, total, total + 50):
        assert float(s(c)) == pytest.approx(float(after(c - warm)), rel=1e-6, abs=1e-12)
    assert float(s(warm)) == pytest.approx(peak)
    if name != "constant":
        assert float(s(total)) == pytest.approx(0.0, abs=1e-12)


def test_trainer_schedule_counts_adam_steps_of_warmup_updates():
    cfg = PPOConfig(**BASE, lr_schedule="cosine", lr_warmup_updates=5, lr_scaling="sqrt",
                    num_epochs=2)
    s = lr_schedule(cfg)
    assert cfg.warmup_steps == 5 * 2 * 4
    assert float(s(cfg.warmup_steps - 1)) == pytest.approx(cfg.peak_lr)
    assert float(s(cfg.optimizer_steps)) == pytest.approx(0.0, abs=1e-12)
    mid = cfg.warmup_steps + (cfg.optimizer_steps - cfg.warmup_steps) // 2
    assert float(s(mid)) == pytest.approx(cfg.peak_lr / 2, rel=1e-3)


def test_running_statistics_match_numpy_on_a_known_sequence():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(16, 8)), rng.normal(-1.0, 0.5, size=(16, 8)),
               rng.exponential(4.0, size=(32, 4)), np.full((16, 8), 7.0)]
    stats = init_value_norm()
    assert float(denormalise(stats, jnp.float32(0.25))) == 0.25   # fresh statistics: the identity
    update = jax.jit(update_value_norm)
    seen = []
    for b in batches:
        stats = update(stats, jnp.asarray(b, jnp.float32))
        seen.append(b.ravel())
        everything = np.concatenate(seen)
        assert float(stats.count) == everything.size
        np.testing.assert_allclose(float(stats.mean), everything.mean(), rtol=1e-5)
        np.testing.assert_allclose(float(stats.var), everything.var(), rtol=1e-4)
    x = jnp.asarray(batches[0][0], jnp.float32)
    np.testing.assert_allclose(denormalise(stats, normalise(stats, x)), x, rtol=1e-5)


# ----- the trainer with value normalisation, on CartPole (cheap to compile) -----------------

CARTPOLE = PPOConfig(num_envs=8, num_steps=16, total_steps=6 * 8 * 16, num_updates_per_chunk=1,
                     num_minibatches=2, lr=2.5e-3, norm_values=True, lr_schedule="cosine", lr_warmup_updates=1)
POLICY = make_mlp_policy(4, 2, hidden=(16,), gru_size=16, head_hidden=16)


@pytest.fixture(scope="module")
def cartpole():
    trainer = make_trainer(make_env(CARTPOLE.num_envs), POLICY, CARTPOLE, run_config={"env": "CartPole-v1"})
    return trainer, RunBatch(trainer, [0])


def test_statistics_are_those_of_the_rollouts_returns(cartpole):
    """After each update, the running statistics are numpy's of every GAE return of the
    rollouts so far, computed with the values the critic's output de-normalises to."""
    trainer, batch = cartpole
    rollout = jax.jit(lambda ts, k: collect(POLICY, trainer.env, CARTPOLE.gamma, CARTPOLE.num_steps, ts.params,
                                            ts.runner, k, 0, trainer._value_scale(ts)))
    ts = trainer.init(jax.random.PRNGKey(4))
    returns = []
    for _ in range(3):
        _, buf, _ = rollout(ts, jax.random.split(ts.key, 3)[1])   # the update's own rollout key
        returns.append(np.asarray(gae(buf.rewards, buf.values, buf.dones, buf.last_value, CARTPOLE.gamma,
                                      CARTPOLE.gae_lambda)[1]).ravel())
        state, _ = fit(batch, stack_states([ts]), num_chunks=1)
        ts = split_states(state)[0]
        seen = np.concatenate(returns)
        assert float(ts.value_norm.count) == seen.size
        np.testing.assert_allclose(float(ts.value_norm.mean), seen.mean(), rtol=1e-4)
        np.testing.assert_allclose(float(ts.value_norm.var), seen.var(), rtol=1e-3)
    assert float(ts.value_norm.mean) > 1.0   # CartPole's returns: far from the fresh mean 0


def test_value_normalised_run_resumes_bit_for_bit(cartpole, tmp_path):
    trainer, batch = cartpole
    straight, rows = fit(batch, batch.init(), num_chunks=4)
    path = str(tmp_path / "ckpt.npz")
    _, first = fit(batch, batch.init(), num_chunks=2, checkpoint_paths=[path])
    resumed, second = fit(batch, batch.load([path]), num_chunks=2)
    timing = lambda hist: [{k: v for k, v in r[0].items() if k != "charts/SPS"} for r in hist]  # noqa: E731
    assert timing(first + second) == timing(rows)
    assert "charts/return_mean" in rows[-1][0] and rows[-1][0]["charts/return_std"] > 0
    for a, b in zip(jax.tree.leaves(split_states(resumed)[0]), jax.tree.leaves(split_states(straight)[0])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # a trainer without value normalisation refuses the checkpoint, naming the setting
    plain = make_trainer(make_env(CARTPOLE.num_envs), POLICY, dataclasses.replace(CARTPOLE, norm_values=False),
                         run_config={"env": "CartPole-v1"})
    with pytest.raises(ValueError, match="ppo.norm_values: checkpoint True vs run '<absent>'"):
        plain.load(path)


# ----- flags and records ---------------------------------------------------------------------

#: The fields a PPOConfig recorded in every checkpoint written before the large-batch knobs.
RECORDED_BEFORE = {"num_envs", "num_steps", "total_steps", "num_updates_per_chunk", "num_epochs",
                   "num_minibatches", "gamma", "gae_lambda", "lr", "anneal_lr", "adam_eps", "clip_eps",
                   "clip_value_loss", "vf_coef", "ent_coef", "max_grad_norm", "norm_adv",
                   "final_value_capacity", "encode_per_episode"}


def test_default_record_is_unchanged_and_new_settings_enter_it():
    cfg = ppo_config(resolve_defaults(parse_train_args([])))
    assert set(cfg.to_dict()) == RECORDED_BEFORE
    tuned = ppo_config(resolve_defaults(parse_train_args(
        ["--lr-scaling", "sqrt", "--lr-schedule", "cosine", "--lr-warmup", "2", "--norm-values",
         "--total-steps", "16384"])))
    assert set(tuned.to_dict()) - RECORDED_BEFORE == {"lr_scaling", "lr_schedule", "lr_warmup_updates",
                                                       "norm_values"}


def test_flags_reach_the_ppo_config():
    cfg = ppo_config(resolve_defaults(parse_train_args(
        ["--num-envs", "64", "--num-steps", "8", "--num-minibatches", "2", "--total-steps", "5120",
         "--lr", "1e-3", "--lr-scaling", "linear", "--lr-reference-samples", "128", "--lr-schedule", "constant",
         "--lr-warmup", "3", "--norm-values", "--no-norm-adv", "--clip-eps", "0.2", "--ent-coef", "0.003",
         "--vf-coef", "1.0", "--max-grad-norm", "2.0"])))
    assert (cfg.lr_scaling, cfg.lr_reference_samples, cfg.lr_schedule, cfg.lr_warmup_updates, cfg.norm_values,
            cfg.norm_adv, cfg.clip_eps, cfg.ent_coef, cfg.vf_coef, cfg.max_grad_norm) == \
        ("linear", 128, "constant", 3, True, False, 0.2, 0.003, 1.0, 2.0)
    assert cfg.peak_lr == pytest.approx(1e-3 * 256 / 128)
    assert float(lr_schedule(cfg)(0)) == pytest.approx(cfg.peak_lr / (3 * 4 * 2))


@pytest.mark.slow
def test_value_normalised_cosine_ppo_solves_cartpole():
    """The learning check of test_ppo_cartpole with the large-batch knobs on: the critic's
    targets normalised (CartPole's discounted returns reach ~100), a warm-up then a cosine."""
    from test_ppo_cartpole import CFG, POLICY
    cfg = dataclasses.replace(CFG, norm_values=True, lr_schedule="cosine", lr_warmup_updates=4)
    trainer = make_trainer(make_env(cfg.num_envs), POLICY, cfg)
    batch = RunBatch(trainer, [0])
    state, history = fit(batch, batch.init())
    last = history[-1][0]
    assert last["charts/episodic_return"] >= 475, [round(h[0]["charts/episodic_return"], 1) for h in history]
    assert last["charts/return_mean"] > 10 and last["charts/learning_rate"] == pytest.approx(0.0, abs=1e-9)
