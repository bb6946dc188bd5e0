"""Pure-JAX recurrent PPO (no optax): clipped Adam with linear decay, GAE, rollout, trainer,
checkpoints and multi-device data parallelism.

Driving it from train.py::

    from gesjax.nn import PolicyConfig, make_policy
    from gesjax.ppo import EnvFns, PPOConfig, make_trainer, data_mesh

    env = EnvFns(reset, step, expand_obs)   # batched: reset(key) -> (obs, state);
                                            # step(key, state, action[N]) ->
                                            #   (obs, state, reward, terminated, truncated, info)
    trainer = make_trainer(env, make_policy(PolicyConfig()), PPOConfig(num_envs=4096),
                           mesh=data_mesh(),                     # or None for one device
                           run_config={"env": ..., "policy": ...})  # stored in checkpoints
    ts = trainer.load(path) if resume else trainer.init(jax.random.PRNGKey(seed))
    compile_s = trainer.compile(ts)                              # optional, AOT
    while int(ts.update) < trainer.cfg.num_updates:
        ts, metrics = trainer.run_chunk(ts)   # cfg.num_updates_per_chunk updates in one jit
        log(metrics); trainer.save(path, ts)  # atomic .npz
    # or: ts, history = trainer.train(ts, checkpoint_path=path, log=print)

`info["final_obs"]` (the finished episode's last obs) is required; `info["episode"]`, a dict
of float[N] per-episode metrics valid where an episode ended (success, spl, ...), is
optional and each entry is reported as `charts/<name>` averaged over the episodes that
ended in the chunk. run_chunk's metrics (floats): losses/{loss, policy_loss, value_loss,
entropy, approx_kl, clipfrac, grad_norm} (means over the chunk's minibatch steps),
charts/{episodic_return, episodic_length, episodes, learning_rate, SPS, <episode metrics>},
params_finite, update, env_steps. `trainer.rollout(ts)` returns one [T, N] buffer (compact
observations: expand_obs runs inside the network forward only).

For Ges-THOR, `expand_obs` turns obs["gesture_spec"] into obs["gesture"] float32[N, 100, 95].
Since a gesture is fixed through its episode, the env also splits that in two,
`EnvFns(..., episode_inputs=env.episode_inputs, expand_with=env.expand_with)`: the learner
then synthesizes each episode's gestures once, at its first step (kept per env in the
Runner, remade after a checkpoint load), and in the update once per episode start of a
minibatch, instead of at every step. With `input_choice=env.input_choice` too (which of
them a step shows, -1 for none) and a policy with `encode_input`, the update also encodes
them once per episode start and gives each step its episode's encoding
(`rollout.encoded_sequence`; `PPOConfig.encode_per_episode=False` encodes every step's).
`quantize_obs(env, {"rgb": jnp.uint8, "depth":
jnp.uint16})` keeps images as integers in the rollout buffer (float32 RGB at 64x64, 4096 envs
x 128 steps would be 26 GB; uint8 is 6.4 GB). `run_chunk` donates its input state (pass
donate=False to make_trainer to keep it usable). With a mesh, num_envs must be divisible by
the number of devices.

Evaluation: `act = make_act(policy, env.expand_obs, greedy=True)`;
`hidden, action, value = act(ts.params, hidden, obs, reset)` with
`hidden = policy.initial_hidden(B)` and reset true at each episode's first observation.

Checkpoints store {"ppo": PPOConfig fields, **run_config}; load rejects any difference
(total_steps included: it sets the LR decay), naming the differing fields.

Modules: act (make_act), config (PPOConfig), env (EnvFns, vmap_env, expand_gesture,
quantize_obs), adam, gae, losses, rollout (collect, Runner, Rollout), trainer (Trainer,
TrainState, make_trainer, NonFiniteLossError), checkpoint (save/load, CheckpointError),
distributed (data_mesh, initialize_distributed).
"""

from gesjax.ppo.act import make_act
from gesjax.ppo.adam import AdamState, adam_init, adam_update, clip_by_global_norm, global_norm, linear_schedule
from gesjax.ppo.checkpoint import CheckpointError, load_checkpoint, read_config, save_checkpoint
from gesjax.ppo.config import PPOConfig
from gesjax.ppo.distributed import data_mesh, initialize_distributed
from gesjax.ppo.env import EnvFns, expand_gesture, identity, quantize_obs, vmap_env
from gesjax.ppo.gae import gae
from gesjax.ppo.losses import ppo_loss
from gesjax.ppo.rollout import Rollout, Runner, collect
from gesjax.ppo.trainer import NonFiniteLossError, Trainer, TrainState, make_trainer
