"""Trained policies read back from run directories or compact exports, and exported.

A run directory of ``python -m gesjax.train`` holds ``config.json`` and
``checkpoints/latest.npz`` (the whole training state); an export (``gesjax.runs.export``)
holds ``config.json`` and ``checkpoints/params.npz`` (only the policy parameters).
``load_policy`` and ``load_run`` accept either; ``load_runs`` reads several runs of one
config under one policy (what ``gesjax.evaluate`` evaluates with one compile).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax

from gesjax.errors import UserError
from gesjax.evaluation import first_per_scene
from gesjax.experiment import TrainConfig, config_from_dict, env_config, policy_config, run_config_record
from gesjax.nn.policy import make_policy
from gesjax.nn.recurrent import RecurrentPolicy
from gesjax.ppo.checkpoint import CheckpointError, config_diff, load_checkpoint
from gesjax.ppo.checkpoint import read_config as read_checkpoint_config
from gesjax.ppo.trainer import TrainState
from gesjax.runs.export import check_export_dir, export_params, read_exported_params
from gesjax.runs.layout import EXPORT_NAME, RunLoadError, checkpoint_of, read_config
from gesjax.sim import GesThorEnv
from gesjax.sim.eval_sets import load_eval_set, path_for


@dataclass
class LoadedRun:
    """A trained policy and what it needs: its config, an env of one split, its parameters."""

    cfg: TrainConfig
    env: GesThorEnv
    policy: RecurrentPolicy
    params: Any
    checkpoint: Path


def make_env(cfg: TrainConfig, split: str = "test", persona_split: str | None = None) -> GesThorEnv:
    """A one-env GesThorEnv of the run's room type and method on ``split`` (the evaluator
    vmaps it over episodes); ``persona_split`` picks who gestures (None: the split's own)."""
    return GesThorEnv(dataclasses.replace(env_config(cfg, split=split), num_envs=1,
                                          persona_split=persona_split))


def load_policy(run_dir: Path | str) -> tuple[TrainConfig, RecurrentPolicy, Any, Path]:
    """(config, policy, float32 params, checkpoint path) of a run dir or an export."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunLoadError(f"{run_dir}: no such directory")
    try:
        cfg = config_from_dict(read_config(run_dir))
    except (FileNotFoundError, ValueError, TypeError) as e:
        raise RunLoadError(str(e)) from e
    ckpt = checkpoint_of(run_dir)
    policy = make_policy(policy_config(cfg))
    try:
        params = read_params(ckpt, cfg, policy)
    except CheckpointError as e:
        raise RunLoadError(str(e)) from e
    return cfg, policy, params, ckpt


def read_params(ckpt: Path, cfg: TrainConfig, policy: RecurrentPolicy):
    """float32 policy parameters of a full training checkpoint or an export (by its name),
    checked against ``cfg`` and the policy's shapes (CheckpointError otherwise)."""
    if Path(ckpt).name == Path(EXPORT_NAME).name:
        return read_exported_params(ckpt, cfg, policy)
    return read_checkpoint_params(ckpt, cfg, policy)


def read_checkpoint_params(path: Path, cfg: TrainConfig, policy: RecurrentPolicy):
    """The policy parameters of a full training checkpoint, without building the trainer and
    its training envs: the run config stored in the checkpoint must match ``cfg`` (its PPO
    settings are not needed to act), each parameter array the policy's shape, and be finite."""
    stored = read_checkpoint_config(str(path))
    expected = json.loads(json.dumps(run_config_record(cfg), sort_keys=True, default=str))
    diffs = config_diff({k: v for k, v in stored.items() if k != "ppo"}, expected, "config.json")
    if diffs:
        raise CheckpointError(f"checkpoint {path} was written with a different config: {diffs}")
    template = jax.eval_shape(policy.init, jax.random.PRNGKey(0))
    # Only the .params leaves: the Adam state, RNG and env states stay unread.
    state = TrainState(*[None] * len(TrainState._fields))._replace(params=template)
    return load_checkpoint(str(path), state).params


def load_run(run_dir: Path | str, split: str = "test", persona_split: str | None = None) -> LoadedRun:
    """The run's config, an env on ``split``, its policy and parameters (see ``load_policy``)."""
    cfg, policy, params, ckpt = load_policy(run_dir)
    return LoadedRun(cfg=cfg, env=make_env(cfg, split, persona_split), policy=policy,
                     params=params, checkpoint=ckpt)


def eval_episodes(env: GesThorEnv, episodes_per_scene: int):
    """The first ``episodes_per_scene`` saved evaluation episodes of every scene of the env's
    split (``episodes/{split}.npz``)."""
    if episodes_per_scene < 1:
        raise ValueError(f"episodes_per_scene must be >= 1, got {episodes_per_scene}")
    return first_per_scene(load_eval_set(path_for(env.cfg.split), env.scenes), episodes_per_scene)


def export_run(run_dir: Path | str, out_dir: Path | str, precision: str = "float16", flag: str = "--out") -> Path:
    """Exports a run directory's (or another export's) policy to ``out_dir`` (``export_params``)."""
    check_export_dir(out_dir, flag)
    _, _, params, _ = load_policy(run_dir)
    return export_params(read_config(Path(run_dir)), params, out_dir, precision, flag)


def load_runs(sources: list[tuple[Path, Path]]):
    """([config], policy, [params]) of runs (``sources``: (run dir, checkpoint path)) that
    share one config apart from the seed and the method, so that one compiled evaluator
    serves them all; a UserError names the run that differs or cannot be read."""
    configs = []
    for run_dir, ckpt in sources:
        try:
            configs.append(config_from_dict(read_config(run_dir)))
        except (FileNotFoundError, ValueError) as e:
            raise UserError(f"{ckpt}: {e}")
    shared = lambda cfg: {k: v for k, v in run_config_record(cfg).items() if k != "method"}  # noqa: E731
    first = shared(configs[0])
    for (run_dir, _), cfg in zip(sources[1:], configs[1:]):
        if shared(cfg) != first:
            other = shared(cfg)
            diff = {k: (first.get(k), other.get(k)) for k in set(first) | set(other)
                    if first.get(k) != other.get(k)}
            raise UserError(f"--run-dir {run_dir}: its config differs from {sources[0][0]}'s "
                             f"{diff}; evaluate runs of one config together (seeds and methods may differ)")
    policy = make_policy(policy_config(configs[0]))
    params = []
    for (_, ckpt), cfg in zip(sources, configs):
        try:  # validates the run's own config and every array
            params.append(read_params(ckpt, cfg, policy))
        except CheckpointError as e:
            raise UserError(f"cannot evaluate: {e}")
    return configs, policy, params
