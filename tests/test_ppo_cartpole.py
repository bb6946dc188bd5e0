"""Recurrent PPO on CartPole-v1: learning, exact resume, checkpoint validation, NaN stop."""

import dataclasses
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from cartpole import make_env, make_mlp_policy
from gesjax.ppo import CheckpointError, NonFiniteLossError, PPOConfig, RunBatch, fit, make_trainer
from gesjax.ppo.batch import split_states, stack_states

pytestmark = pytest.mark.slow  # trains to convergence

CFG = PPOConfig(num_envs=32, num_steps=128, total_steps=80 * 32 * 128, num_updates_per_chunk=10,
                num_minibatches=8, lr=2.5e-3, clip_eps=0.2, clip_value_loss=False, ent_coef=0.0)
POLICY = make_mlp_policy(4, 2, hidden=(64,), gru_size=64, head_hidden=64)


@pytest.fixture(scope="module")
def trainer():
    return make_trainer(make_env(CFG.num_envs), POLICY, CFG, run_config={"env": "CartPole-v1"})


@pytest.fixture(scope="module")
def batch(trainer):
    """A batch of one run; every test starts its own state (``start``), one compile serves all."""
    return RunBatch(trainer, [0])


def start(trainer, seed: int):
    return stack_states([trainer.init(jax.random.PRNGKey(seed))])


def one_run(state, history):
    """The single run's TrainState and metrics of a batch of one."""
    return split_states(state)[0], [rows[0] for rows in history]


@pytest.fixture(scope="module")
def learned(batch):
    return one_run(*fit(batch, batch.init()))


@pytest.mark.slow
def test_ppo_solves_cartpole(learned):
    ts, history = learned
    assert len(history) == CFG.num_chunks == 8 and int(ts.update) == CFG.num_updates
    first, last = history[0], history[-1]
    assert first["charts/episodic_return"] < 100
    assert last["charts/episodic_return"] >= 475, [round(h["charts/episodic_return"], 1) for h in history]
    assert last["charts/episodes"] >= CFG.num_envs  # the mean is over many finished episodes
    assert last["charts/learning_rate"] == pytest.approx(0.0, abs=1e-9)
    assert all(np.isfinite(h["losses/approx_kl"]) and 0 <= h["losses/clipfrac"] <= 1 for h in history)


def _strip_timing(metrics):
    return {k: v for k, v in metrics.items() if k != "charts/SPS"}


def test_resume_matches_uninterrupted_run_exactly(trainer, batch, tmp_path):
    ts, straight = one_run(*fit(batch, start(trainer, 7), num_chunks=3))
    straight_params = ts.params

    path = str(tmp_path / "ckpt.npz")
    _, first_half = one_run(*fit(batch, start(trainer, 7), num_chunks=2, checkpoint_paths=[path]))
    resumed = batch.load([path])
    assert batch.done_updates(resumed) == 2 * CFG.num_updates_per_chunk
    resumed, second_half = one_run(*fit(batch, resumed, num_chunks=1))

    assert [_strip_timing(m) for m in first_half + second_half] == [_strip_timing(m) for m in straight]
    for a, b in zip(jax.tree.leaves(resumed.params), jax.tree.leaves(straight_params)):
        np.testing.assert_array_equal(a, b)
    assert not any(f.startswith(".tmp_ckpt_") for f in os.listdir(tmp_path))


def test_nan_loss_stops_and_keeps_last_good_checkpoint(trainer, batch, tmp_path):
    path = str(tmp_path / "ckpt.npz")
    ts, _ = fit(batch, start(trainer, 3), num_chunks=1, checkpoint_paths=[path])
    good_update = batch.done_updates(ts)
    physics = ts.runner.env_state.physics.at[0, 0].set(jnp.nan)
    ts = ts._replace(runner=ts.runner._replace(env_state=ts.runner.env_state._replace(physics=physics)))
    with pytest.raises(NonFiniteLossError, match=r"training stopped: non-finite seed 0 \(loss nan.*last good checkpoints kept at .*ckpt.npz"):
        fit(batch, ts, num_chunks=2, checkpoint_paths=[path])
    kept = trainer.load(path)
    assert int(kept.update) == good_update


def test_checkpoint_errors_name_file_and_problem(trainer, tmp_path):
    ts = trainer.init(jax.random.PRNGKey(1))
    path = str(tmp_path / "ok.npz")
    trainer.save(path, ts)

    with pytest.raises(CheckpointError, match=r"missing.npz does not exist"):
        trainer.load(str(tmp_path / "missing.npz"))

    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(open(path, "rb").read()[: os.path.getsize(path) // 2])
    with pytest.raises(CheckpointError, match=r"corrupt.npz is corrupt"):
        trainer.load(str(corrupt))

    nan_path = str(tmp_path / "nan.npz")
    bad = ts._replace(params=jax.tree.map(lambda x: x, ts.params))
    bad.params["gru"]["w_h"] = bad.params["gru"]["w_h"].at[0, 0].set(jnp.nan)
    trainer.save(nan_path, bad)
    with pytest.raises(CheckpointError, match=r"nan.npz: array .*'gru'.*'w_h'.* contains NaN"):
        trainer.load(nan_path)

    other = make_trainer(make_env(CFG.num_envs), POLICY, dataclasses.replace(CFG, lr=1e-3),
                         run_config={"env": "CartPole-v1"})
    with pytest.raises(CheckpointError, match=r"ok.npz was written with a different config: ppo.lr: checkpoint 0.0025 vs run 0.001"):
        other.load(path)

    wider = make_trainer(make_env(CFG.num_envs), make_mlp_policy(4, 2, hidden=(64,), gru_size=32, head_hidden=64),
                         CFG, run_config={"env": "CartPole-v1"})
    with pytest.raises(CheckpointError, match=r"ok.npz: array \.params\['actor'\]\[0\]\['w'\] is float32\[64, 64\], the run expects float32\[32, 64\]"):
        wider.load(path)
    loaded = trainer.load(path)
    for a, b in zip(jax.tree.leaves(loaded), jax.tree.leaves(ts)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
