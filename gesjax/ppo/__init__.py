"""Pure-JAX recurrent PPO (no optax): clipped Adam with a scheduled learning rate, GAE, value
normalisation, rollout, trainer, batches of runs, checkpoints.

Driving it::

    from gesjax.nn import PolicyConfig, make_policy
    from gesjax.ppo import EnvFns, PPOConfig, RunBatch, fit, make_trainer

    env = EnvFns(reset, step, expand_obs)   # batched: reset(key) -> (obs, state);
                                            # step(key, state, action[N]) ->
                                            #   (obs, state, reward, terminated, truncated, info)
    trainer = make_trainer(env, make_policy(PolicyConfig()), PPOConfig(num_envs=4096),
                           mesh=None,                            # or a 1-D jax.sharding.Mesh
                           run_config={"env": ..., "policy": ...})  # stored in checkpoints
    batch = RunBatch(trainer, seeds=[1])      # K runs in one jit (K = 1: a plain run)
    state = batch.load([path]) if resume else batch.init()
    compile_s = batch.compile(state)          # optional, AOT
    state, history = fit(batch, state, checkpoint_paths=[path],
                         on_chunk=lambda step, rows: print(step, rows[0]["charts/SPS"]))

`info["final_obs"]` (the finished episode's last obs) is required; `info["episode"]`, a dict
of float[N] per-episode metrics valid where an episode ended (success, spl, ...), is
optional and each entry is reported as `charts/<name>` averaged over the episodes that
ended in the chunk. A chunk's metrics per run (floats): losses/{loss, policy_loss,
value_loss, entropy, approx_kl, clipfrac, grad_norm} (means over the chunk's minibatch
steps), charts/{episodic_return, episodic_length, episodes, learning_rate, SPS, <episode
metrics>}, params_finite, update, env_steps. `trainer.rollout(ts)` returns one [T, N]
buffer of one run (compact observations: expand_obs runs inside the network forward only).

For Ges-THOR, `expand_obs` turns obs["gesture_spec"] into obs["gesture"] float32[N, 100, 95].
Since a gesture is fixed through its episode, the env's `EnvFns.episode` hooks
(`EpisodeInputs(make, show, choice, encoder, encode)`, supplied by `gesjax.experiment.env_fns`)
split that in two: the learner then synthesizes each episode's gestures once, at its first
step (kept per env in the Runner, remade after a checkpoint load), and in the update once per
episode start of a minibatch, instead of at every step. With `choice` (which of them a step
shows, -1 for none) and the policy's `encoder` / `encode`, the update also encodes them once
per episode start and gives each step its episode's encoding (`rollout.encoded_sequence`;
`PPOConfig.encode_per_episode=False` encodes every step's).
`quantize_obs(env, {"rgb": jnp.uint8, "depth": jnp.uint16})` keeps images as integers in
the rollout buffer. `RunBatch.run_chunk` donates its input state (pass donate=False to
make_trainer to keep it usable). With a mesh, num_envs must be divisible by the number of
devices, and a batch holds one run.

Checkpoints store {"ppo": PPOConfig fields, **run_config}; load rejects any difference
(total_steps aside: it sets the LR decay, and a resumed run may be given a new length),
naming the differing fields.

The learning rate peaks at `PPOConfig.peak_lr` (`lr`, scaled with the minibatch by
`lr_scaling` against `lr_reference_samples`) and follows `lr_schedule` (linear decay to 0,
constant, cosine) after `lr_warmup_updates` of warm-up (`schedules`); `norm_values` keeps
running statistics of the returns in `TrainState.value_norm` (`value_norm`), so the critic
fits normalised targets. The learner's optional fields (`config.OMITTED_AT_DEFAULT`) enter a
checkpoint's record only when they differ from their defaults.

Modules: config (PPOConfig), env (EnvFns, EpisodeInputs, quantize_obs), adam, schedules, gae,
value_norm, losses, rollout (collect, Runner, Rollout), trainer (Trainer, TrainState,
make_trainer, lr_schedule, NonFiniteLossError), batch (RunBatch, fit), checkpoint (save/load,
CheckpointError).
"""

from gesjax.ppo.adam import AdamState, adam_init, adam_update, clip_by_global_norm, global_norm, linear_schedule
from gesjax.ppo.checkpoint import CheckpointError, load_checkpoint, read_config, save_checkpoint
from gesjax.ppo.config import PPOConfig
from gesjax.ppo.env import EnvFns, EpisodeInputs, identity, quantize_obs
from gesjax.ppo.gae import gae
from gesjax.ppo.losses import ppo_loss
from gesjax.ppo.rollout import Rollout, Runner, collect
from gesjax.ppo.schedules import LR_SCALINGS, LR_SCHEDULES, make_lr_schedule
from gesjax.ppo.trainer import NonFiniteLossError, Trainer, TrainState, lr_schedule, make_trainer
from gesjax.ppo.value_norm import ValueNorm
from gesjax.ppo.batch import RunBatch, fit
