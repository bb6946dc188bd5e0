"""A PureJaxRL-style actor-critic on gesjax's gymnax face: python examples/external_loop.py [ENV [UPDATES]]."""
import sys

import jax
import jax.numpy as jnp

import gesjax
from gesjax.ppo.adam import adam_init, adam_update, linear_schedule
from gesjax.sim import STOP


def features(obs):
    """A small input: the depth view pooled to 8x8, whether a gesture is shown, and a constant 1."""
    d = obs["depth"][..., 0]
    pooled = d.reshape(*d.shape[:-2], 8, d.shape[-2] // 8, 8, -1).mean((-3, -1)).reshape(*d.shape[:-2], 64)
    shown = (jnp.abs(obs["gesture"]) > 0).any((-2, -1)).astype(jnp.float32)[..., None]
    return jnp.concatenate([pooled, shown, jnp.ones_like(shown)], -1)


def train(env_name="kitchen/referencing", updates=50, num_envs=16, num_steps=16, lr=0.05, seed=0, **overrides):
    """Per-update loss, mean step reward and fraction of Stop actions (``overrides``: gesjax.make's)."""
    env = gesjax.make(env_name, **overrides)
    env_params, step = env.default_params, jax.vmap(env.step, in_axes=(0, 0, 0, None))
    net = lambda p, obs: (features(obs) @ p["actor"], features(obs) @ p["critic"])  # noqa: E731
    params = {"actor": jnp.zeros((66, env.num_actions)), "critic": jnp.zeros(66)}
    key, k_reset = jax.random.split(jax.random.PRNGKey(seed))
    obs, state = jax.vmap(env.reset, in_axes=(0, None))(jax.random.split(k_reset, num_envs), env_params)

    def env_step(carry, _):
        p, obs, state, key = carry
        key, k_act, k_step = jax.random.split(key, 3)
        action = jax.random.categorical(k_act, net(p, obs)[0])
        nxt, state, reward, done, _ = step(jax.random.split(k_step, num_envs), state, action, env_params)
        return (p, nxt, state, key), (obs, action, reward, done.astype(jnp.float32))

    def loss_fn(p, obs, action, reward, done, last_value):
        discounted = lambda g, x: (x[0] + 0.99 * g * (1 - x[1]),) * 2  # noqa: E731  (return, output)
        returns = jax.lax.scan(discounted, last_value, (reward, done), reverse=True)[1]
        logits, value = net(p, obs)
        logp = jnp.take_along_axis(jax.nn.log_softmax(logits), action[..., None], -1)[..., 0]
        entropy = -(jax.nn.softmax(logits) * jax.nn.log_softmax(logits)).sum(-1).mean()
        advantage = jax.lax.stop_gradient(returns - value)
        return -(logp * advantage).mean() + 0.5 * ((returns - value) ** 2).mean() - 0.01 * entropy

    def update(carry, _):
        p, opt, obs, state, key = carry
        (_, obs, state, key), batch = jax.lax.scan(env_step, (p, obs, state, key), None, num_steps)
        loss, grads = jax.value_and_grad(loss_fn)(p, *batch, jax.lax.stop_gradient(net(p, obs)[1]))
        p, opt, _ = adam_update(grads, opt, p, linear_schedule(lr, lr, 0))
        return (p, opt, obs, state, key), {"loss": loss, "reward": batch[2].mean(),
                                           "stop_fraction": (batch[1] == STOP).mean()}

    carry = (params, adam_init(params), obs, state, key)
    return jax.device_get(jax.jit(lambda c: jax.lax.scan(update, c, None, updates)[1])(carry))


if __name__ == "__main__":
    print(train(*sys.argv[1:2], *map(int, sys.argv[2:3])))
