"""Auto-reset and batching around the env core (``GesThorEnv``'s ``transition``).

``auto_reset_step`` is one env's step: the core's transition, then a fresh episode where the
old one ended (``info["final_obs"]`` and ``info["episode"]`` describe the finished one).
``BatchedEnv`` steps ``num_envs`` envs at once and bounds the work that only a few of them
need each step: the success test runs for the stopping envs only, at most ``stop_capacity`` at
a time, and only the finished envs sample a fresh episode and render their final images, in
groups of at most ``final_obs_capacity`` (``selected.map_selected``: as many groups as they
fill, so the results are those of every env doing everything).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gesjax.selected import map_selected
from gesjax.sim import metrics, physics

IMAGE_KEYS = ("rgb", "depth", "segmentation")


def auto_reset_step(env, key, state, action):
    """One step of one env with auto-reset: (obs, state, reward, terminated, truncated,
    info)."""
    after, reward, terminated, truncated, succeeded = env.transition(state, action)
    done = terminated | truncated
    out = jax.tree.map(lambda a, b: jnp.where(done, a, b), env.fresh(key, after), after)
    info = {"final_obs": env.observe(after), "episode": metrics.summary(after.stats),
            "success": succeeded}
    return env.observe(out), out, reward, terminated, truncated, info


class BatchedEnv:
    """``num_envs`` envs of ``env`` stepped together with auto-reset, as ``jax.vmap`` of
    ``reset`` and ``auto_reset_step`` gives them. ``stop_capacity`` 0: 30% of num_envs (random
    actions stop 25%); ``final_obs_capacity`` 0: num_envs // 32 (episodes of 30 to 100 steps
    end 1-3% of envs a step); both at least 1."""

    def __init__(self, env, num_envs: int, final_obs_capacity: int = 0, stop_capacity: int = 0):
        self.env, self.num_envs = env, num_envs
        self.stop_capacity = stop_capacity or max(1, (3 * num_envs) // 10)
        self.final_obs_capacity = final_obs_capacity or max(1, num_envs // 32)

    def reset(self, key, method=None):
        """(obs, state) of ``num_envs`` fresh episodes (leading axis num_envs), all under
        ``method`` (default the config's)."""
        env = self.env
        method = env.method_of(method)
        keys = jax.random.split(key, self.num_envs)
        state = jax.vmap(lambda k: env.start_sampled(k, method))(keys)
        return env.batch_observe(state), state

    def advance(self, state, action):
        """``env.transition`` over the batch (no auto-reset), the success test run only for
        the stopping envs."""
        env, n = self.env, self.num_envs
        moved = jax.vmap(env.move)(state, action)
        stopped = jnp.asarray(action) == physics.STOP
        succeeded = map_selected(jax.vmap(env.would_succeed), stopped, self.stop_capacity,
                                 jnp.zeros((n,), bool), jax.vmap(env.moved)(state, moved))
        return jax.vmap(env.advance)(state, action, moved, succeeded)

    def step(self, key, state, action):
        """``auto_reset_step`` over the batch (``advance``): only the envs whose episode ended
        sample a fresh one and render their final images."""
        env, capacity = self.env, self.final_obs_capacity
        keys = jax.random.split(key, self.num_envs)
        after, reward, terminated, truncated, succeeded = self.advance(state, action)
        done = terminated | truncated
        out = map_selected(jax.vmap(env.fresh), done, capacity, after, keys, after)
        obs = env.batch_observe(out)
        final_obs = {**obs, **jax.vmap(env.compact_obs)(after)}
        images = {k: obs[k] for k in IMAGE_KEYS if k in obs}
        final_images = map_selected(lambda s: env.batch_images(s, few=True), done, capacity,
                                    images, after)
        final_obs.update(final_images)
        info = {"final_obs": final_obs, "episode": jax.vmap(metrics.summary)(after.stats),
                "success": succeeded}
        return obs, out, reward, terminated, truncated, info
