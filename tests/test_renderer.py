"""The env's images come from one Renderer, made by one factory from the config or passed in."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.sim import EnvConfig, GesThorEnv
from gesjax.sim.renderer import CulledRenderer, KernelRenderer, Renderer, make_renderer


class FlatRenderer(Renderer):
    """Every pixel the same colour and depth: shows that the env renders through it alone."""

    def one(self, view):
        r = self.resolution
        return {"rgb": jnp.full((r, r, 3), 0.25, jnp.float32), "depth": jnp.full((r, r, 1), 0.5, jnp.float32)}


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(room_type="kitchen", resolution=32, num_envs=4))


def test_the_factory_follows_the_config_and_the_machine_table(env, monkeypatch):
    """On this CPU the XLA caster culls (gesjax.machine); cull fraction 0 casts each view
    alone; on a GPU the Pallas kernel casts, as gesjax.train's env would at the same flags."""
    assert isinstance(env.renderer, CulledRenderer) and env.renderer.kernel == "xla"
    plain = make_renderer(EnvConfig(resolution=32, cull_fraction=0.0), env.caster, env.plan)
    assert type(plain) is Renderer and plain.keys is None
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    for res in (64, 224):
        assert isinstance(make_renderer(EnvConfig(resolution=res), env.caster, env.plan), KernelRenderer)


def test_a_passed_renderer_renders_every_image(env):
    """Reset, the batch step's images and its final images all come from the renderer passed
    in (here as a function of the env that makes it)."""
    flat = GesThorEnv(env.cfg, scenes=env.scenes, personas=env.personas,
                      renderer=lambda e: FlatRenderer(e.caster, e.cfg.resolution))
    obs, state = jax.jit(flat.batch_reset)(jax.random.PRNGKey(0))
    last = state._replace(t=jnp.full((4,), flat.cfg.max_steps - 1, jnp.int32))
    out, _, _, _, _, info = jax.jit(flat.batch_step)(jax.random.PRNGKey(1), last, jnp.zeros(4, jnp.int32))
    for images in (obs, out, info["final_obs"]):
        np.testing.assert_array_equal(images["rgb"], 0.25)
        np.testing.assert_array_equal(images["depth"], 0.5)
    np.testing.assert_array_equal(flat.observe(jax.tree.map(lambda x: x[0], state))["rgb"], 0.25)
