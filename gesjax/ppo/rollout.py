"""Collect T steps from a batched env with a recurrent policy, inside jit (lax.scan)."""

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from gesjax.selected import map_selected


class Runner(NamedTuple):
    """Per-env state carried between rollouts (every leaf has leading axis N)."""

    env_state: Any
    obs: Any                # the current (compact) observation
    hidden: jax.Array       # GRU carry after the previous step, not yet reset
    reset: jax.Array        # bool[N]: obs is the first of an episode
    ep_return: jax.Array    # f32[N] running undiscounted return of the current episode
    ep_length: jax.Array    # i32[N]


class Rollout(NamedTuple):
    """A [T, N] rollout buffer; obs holds the compact (unexpanded) fields."""

    obs: Any
    resets: jax.Array
    actions: jax.Array
    logp: jax.Array
    values: jax.Array
    rewards: jax.Array      # truncation bootstraps gamma * V(final_obs) already folded in
    dones: jax.Array        # terminated | truncated
    hidden0: jax.Array      # [N, H] hidden state before step 0 (pre-reset)
    last_value: jax.Array   # [N] V(obs_T)


def forward_step(policy, env, params, hidden, obs, reset):
    """Policy step on expanded observations: (hidden', logits, value)."""
    return policy.apply_step(params, hidden, env.expand_obs(obs), reset)


def collect(policy, env, gamma: float, num_steps: int, params, runner: Runner, key: jax.Array,
            final_value_capacity: int = 0):
    """Run num_steps steps. Returns (runner', Rollout, episode_sums).

    The hidden state is zeroed at episode starts (via `reset`); a truncated episode's reward
    gets gamma * V(final_obs), V computed with the pre-reset hidden state, while a terminated
    one gets no bootstrap. V(final_obs) is computed only for the truncated envs, up to
    `final_value_capacity` of them per step (0: num_envs // 8, at least 1), or for every env
    when more truncate together. episode_sums: {"count", "return", "length", "episode/<name>"...}
    summed over the episodes that ended in this rollout.
    """

    def step(runner, step_key):
        k_act, k_env = jax.random.split(step_key)
        hidden, logits, value = forward_step(policy, env, params, runner.hidden, runner.obs, runner.reset)
        action = jax.random.categorical(k_act, logits).astype(jnp.int32)
        logp = jnp.take_along_axis(jax.nn.log_softmax(logits), action[:, None], axis=-1)[:, 0]
        obs, env_state, reward, terminated, truncated, info = env.step(k_env, runner.env_state, action)
        reward = jnp.asarray(reward, jnp.float32)
        terminated = jnp.asarray(terminated, bool)
        truncated = jnp.asarray(truncated, bool) & ~terminated
        done = terminated | truncated

        v_final = truncated_values(policy, env, params, hidden, info["final_obs"], truncated,
                                   final_value_capacity)
        boot_reward = reward + gamma * jnp.where(truncated, v_final, 0.0)

        ep_return = runner.ep_return + reward
        ep_length = runner.ep_length + 1
        d = done.astype(jnp.float32)
        sums = {"count": d.sum(), "return": (ep_return * d).sum(), "length": (ep_length * d).sum()}
        for name, val in (info.get("episode") or {}).items():
            sums["episode/" + name] = (jnp.asarray(val, jnp.float32) * d).sum()

        transition = (runner.obs, runner.reset, action, logp, value, boot_reward, done)
        runner = Runner(env_state, obs, hidden, done, jnp.where(done, 0.0, ep_return),
                        jnp.where(done, 0, ep_length))
        return runner, (transition, sums)

    # The sums are scan outputs, one per step, added up after: a carry would need their names
    # before the scan, i.e. one more trace of env.step.
    keys = jax.random.split(key, num_steps)
    runner_out, ((obs, resets, actions, logp, values, rewards, dones), step_sums) = jax.lax.scan(
        step, runner, keys)
    sums = jax.tree.map(lambda x: x.sum(axis=0), step_sums)
    _, _, last_value = forward_step(policy, env, params, runner_out.hidden, runner_out.obs, runner_out.reset)
    buffer = Rollout(obs, resets, actions, logp, values, rewards, dones, runner.hidden, last_value)
    return runner_out, buffer, sums


def truncated_values(policy, env, params, hidden, final_obs, truncated, capacity: int = 0):
    """V(final_obs) where ``truncated`` (zeros elsewhere), with the given (pre-reset) hidden
    state. The network runs on groups of at most ``capacity`` gathered envs (0: num_envs // 8),
    as many as the truncated envs fill, and not at all when none is truncated."""
    n = truncated.shape[0]
    cap = min(n, capacity or max(1, n // 8))
    no_reset = jnp.zeros((cap,), bool)
    value = lambda h, o: forward_step(policy, env, params, h, o, no_reset)[2]  # noqa: E731
    return map_selected(value, truncated, cap, jnp.zeros((n,), jnp.float32), hidden, final_obs)
