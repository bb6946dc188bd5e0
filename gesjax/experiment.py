"""One training experiment's configuration and how its pieces are built from it.

``TrainConfig`` holds every flag of ``python -m gesjax.train``; ``build_trainer`` turns a
config into the env, the policy and the PPO trainer. ``gesjax.train`` and
``gesjax.evaluate`` both build from here, so a checkpoint is always read back into exactly
the structure that wrote it.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from gesjax import machine as machine_defaults
from gesjax.errors import ArgumentParser, UserError
from gesjax.tracking import TRACKERS
from gesjax.nn.policy import CNN_IMPLS, GESTURE_ENCODERS, IMAGE_ENCODERS, PolicyConfig, make_policy
from gesjax.nn.precision import COMPUTE_DTYPES
from gesjax.ppo import PPOConfig, make_trainer
from gesjax.ppo.env import EnvFns, EpisodeInputs, quantize_obs
from gesjax.ppo.batch import check_seeds
from gesjax.ppo.schedules import LR_SCALINGS, LR_SCHEDULES, lr_scale
from gesjax.scenes import ROOM_TYPES, SPLITS
from gesjax.scenes.build import MANIFEST_VERSION
from gesjax.scenes.loader import read_manifest
from gesjax.sim import METHODS, EnvConfig, GesThorEnv
from gesjax.sim import methods as sim_methods
from gesjax.sim.camera import MAX_RESOLUTION, MIN_RESOLUTION
from gesjax.sim.config import HUMANS, PHYSICS, RAY_KERNELS

@dataclass
class TrainConfig:
    """Every flag of ``python -m gesjax.train`` (``None``: a default chosen for the machine)."""

    room_type: str = field(default="kitchen", metadata={"help": f"one of {ROOM_TYPES} or 'all'"})
    method: str = field(default="referencing", metadata={"help": f"one of {METHODS}"})
    methods: str = field(default="", metadata={
        "help": "train several methods side by side in one jit, e.g. baseline,referencing "
                "(replaces --method; with --seeds every method x seed; one device only). Each "
                "(method, seed) gets its own ordinary run dir: --run-dir with {method} and {seed} "
                "in it, or BASE/{method}-seed{N} under --run-dir BASE"})
    env_methods: str = field(default="", metadata={
        "help": "the methods the env synthesizes gestures for, e.g. all four (default: the methods "
                "trained). It must include them; every batch that names the same set compiles to the "
                "same program, so the compilation cache of one serves the next"})
    total_steps: int | None = field(default=None, metadata={
        "help": "env steps of the whole run (GPU: 10M as the paper; CPU: a few minutes' worth)"})
    num_envs: int | None = field(default=None, metadata={"help": "parallel envs (GPU 1024, CPU 16)"})
    num_steps: int | None = field(default=None, metadata={"help": "rollout length per update (GPU 128, CPU 32)"})
    resolution: int | None = field(default=None, metadata={"help": "image side, 32..224 (GPU 64, CPU 32)"})
    seed: int = field(default=1, metadata={"help": "random seed"})
    seeds: str = field(default="", metadata={
        "help": "train several seeds side by side in one jit, e.g. 1,2,3 (replaces --seed; one device "
                "only). Every seed gets its own ordinary run dir: runs/{room}__{method}__{seed}__{time}, "
                "or --run-dir with {seed} in it, or BASE/seed{N} under --run-dir BASE. Resume all of "
                "them with --resume BASE or --resume DIR1,DIR2,...; each also resumes alone"})
    lr: float = field(default=PPOConfig.lr, metadata={
        "help": "Adam learning rate at its peak, for a minibatch of --lr-reference-samples env steps "
                "(scaled by --lr-scaling; the schedule is --lr-schedule)"})
    lr_scaling: str = field(default=PPOConfig.lr_scaling, metadata={
        "help": f"one of {tuple(LR_SCALINGS)}: the peak learning rate is --lr x (minibatch env steps / "
                "--lr-reference-samples) ** p, p = 0, 0.5 (sqrt, the usual rule for Adam) or 1 (linear); "
                "a minibatch holds --num-envs x --num-steps / --num-minibatches env steps"})
    lr_reference_samples: int = field(default=PPOConfig.lr_reference_samples, metadata={
        "help": "the minibatch (env steps) that --lr is set for: 32768 is the GPU default's, 1024 envs x "
                "128 steps / 4 minibatches"})
    lr_schedule: str = field(default=PPOConfig.lr_schedule, metadata={
        "help": f"one of {LR_SCHEDULES}: after the warm-up the learning rate decays linearly to 0 over "
                "the run, stays at its peak, or follows a half cosine to 0"})
    lr_warmup: int = field(default=PPOConfig.lr_warmup_updates, metadata={
        "help": "PPO updates of linear warm-up from 0 to the peak learning rate (fewer than the run's updates)"})
    norm_values: bool = field(default=PPOConfig.norm_values, metadata={
        "help": "normalise the critic's targets by the running mean and std of every return seen (kept "
                "in the checkpoint): the critic predicts normalised values, de-normalised for GAE"})
    norm_adv: bool = field(default=PPOConfig.norm_adv, metadata={"help": "normalise the advantages of each minibatch"})
    clip_eps: float = field(default=PPOConfig.clip_eps, metadata={
        "help": "PPO's clip of the probability ratio (and of the value update)"})
    ent_coef: float = field(default=PPOConfig.ent_coef, metadata={"help": "weight of the entropy bonus"})
    vf_coef: float = field(default=PPOConfig.vf_coef, metadata={"help": "weight of the value loss"})
    max_grad_norm: float = field(default=PPOConfig.max_grad_norm, metadata={
        "help": "clip of the gradient's global norm"})
    num_epochs: int = field(default=PPOConfig.num_epochs, metadata={"help": "PPO epochs per rollout"})
    num_minibatches: int = field(default=PPOConfig.num_minibatches, metadata={
        "help": "minibatches per epoch (whole env sequences)"})
    updates_per_chunk: int | None = field(default=None, metadata={
        "help": "PPO updates inside one jitted call; the host logs between chunks"})
    gru_size: int | None = field(default=None, metadata={"help": "GRU width (GPU 512 as the paper, CPU 128)"})
    gesture_encoder: str = field(default="flatten", metadata={"help": f"one of {GESTURE_ENCODERS}"})
    centre_gestures: bool = field(default=True, metadata={
        "help": "subtract the mean shown gesture from every shown gesture before the gesture "
                "encoder, and learn the response to a gesture being shown as its own vector; "
                "--no-centre-gestures feeds the raw gesture, as the paper did (most flatten "
                "units then die in training: docs/interfaces.md, 'Centred gestures')"})
    gesture_bank: str | None = field(default=None, metadata={
        "help": "a recorded gesture bank (.npz, e.g. imported Ges-THOR recordings) shown instead "
                "of synthesized gestures"})
    physics: str = field(default="planar", metadata={
        "help": f"agent motion, one of {PHYSICS}: planar move-and-slide of the agent disk "
                "(default: exact contacts, cheap), or MuJoCo MJX contact physics (the reference)"})
    human: str = field(default="rigid", metadata={
        "help": f"the human in the scene, one of {HUMANS}: the rigid standing figure, or the "
                "articulated body that performs the episode's gesture in the agent's view (frame "
                "t mod 100 every step); referencing-visual and intervention-visual need articulated"})
    compute_dtype: str = field(default="float32", metadata={"help": "float32 or bfloat16"})
    ray_kernel: str = field(default="auto", metadata={
        "help": f"how images find each pixel's nearest geom, one of {('auto', *RAY_KERNELS)}: the "
                "same images either way; auto = the Pallas kernel on one GPU (about 2x the env "
                "steps/s), the XLA caster elsewhere and over several devices"})
    image_encoder: str = field(default="separate", metadata={
        "help": f"one of {IMAGE_ENCODERS}: separate RGB and depth CNNs (the original's structure), "
                "or one CNN over the 4 stacked RGB-D channels (about half the convolution work)"})
    flip: bool = field(default=True, metadata={
        "help": "mirror half of the training episodes left-right for the learner, as the original "
                "trained (images, RotateLeft/RotateRight, the gesture and the human's pose); "
                "evaluation never flips. --no-flip trains on the episodes as they are"})
    scene_version: int = field(default=MANIFEST_VERSION, metadata={
        "help": "the scene set version the run trains on; it must be that of scenes_mjcf/ "
                "(recorded so that runs and results of another version are refused, never mixed)"})
    cnn_impl: str = field(default="auto", metadata={
        "help": f"how the CNNs' strided layers compute, one of {CNN_IMPLS}: the same function "
                "each way; auto = space_to_depth on a GPU (faster there), direct elsewhere"})
    run_dir: str | None = field(default=None, metadata={
        "help": "where to write the run (default runs/{room}__{method}__{seed}__{time}); with "
                "--seeds a path with {seed} in it, or a base dir holding seed{N}/ per seed"})
    resume: str | None = field(default=None, metadata={
        "help": "a run directory to continue; a seed batch: its base dir (holding one run dir "
                "per seed) or run dirs joined by commas"})
    checkpoint_every: int = field(default=5, metadata={"help": "chunks between checkpoints"})
    eval_every: int = field(default=0, metadata={"help": "chunks between validation evaluations (0: only at the end)"})
    eval_split: str = field(default="val", metadata={"help": "split of the final evaluation"})
    eval_episodes_per_scene: int | None = field(default=None, metadata={
        "help": "episodes per scene in evaluations (GPU 250, CPU 4); 0 skips evaluation"})
    max_chunks: int = field(default=0, metadata={
        "help": "stop after this many chunks in this invocation and keep the checkpoint "
                "(continue with --resume); 0: run to --total-steps"})
    num_devices: int = field(default=0, metadata={"help": "devices to split envs over (0: all local devices)"})
    distributed: bool = field(default=False, metadata={"help": "call jax.distributed.initialize() (multi-host)"})
    track: str = field(default="none", metadata={
        "help": "also write each run's metrics to: none, or tensorboard (event files in the run's "
                "tensorboard/; needs the [track] extra)"})


#: What ``python -m gesjax.train --help`` says it does.
TRAIN_DESCRIPTION = "``python -m gesjax.train``: train a gesture-guided navigation agent with recurrent PPO."


def train_parser(defaults: bool = True) -> argparse.ArgumentParser:
    """The flags of TrainConfig; ``defaults=False``: a parser that returns only those given."""
    parser = ArgumentParser(prog="python -m gesjax.train", description=TRAIN_DESCRIPTION,
                            formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        default = f.default if defaults else argparse.SUPPRESS
        if f.type in ("bool", bool):  # --flag / --no-flag
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default,
                                help=f.metadata["help"])
            continue
        kind = {"int | None": int, "int": int, "float": float}.get(str(f.type), str)
        parser.add_argument(flag, type=kind, default=default, help=f.metadata["help"])
    return parser


def parse_train_args(argv=None) -> TrainConfig:
    """The TrainConfig of a ``gesjax.train`` command line (``None`` where a default is the machine's)."""
    return TrainConfig(**vars(train_parser().parse_args(argv)))


def given_train_flags(argv=None) -> dict:
    """{field: value} of the flags the command line names (not those left at their defaults)."""
    return vars(train_parser(defaults=False).parse_args(argv))


def flag(name: str) -> str:
    """A TrainConfig field as its flag: ``num_envs`` -> ``--num-envs``."""
    return "--" + name.replace("_", "-")


def refuse_both_forms(given: dict) -> None:
    """--seed with --seeds (or --method with --methods): the list replaces the single value,
    so giving both would drop one without a word."""
    for one, several in (("seed", "seeds"), ("method", "methods")):
        if one in given and given.get(several):
            raise UserError(f"{flag(one)} {given[one]} and {flag(several)} {given[several]}: give one of them "
                            f"({flag(several)} replaces {flag(one)})")


def resolve_defaults(cfg: TrainConfig, backend: str | None = None) -> TrainConfig:
    """Fill the machine-dependent defaults (``None`` fields) of ``backend`` (default: JAX's)."""
    machine = {k: machine_defaults.default(k, backend) for k in machine_defaults.TRAINING_SIZES}
    filled = {k: (machine[k] if getattr(cfg, k) is None else getattr(cfg, k)) for k in machine}
    return dataclasses.replace(cfg, **filled)


def validate(cfg: TrainConfig) -> None:
    """Clear errors for flag values the components would reject later, or obscurely."""
    check_scene_version(cfg)
    choices = (("room_type", (*ROOM_TYPES, "all")), ("method", METHODS), ("physics", PHYSICS),
               ("lr_scaling", tuple(LR_SCALINGS)), ("lr_schedule", LR_SCHEDULES),
               ("gesture_encoder", GESTURE_ENCODERS), ("image_encoder", IMAGE_ENCODERS),
               ("cnn_impl", CNN_IMPLS), ("compute_dtype", tuple(COMPUTE_DTYPES)),
               ("ray_kernel", ("auto", *RAY_KERNELS)), ("human", HUMANS),
               # an unknown split would fail only after the compile, leaving an empty run dir
               ("eval_split", SPLITS), ("track", TRACKERS))
    for name, allowed in choices:
        value = getattr(cfg, name)
        if value not in allowed:
            raise UserError(f"--{name.replace('_', '-')}: unknown value {value!r}; "
                             f"expected one of {', '.join(allowed)}")
    if not MIN_RESOLUTION <= cfg.resolution <= MAX_RESOLUTION:
        raise UserError(f"--resolution must lie in [{MIN_RESOLUTION}, {MAX_RESOLUTION}], got {cfg.resolution}")
    for name in ("total_steps", "num_envs", "num_steps", "num_epochs", "num_minibatches",
                 "updates_per_chunk", "checkpoint_every", "gru_size", "lr_reference_samples"):
        if getattr(cfg, name) < 1:
            raise UserError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(cfg, name)}")
    check_total_steps(cfg)
    for name in ("lr", "clip_eps", "vf_coef", "max_grad_norm"):
        if not (math.isfinite(getattr(cfg, name)) and getattr(cfg, name) > 0):
            raise UserError(f"{flag(name)} must be a finite number > 0, got {getattr(cfg, name)}")
    if not (math.isfinite(cfg.ent_coef) and cfg.ent_coef >= 0):
        raise UserError(f"--ent-coef must be a finite number >= 0, got {cfg.ent_coef}")
    if cfg.num_devices < 0:
        raise UserError(f"--num-devices must be >= 0 (0: all local devices), got {cfg.num_devices}")
    if cfg.num_envs % cfg.num_minibatches:
        raise UserError(f"--num-envs ({cfg.num_envs}) must be divisible by --num-minibatches "
                         f"({cfg.num_minibatches})")
    check_learning_rate(cfg)
    if cfg.eval_every < 0 or cfg.eval_episodes_per_scene < 0 or cfg.max_chunks < 0:
        raise UserError("--eval-every, --eval-episodes-per-scene and --max-chunks must be >= 0")
    if cfg.seeds:
        parse_seeds(cfg.seeds)
    carried = carried_methods(cfg, parse_methods(cfg.methods) if cfg.methods else None)
    check_human(cfg, carried)
    check_gesture_bank(cfg, carried)
    check_one_device(cfg)


#: The share of --total-steps a run may leave out for want of a whole update before the
#: command refuses it: the run trains the whole updates that fit (a few percent short is
#: expected of a large batch), but a run cut by more than this would not be the run asked for.
MAX_STEPS_DROPPED = 0.1


def check_total_steps(cfg: TrainConfig) -> None:
    """--total-steps against one update's batch (--num-envs x --num-steps): at least one
    batch, and the whole updates that fit leave out at most MAX_STEPS_DROPPED of it (the
    command names the nearest totals that fit; one within it is trained floored, with a
    line saying so)."""
    batch = cfg.num_envs * cfg.num_steps
    if cfg.total_steps < batch:
        raise UserError(f"--total-steps {cfg.total_steps} is less than one update's batch: --num-envs "
                        f"{cfg.num_envs} x --num-steps {cfg.num_steps} = {batch} env steps")
    updates = cfg.total_steps // batch
    dropped = cfg.total_steps - updates * batch
    if dropped > MAX_STEPS_DROPPED * cfg.total_steps:
        raise UserError(f"--total-steps {cfg.total_steps:,d} is not a multiple of one update's batch (--num-envs "
                        f"{cfg.num_envs} x --num-steps {cfg.num_steps} = {batch:,d} env steps): {updates} "
                        f"update(s) would leave out {dropped / cfg.total_steps:.0%} of it; give --total-steps "
                        f"{updates * batch} or {(updates + 1) * batch}, or a smaller batch")


def check_learning_rate(cfg: TrainConfig) -> None:
    """The learning-rate flags: --lr scaled by --lr-scaling is a finite number > 0, and the
    warm-up ends before the run does."""
    if cfg.lr_warmup < 0:
        raise UserError(f"--lr-warmup must be >= 0 (updates), got {cfg.lr_warmup}")
    samples = cfg.num_envs * cfg.num_steps // cfg.num_minibatches
    peak = cfg.lr * lr_scale(samples, cfg.lr_reference_samples, cfg.lr_scaling)
    if not (math.isfinite(peak) and peak > 0):
        raise UserError(f"--lr {cfg.lr:g} with --lr-scaling {cfg.lr_scaling} ({samples} / "
                        f"--lr-reference-samples {cfg.lr_reference_samples}) gives {peak}: not a finite number > 0")
    updates = cfg.total_steps // (cfg.num_envs * cfg.num_steps)
    if cfg.lr_warmup >= updates and cfg.lr_warmup:
        raise UserError(f"--lr-warmup {cfg.lr_warmup} is not shorter than the run's {updates} update(s) "
                        "(--total-steps / (--num-envs x --num-steps)): the learning rate would never reach its peak")


def check_human(cfg: TrainConfig, methods: tuple[str, ...]) -> None:
    """A UserError unless ``cfg.human`` can show ``methods``: a method only seen
    (``sim.methods.Method.visual``) needs the articulated human."""
    seen = sim_methods.visual_methods(methods)
    if seen and cfg.human != "articulated":
        raise UserError(f"method {seen[0]} shows its gesture only through the articulated human: "
                        f"add --human articulated (got --human {cfg.human})")


def check_gesture_bank(cfg: TrainConfig, methods: tuple[str, ...]) -> None:
    """--gesture-bank loads as the env will load it, with the kinds of clip ``methods`` show,
    or a clear error before any run dir is written (the env would fail after it)."""
    if cfg.gesture_bank is None:
        return
    if not Path(cfg.gesture_bank).is_file():
        raise UserError(f"--gesture-bank: no such file {cfg.gesture_bank}")
    kinds = sim_methods.kinds_shown([sim_methods.method_id(m) for m in methods])
    try:
        sim_methods.load_bank_for(cfg.gesture_bank, kinds)
    except ValueError as e:  # GestureFormatError included
        raise UserError(f"--gesture-bank: {e}") from None


def check_one_device(cfg: TrainConfig) -> None:
    """--seeds / --methods batch every run on one device: no --num-devices > 1, no --distributed."""
    if (cfg.seeds or cfg.methods) and (cfg.num_devices > 1 or cfg.distributed):
        flag = "--seeds" if cfg.seeds else "--methods"
        raise UserError(f"{flag} trains every run on one device: it cannot be combined with "
                         "--num-devices > 1 or --distributed; train the runs one at a time instead")


def parse_methods(text: str, flag: str = "--methods") -> list[str]:
    """``--methods baseline,referencing`` as distinct known methods, or a clear error."""
    names = [p.strip() for p in text.split(",")]
    unknown = [n for n in names if n not in METHODS]
    if unknown:
        raise UserError(f"{flag}: unknown method(s) {unknown}; expected some of {', '.join(METHODS)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise UserError(f"{flag}: duplicate method(s) {repeated}")
    return names


def carried_methods(cfg: TrainConfig, methods=None) -> tuple[str, ...]:
    """The methods an env for runs of ``methods`` (default: the run's own) carries:
    ``--env-methods`` (in METHODS order, so that every batch naming the set is one program)
    when given, which must include them; else those methods."""
    methods = tuple(dict.fromkeys(methods or (cfg.method,)))
    if not cfg.env_methods:
        return methods
    wider = parse_methods(cfg.env_methods, flag="--env-methods")
    missing = [m for m in methods if m not in wider]
    if missing:
        raise UserError(f"--env-methods {cfg.env_methods}: lacks {', '.join(missing)}, "
                         "which this env must run")
    return tuple(m for m in METHODS if m in wider)


def parse_seeds(text: str) -> list[int]:
    """``--seeds 1,2,3`` as distinct ints, or a clear error."""
    parts = [p.strip() for p in text.split(",")]
    try:
        seeds = [int(p) for p in parts]
    except ValueError:
        raise UserError(f"--seeds: expected comma-separated integers such as 1,2,3, got {text!r}") from None
    try:
        return check_seeds(seeds)
    except ValueError as e:
        raise UserError(f"--seeds: {e}") from None


# ----- building the pieces ---------------------------------------------------------------

def env_config(cfg: TrainConfig, split: str = "train", num_envs: int | None = None,
               batch_methods=None, flip: bool = False) -> EnvConfig:
    """The env of a run; ``batch_methods``: every method of a batch that trains several
    side by side (each env keeps its own in its state), widened by ``--env-methods``;
    ``flip``: the training env's ``cfg.flip`` (evaluation envs never flip)."""
    methods = carried_methods(cfg, batch_methods)
    return EnvConfig(room_type=cfg.room_type, split=split, method=cfg.method,
                     resolution=cfg.resolution, num_envs=num_envs or cfg.num_envs,
                     gesture_bank=cfg.gesture_bank, physics=cfg.physics,
                     batch_methods=methods if len(methods) > 1 else None,
                     ray_kernel=env_ray_kernel(cfg), flip=flip, human=cfg.human)


def env_ray_kernel(cfg: TrainConfig) -> str | None:
    """``EnvConfig.ray_kernel`` of a run: the kernel --ray-kernel names; auto: the backend's
    default on one device (None), the XLA caster over several (the Pallas kernel is one
    custom call, which a program sharded by envs cannot split across devices)."""
    if cfg.ray_kernel != "auto":
        return cfg.ray_kernel
    several = cfg.distributed or (cfg.num_devices or len(jax.devices())) > 1
    return machine_defaults.default("sharded_ray_kernel") if several else None


def policy_config(cfg: TrainConfig) -> PolicyConfig:
    return PolicyConfig(gru_size=cfg.gru_size, gesture_encoder=cfg.gesture_encoder,
                        centre_gestures=cfg.centre_gestures, compute_dtype=cfg.compute_dtype,
                        cnn_impl=cfg.cnn_impl, image_encoder=cfg.image_encoder)


def ppo_config(cfg: TrainConfig) -> PPOConfig:
    return PPOConfig(num_envs=cfg.num_envs, num_steps=cfg.num_steps, total_steps=cfg.total_steps,
                     num_updates_per_chunk=cfg.updates_per_chunk, num_epochs=cfg.num_epochs,
                     num_minibatches=cfg.num_minibatches, lr=cfg.lr, lr_scaling=cfg.lr_scaling,
                     lr_reference_samples=cfg.lr_reference_samples, lr_schedule=cfg.lr_schedule,
                     lr_warmup_updates=cfg.lr_warmup, norm_values=cfg.norm_values, norm_adv=cfg.norm_adv,
                     clip_eps=cfg.clip_eps, ent_coef=cfg.ent_coef, vf_coef=cfg.vf_coef,
                     max_grad_norm=cfg.max_grad_norm)


#: Rollout storage of the images: 1 byte per RGB value, 2 per depth value (float32 RGB at
#: 64x64 for 4096 envs x 128 steps alone would be 26 GB).
IMAGE_STORAGE = {"rgb": jnp.uint8, "depth": jnp.uint16}


def env_fns(env: GesThorEnv, policy) -> EnvFns:
    """The batched env as the learner is handed it: images stored as integers, the gesture
    stored as its spec; the learner makes each episode's gestures once (its episode inputs)
    and shows them inside the network's forward pass, or encodes them once with ``policy``'s
    own gesture encoder (``encode_input``, on its ``params["encoder"]``) and shows their
    encodings."""
    episode = EpisodeInputs(make=env.episode_inputs, show=env.expand_with, choice=env.input_choice,
                            encoder=lambda params: params["encoder"], encode=policy.encode_input)
    return quantize_obs(EnvFns(reset=env.batch_reset, step=env.batch_step, expand_obs=env.expand_obs,
                               episode=episode), IMAGE_STORAGE)


def device_mesh(cfg: TrainConfig):
    """A 1-D mesh over the local devices (None on a single device)."""
    devices = jax.devices()
    n = cfg.num_devices or len(devices)
    if n > len(devices):
        raise UserError(f"--num-devices {n}: only {len(devices)} devices are visible")
    if n == 1:
        return None
    if cfg.num_envs % n:
        raise UserError(f"--num-envs ({cfg.num_envs}) must be divisible by the {n} devices")
    return jax.sharding.Mesh(np.array(devices[:n]), ("envs",))


#: Physics of every run written before ``--physics`` existed (its config.json and checkpoint
#: records do not name one).
LEGACY_PHYSICS = "mjx"

#: What a run whose config.json or results.json lacks one of these keys ran: each flag's
#: value before the flag existed (or, for ``centre_gestures``, before its default changed).
LEGACY_VALUES = {"physics": LEGACY_PHYSICS, "gesture_encoder": "flatten", "centre_gestures": False,
                 "image_encoder": "separate", "flip": False, "scene_version": 1, "human": "rigid"}

#: The learner every result written before results.json recorded it trained with: the
#: paper-table runs' sizes and PPO settings (``scripts/reproduce_paper.py`` trains with these
#: unless told otherwise, whatever ``gesjax.train``'s own defaults are).
LEGACY_LEARNER = {"total_steps": 10_000_000, "num_envs": 1024, "num_steps": 128, "num_epochs": 4,
                  "num_minibatches": 4, "resolution": 64, "gru_size": 512, "compute_dtype": "float32",
                  "lr": 3e-4, "lr_scaling": "none", "lr_reference_samples": 32768, "lr_schedule": "linear",
                  "lr_warmup": 0, "norm_values": False, "norm_adv": True, "clip_eps": 0.1, "ent_coef": 0.01,
                  "vf_coef": 0.5, "max_grad_norm": 0.5}


def run_config_record(cfg: TrainConfig) -> dict:
    """What a checkpoint must agree with on load (shapes and the task, not bookkeeping). The
    physics is named only when it is not LEGACY_PHYSICS, so records written before the flag
    existed still match their runs; so is ``centre_gestures``, only when on."""
    keep = ("room_type", "method", "num_envs", "num_steps", "resolution", "gru_size",
            "gesture_encoder", "compute_dtype", "gesture_bank")
    record = {k: getattr(cfg, k) for k in keep}
    if cfg.physics != LEGACY_PHYSICS:
        record["physics"] = cfg.physics
    if cfg.centre_gestures:  # named only when on: records written before the flag still match
        record["centre_gestures"] = True
    if cfg.image_encoder != LEGACY_VALUES["image_encoder"]:  # likewise
        record["image_encoder"] = cfg.image_encoder
    if cfg.flip:  # likewise, only when on
        record["flip"] = True
    if cfg.scene_version != LEGACY_VALUES["scene_version"]:  # likewise
        record["scene_version"] = cfg.scene_version
    if cfg.human != "rigid":  # likewise, only for the articulated human
        record["human"] = cfg.human
    return record


def check_scene_version(cfg: TrainConfig, source: str = "--scene-version") -> None:
    """A UserError unless ``cfg`` is for the scene set in scenes_mjcf/ (a run of another
    version would train, resume or evaluate on rooms it was not made for)."""
    have = read_manifest().get("version", 1)
    if cfg.scene_version != have:
        raise UserError(f"{source}: the run is for scene set version {cfg.scene_version}, but "
                        f"scenes_mjcf/ holds version {have}; runs and results of version 1 are "
                        "kept in results/v1/ (train again to compare on this version)")


def config_from_dict(stored: dict, source: str = "config.json") -> TrainConfig:
    """A TrainConfig from a run's config.json (unknown keys are ignored). A key it lacks from
    LEGACY_VALUES takes its legacy value: no ``physics`` ran MJX, no ``centre_gestures`` ran
    raw gestures. A value of the wrong type is a UserError naming ``source`` and the key."""
    if not isinstance(stored, dict):
        raise UserError(f"{source}: expected a JSON object of settings, got {type(stored).__name__}")
    fields = {f.name: str(f.type) for f in dataclasses.fields(TrainConfig)}
    values = {k: v for k, v in stored.items() if k in fields}
    for name, value in values.items():
        kinds = STORED_TYPES.get(fields[name])
        if kinds is not None and not _stored_as(value, kinds):
            raise UserError(f"{source}: {name} is {value!r}; expected {fields[name]}")
    cfg = TrainConfig(**{**LEGACY_VALUES, **values})
    check_scene_version(cfg, source)
    return cfg


#: The JSON values a config.json may hold for a TrainConfig field of each annotated type.
STORED_TYPES = {"int": (int,), "int | None": (int, type(None)), "float": (int, float), "bool": (bool,),
                "str": (str,), "str | None": (str, type(None))}


def _stored_as(value, kinds: tuple[type, ...]) -> bool:
    """True when ``value`` is one of ``kinds`` (a JSON true/false is no number)."""
    return isinstance(value, kinds) and (bool in kinds or not isinstance(value, bool))


def enable_compilation_cache() -> None:
    """JAX's persistent compilation cache (``~/.cache/gesjax/jax`` or ``$GESJAX_CACHE_DIR``):
    a second run with the same shapes skips compiling."""
    cache = Path(os.environ.get("GESJAX_CACHE_DIR", Path.home() / ".cache" / "gesjax" / "jax"))
    cache.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(cache))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


def build_trainer(cfg: TrainConfig, mesh=None, batch_methods=None, scenes=None):
    """(env, policy, trainer) of a resolved config (``batch_methods``: see ``env_config``;
    ``scenes``: a loaded scene batch to train on instead of the config's room of scenes_mjcf/,
    e.g. another scene set's for a benchmark).

    JAX's trace caches are cleared first: what was traced before in this process changes the
    names inside the lowered program, so without this a second identical build in one process
    (a resumed piece, the next seed, a test) would miss the persistent compilation cache."""
    jax.clear_caches()
    env = GesThorEnv(env_config(cfg, batch_methods=batch_methods, flip=cfg.flip), scenes=scenes)
    # The same mean for every seed and method of a batch: a property of the gestures shown.
    mean = env.mean_shown_gesture(jax.random.PRNGKey(0)) if cfg.centre_gestures else None
    policy = make_policy(policy_config(cfg), gesture_mean=mean)
    trainer = make_trainer(env_fns(env, policy), policy, ppo_config(cfg), mesh=mesh,
                           run_config=run_config_record(cfg))
    return env, policy, trainer
