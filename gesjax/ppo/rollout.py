"""Collect T steps from a batched env with a recurrent policy, inside jit (lax.scan)."""

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from gesjax.selected import map_selected, map_selected_differentiable


class Runner(NamedTuple):
    """Per-env state carried between rollouts (every leaf has leading axis N)."""

    env_state: Any
    obs: Any                # the current (compact) observation
    hidden: jax.Array       # GRU carry after the previous step, not yet reset
    reset: jax.Array        # bool[N]: obs is the first of an episode
    ep_return: jax.Array    # f32[N] running undiscounted return of the current episode
    ep_length: jax.Array    # i32[N]
    episode_inputs: Any = ()  # the current episodes' inputs (EnvFns.episode), where not stale
    inputs_stale: Any = ()    # bool[N]: episode_inputs must be made from obs before it is used


class Rollout(NamedTuple):
    """A [T, N] rollout buffer; obs holds the compact (unexpanded) fields, T + 1 of them: the
    observation before each step and, last, the one after the last step (obs_T)."""

    obs: Any
    resets: jax.Array
    actions: jax.Array
    logp: jax.Array
    values: jax.Array
    rewards: jax.Array      # truncation bootstraps gamma * V(final_obs) already folded in
    dones: jax.Array        # terminated | truncated
    hidden0: jax.Array      # [N, H] hidden state before step 0 (pre-reset)
    last_value: jax.Array   # [N] V(obs_T)


def forward_step(policy, env, params, hidden, obs, reset, inputs=()):
    """Policy step on expanded observations: (hidden', logits, value); ``inputs`` are the
    observations' episode inputs (``EnvFns.inputs_of``), if the env has them."""
    return policy.apply_step(params, hidden, env.expand(obs, inputs), reset)


def group_size(num_rows: int, capacity: int = 0) -> int:
    """Rows per group for work done only on selected rows (0: num_rows // 8, at least 1)."""
    return min(num_rows, capacity or max(1, num_rows // 8))


def renew_inputs(env, inputs, renew, obs, capacity: int = 0):
    """``inputs`` (episode inputs [N, ...]) with the rows where ``renew`` made afresh from
    ``obs`` (the first observations of new episodes), a group of ``capacity`` rows at a time."""
    if env.episode is None:
        return inputs
    return map_selected(env.inputs_of, renew, group_size(renew.shape[0], capacity), inputs, obs)


def collect(policy, env, gamma: float, num_steps: int, params, runner: Runner, key: jax.Array,
            final_value_capacity: int = 0, value_scale=None):
    """Run num_steps steps. Returns (runner', Rollout, episode_sums).

    The hidden state is zeroed at episode starts (via `reset`); a truncated episode's reward
    gets gamma * V(final_obs), V computed with the pre-reset hidden state, while a terminated
    one gets no bootstrap. V(final_obs) is computed only for the truncated envs, up to
    `final_value_capacity` of them per step (0: num_envs // 8, at least 1), or for every env
    when more truncate together; so are the env's episode inputs (``EnvFns.episode``),
    for the envs whose inputs are stale (a new episode's first observation), kept in the
    runner. The scan runs one iteration more than num_steps, whose forward pass gives
    V(obs_T) and whose env step is discarded: so the network (and the episode inputs) is
    compiled once, not once more for the last value. episode_sums: {"count", "return",
    "length", "episode/<name>"...} summed over the episodes that ended in this rollout.
    ``value_scale`` (optional) maps the critic's output to the value (e.g. de-normalises it):
    the buffer's values, V(obs_T) and the truncation bootstraps are its values.
    """
    scale = (lambda v: v) if value_scale is None else value_scale  # noqa: E731

    def step(runner, xs):
        step_key, i = xs
        k_act, k_env = jax.random.split(step_key)
        inputs = renew_inputs(env, runner.episode_inputs, runner.inputs_stale, runner.obs, final_value_capacity)
        hidden, logits, value = forward_step(policy, env, params, runner.hidden, runner.obs, runner.reset, inputs)
        value = scale(value)
        action = jax.random.categorical(k_act, logits).astype(jnp.int32)
        logp = jnp.take_along_axis(jax.nn.log_softmax(logits), action[:, None], axis=-1)[:, 0]
        obs, env_state, reward, terminated, truncated, info = env.step(k_env, runner.env_state, action)
        reward = jnp.asarray(reward, jnp.float32)
        terminated = jnp.asarray(terminated, bool)
        truncated = jnp.asarray(truncated, bool) & ~terminated
        done = terminated | truncated

        v_final = scale(truncated_values(policy, env, params, hidden, info["final_obs"], truncated,
                                         final_value_capacity, inputs))
        boot_reward = reward + gamma * jnp.where(truncated, v_final, 0.0)

        ep_return = runner.ep_return + reward
        ep_length = runner.ep_length + 1
        d = done.astype(jnp.float32)
        sums = {"count": d.sum(), "return": (ep_return * d).sum(), "length": (ep_length * d).sum()}
        for name, val in (info.get("episode") or {}).items():
            sums["episode/" + name] = (jnp.asarray(val, jnp.float32) * d).sum()

        transition = (runner.obs, runner.reset, action, logp, value, boot_reward, done)
        stepped = Runner(env_state, obs, hidden, done, jnp.where(done, 0.0, ep_return),
                         jnp.where(done, 0, ep_length), inputs, stale_after(env, done))
        kept = runner._replace(episode_inputs=inputs, inputs_stale=stale_after(env, jnp.zeros_like(done)))
        runner = jax.lax.cond(i < num_steps, lambda: stepped, lambda: kept)
        return runner, (transition, sums)

    # The sums are scan outputs, one per step, added up after: a carry would need their names
    # before the scan, i.e. one more trace of env.step. The extra iteration reuses the last key.
    keys = jax.random.split(key, num_steps)
    keys = jnp.concatenate([keys, keys[-1:]])
    runner_out, (transitions, step_sums) = jax.lax.scan(step, runner, (keys, jnp.arange(num_steps + 1)))
    obs, resets, actions, logp, values, rewards, dones = transitions
    first = lambda x: x[:num_steps]  # noqa: E731
    sums = jax.tree.map(lambda x: first(x).sum(axis=0), step_sums)
    buffer = Rollout(obs, first(resets), first(actions), first(logp), first(values), first(rewards),
                     first(dones), runner.hidden, values[num_steps])
    return runner_out, buffer, sums


def stale_after(env, done):
    """The runner's ``inputs_stale`` after a step: the envs that start an episode (() for an
    env without episode inputs)."""
    return () if env.episode is None else done


def _episode_sources(resets):
    """(starts bool[T*B], source int32[T*B]) of a [T, B] stretch, flattened step-major:
    where an episode's inputs are made (step 0 and every episode start after it) and, for
    each step, the flat index of its episode's start (the last at or before it in its column)."""
    t, b = resets.shape
    starts = resets.at[0].set(True)
    steps = jnp.broadcast_to(jnp.arange(t)[:, None], (t, b))
    start = jax.lax.cummax(jnp.where(starts, steps, 0), axis=0)
    return starts.reshape(-1), (start * b + jnp.arange(b)[None, :]).reshape(-1)


def _flatten(obs, t, b):
    return jax.tree.map(lambda x: x.reshape((t * b,) + x.shape[2:]), obs)


def _unflatten(obs, t, b):
    return jax.tree.map(lambda x: x.reshape((t, b) + x.shape[1:]), obs)


def expand_sequence(env, obs, resets):
    """The network observations of a [T, B] stretch of a rollout (obs leaves [T, B, ...],
    resets bool[T, B]). An env with episode inputs makes them only at step 0 and at the
    episode starts after it, B rows at a time; every step takes its episode's (those of the
    last start at or before it in its column)."""
    t, b = resets.shape
    flat = _flatten(obs, t, b)
    if env.episode is None:
        expanded = env.expand_obs(flat)
    else:
        starts, source = _episode_sources(resets)
        table = map_selected(env.inputs_of, starts, b, empty_inputs(env, flat), flat)
        expanded = env.episode.show(flat, jax.tree.map(lambda x: x[source], table))
    return _unflatten(expanded, t, b)


def encodes_per_episode(env) -> bool:
    """Whether ``encoded_sequence`` applies: the env's episode hooks name the input each step
    shows and how the policy encodes it (``EpisodeInputs.encodes``)."""
    return env.episode is not None and env.episode.encodes


def encoded_sequence(env, params, obs, resets):
    """``expand_sequence``'s network observations, but with each episode input encoded once:
    at step 0 and each episode start after it (B rows at a time, differentiably, see
    ``map_selected_differentiable``), each episode's inputs are made and every alternative
    encoded (``EpisodeInputs.encode``); each step then takes its episode's encoding of the
    alternative it shows (``EpisodeInputs.choice``; the encoding of zeros where it shows none)
    as obs["encoded"][name], in place of the input itself. Needs ``encodes_per_episode``."""
    t, b = resets.shape
    flat = _flatten(obs, t, b)
    starts, source = _episode_sources(resets)
    hooks = env.episode
    enc = hooks.encoder(params)
    # The inputs are made outside the differentiated map (no gradient flows into them), so its
    # backward pass recomputes only the encodings, from this table.
    inputs = map_selected(env.inputs_of, starts, b, empty_inputs(env, flat), flat)

    def encode_episodes(p, rows):
        return {name: _encode_rows(hooks.encode, p, name, x) for name, x in rows.items()}

    table = map_selected_differentiable(encode_episodes, starts, b, enc, inputs)
    choice = hooks.choice(flat)
    expanded = hooks.show(flat, inputs)   # its entries of the inputs are replaced below
    encoded = {}
    for name, rows in table.items():
        absent = hooks.encode(enc, name, jnp.zeros((1,) + inputs[name].shape[2:], inputs[name].dtype))
        picked = rows[source, jnp.maximum(choice, 0)]
        encoded[name] = jnp.where((choice >= 0)[:, None], picked, absent)
    net_obs = {k: v for k, v in expanded.items() if k not in table}
    return _unflatten({**net_obs, "encoded": {**net_obs.get("encoded", {}), **encoded}}, t, b)


def _encode_rows(encode, params, name, x):
    """float32[M, K, d]: ``encode`` of each of the K alternatives x[M, K, ...]."""
    m, k = x.shape[:2]
    return encode(params, name, x.reshape((m * k,) + x.shape[2:])).reshape(m, k, -1)


def empty_inputs(env, obs):
    """Zeros shaped as the episode inputs of ``obs`` (leading axis M), without computing them."""
    shapes = jax.eval_shape(env.inputs_of, obs)
    return jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)


def truncated_values(policy, env, params, hidden, final_obs, truncated, capacity: int = 0, inputs=()):
    """V(final_obs) where ``truncated`` (zeros elsewhere), with the given (pre-reset) hidden
    state and the finished episodes' inputs. The network runs on groups of at most
    ``capacity`` gathered envs (0: num_envs // 8), as many as the truncated envs fill, and not
    at all when none is truncated."""
    n = truncated.shape[0]
    cap = group_size(n, capacity)
    no_reset = jnp.zeros((cap,), bool)
    value = lambda h, o, i: forward_step(policy, env, params, h, o, no_reset, i)[2]  # noqa: E731
    return map_selected(value, truncated, cap, jnp.zeros((n,), jnp.float32), hidden, final_obs, inputs)
