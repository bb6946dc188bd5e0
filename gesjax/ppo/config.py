"""PPO hyperparameters (defaults: the original Ges-THOR config)."""

import math
from dataclasses import asdict, dataclass, fields

from gesjax.ppo.schedules import LR_SCALINGS, LR_SCHEDULES, lr_scale


@dataclass(frozen=True)
class PPOConfig:
    """Recurrent PPO settings; one field per flag."""

    num_envs: int = 16                 # parallel envs (split over devices when a mesh is given)
    num_steps: int = 128               # rollout length T per update
    total_steps: int = 10_000_000      # env steps of the whole run (sets the LR decay length)
    num_updates_per_chunk: int = 10    # PPO updates inside one jitted call; the host logs between chunks
    num_epochs: int = 4                # passes over each rollout
    num_minibatches: int = 4           # minibatches per epoch, split over envs (whole sequences)
    gamma: float = 0.99                # discount
    gae_lambda: float = 0.95           # GAE lambda
    lr: float = 3e-4                   # Adam learning rate at its peak (before lr_scaling)
    anneal_lr: bool = True             # follow lr_schedule; False: constant whatever lr_schedule says
    adam_eps: float = 1e-5             # Adam epsilon
    clip_eps: float = 0.1              # PPO ratio clip
    clip_value_loss: bool = True       # clip the value update around the old value by clip_eps
    vf_coef: float = 0.5               # value-loss weight
    ent_coef: float = 0.01             # entropy bonus weight
    max_grad_norm: float = 0.5         # global-norm gradient clip
    norm_adv: bool = True              # normalise advantages per minibatch
    # Envs per gathered group for the per-step work done only on some envs: V(final_obs) of the
    # truncated ones, and the episode inputs (EnvFns.episode) of those starting an
    # episode (0: num_envs // 8).
    final_value_capacity: int = 0
    # The update encodes each episode's inputs once (rollout.encoded_sequence) where the env and
    # policy allow it; False encodes the input each step shows, at every step (the same function).
    encode_per_episode: bool = True
    # Checkpoints record each field below only when it differs from its default (``to_dict``),
    # so a record without them matches a run at their defaults.
    # The peak learning rate is lr * (minibatch samples / lr_reference_samples) ** p, p of
    # lr_scaling (schedules.LR_SCALINGS: none 0, sqrt 0.5, linear 1).
    lr_scaling: str = "none"
    lr_reference_samples: int = 32768   # the minibatch lr is set for: 1024 envs x 128 steps / 4
    lr_schedule: str = "linear"         # after the warm-up: linear decay to 0, constant, or cosine to 0
    lr_warmup_updates: int = 0          # updates of linear warm-up from 0 to the peak
    norm_values: bool = False           # the critic predicts returns normalised by running statistics

    def __post_init__(self):
        for name in ("num_envs", "num_steps", "total_steps", "num_updates_per_chunk", "num_epochs",
                     "num_minibatches"):
            if int(getattr(self, name)) <= 0:
                raise ValueError(f"PPOConfig.{name} must be positive, got {getattr(self, name)}")
        if self.num_envs % self.num_minibatches:
            raise ValueError(f"PPOConfig.num_envs ({self.num_envs}) must be divisible by "
                             f"num_minibatches ({self.num_minibatches}): minibatches are whole env sequences")
        if not 0.0 <= self.gamma <= 1.0 or not 0.0 <= self.gae_lambda <= 1.0:
            raise ValueError(f"PPOConfig.gamma and gae_lambda must lie in [0, 1], got {self.gamma}, {self.gae_lambda}")
        if int(self.final_value_capacity) < 0:
            raise ValueError(f"PPOConfig.final_value_capacity must be >= 0, got {self.final_value_capacity}")
        if self.lr <= 0 or self.clip_eps <= 0 or self.max_grad_norm <= 0:
            raise ValueError("PPOConfig.lr, clip_eps and max_grad_norm must be positive")
        if self.lr_scaling not in LR_SCALINGS or self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"PPOConfig.lr_scaling must be one of {tuple(LR_SCALINGS)} and lr_schedule one of "
                             f"{LR_SCHEDULES}, got {self.lr_scaling!r}, {self.lr_schedule!r}")
        if int(self.lr_reference_samples) <= 0 or int(self.lr_warmup_updates) < 0:
            raise ValueError("PPOConfig.lr_reference_samples must be positive and lr_warmup_updates >= 0")
        if not (math.isfinite(self.peak_lr) and self.peak_lr > 0):
            raise ValueError(f"PPOConfig: the scaled learning rate {self.peak_lr} is not a finite number > 0")

    @property
    def steps_per_update(self) -> int:
        return self.num_envs * self.num_steps

    @property
    def num_updates(self) -> int:
        """PPO updates in the whole run (at least one)."""
        return max(1, self.total_steps // self.steps_per_update)

    @property
    def num_chunks(self) -> int:
        """Chunks the host loop runs to cover num_updates."""
        return math.ceil(self.num_updates / self.num_updates_per_chunk)

    def chunks_left(self, done_updates: int) -> int:
        """Chunks that finish a run with ``done_updates`` done (the last may run fewer updates)."""
        return math.ceil(max(0, self.num_updates - done_updates) / self.num_updates_per_chunk)

    @property
    def optimizer_steps(self) -> int:
        """Adam steps in the whole run: the length of the learning rate's schedule."""
        return self.num_updates * self.num_epochs * self.num_minibatches

    @property
    def minibatch_samples(self) -> int:
        """Env steps in one minibatch (the gradient's batch)."""
        return self.num_envs * self.num_steps // self.num_minibatches

    @property
    def peak_lr(self) -> float:
        """The learning rate after lr_scaling: the schedule's peak."""
        return self.lr * lr_scale(self.minibatch_samples, self.lr_reference_samples, self.lr_scaling)

    @property
    def schedule_name(self) -> str:
        """What the learning rate follows after the warm-up: lr_schedule, or "constant" with
        anneal_lr off."""
        return self.lr_schedule if self.anneal_lr else "constant"

    @property
    def warmup_steps(self) -> int:
        """Adam steps of the warm-up."""
        return self.lr_warmup_updates * self.num_epochs * self.num_minibatches

    def to_dict(self) -> dict:
        """The fields, those of OMITTED_AT_DEFAULT only where they differ from their default."""
        defaults = {f.name: f.default for f in fields(self)}
        return {k: v for k, v in asdict(self).items() if k not in OMITTED_AT_DEFAULT or v != defaults[k]}


#: PPOConfig fields that ``to_dict`` leaves out at their defaults, so that a checkpoint record
#: without them matches a run at their defaults.
OMITTED_AT_DEFAULT = ("lr_scaling", "lr_reference_samples", "lr_schedule", "lr_warmup_updates", "norm_values")
