"""The Pallas ray kernel (gesjax.sim.ray_kernel, interpreted on the CPU) finds the XLA
caster's nearest hits, and an env that casts with it observes the same images."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import machine
from gesjax.sim import EnvConfig, GesThorEnv, physics
from gesjax.sim.ray_kernel import BatchKernel

pytestmark = pytest.mark.slow  # the Pallas kernel runs interpreted on the CPU

N = 6
RES = 40          # not a multiple of the tile: padded pixels are cropped


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(room_type="all", split="val", resolution=RES, num_envs=N,
                                segmentation=True, ray_kernel="xla", cull_fraction=0.0))


@pytest.fixture(scope="module")
def states(env):
    """Fresh episodes over all room types; every other agent 0.8 m in front of the human,
    facing it (its capsules fill the view)."""
    _, state = jax.jit(env.batch_reset)(jax.random.PRNGKey(5))

    @jax.jit
    def place(state):
        yaw = physics.heading_angle(state.heading)
        facing = jnp.stack([jnp.cos(yaw), jnp.sin(yaw)], -1)
        close = (jnp.arange(N) % 2 == 0)[:, None]
        return state._replace(xy=jnp.where(close, state.episode.human_xy - 0.8 * facing, state.xy))

    return place(state)


@pytest.mark.parametrize("tile, cull_tiles, cull_images", [(16, True, True), (32, False, False)])
def test_kernel_keys_match_the_xla_caster(env, states, tile, cull_tiles, cull_images):
    """Each pixel's nearest geom and its depth at the packed key's precision (relative
    2^-16 here; the tolerance is 4 steps), for tiles that split the image and that pad it,
    with each image and tile skipping the geoms its rays cannot hit and without; humans,
    targets and walls all show."""
    geom, plan = jax.jit(jax.vmap(env.view))(states)[:2]
    x, y = states.xy[:, 0], states.xy[:, 1]
    yaw = physics.heading_angle(states.heading)
    xla = jax.jit(jax.vmap(lambda g, a, b, c, p: env.caster.nearest_keys(g, a, b, c, RES, p)))(
        geom, x, y, yaw, plan)
    kernel = BatchKernel(env.caster, tile=tile, cull_tiles=cull_tiles, cull_images=cull_images)
    keys = jax.jit(lambda *a: kernel.batch_keys(*a[:4], RES, a[4]))(geom, x, y, yaw, plan)
    assert keys.shape == (N, RES, RES)
    hit, gid, t = map(np.asarray, env.caster.decode(xla))
    _, got_gid, got_t = map(np.asarray, env.caster.decode(keys))
    assert np.mean(got_gid == gid) > 0.999
    same = hit & (got_gid == gid)
    np.testing.assert_allclose(got_t[same], t[same], rtol=2.0 ** -14)
    shown = set(np.unique(gid[hit]).tolist())
    assert set(env.caster.groups["capsule"].tolist()) & shown      # the human
    assert len(shown) > 20 and 0.5 < hit.mean() <= 1.0


def test_kernel_under_vmap_gives_each_batch_its_own_keys(env, states):
    """Runs batched in one program (``--seeds``, ``--methods``) vmap the env, so the kernel
    is vmapped over a leading axis of batches: each batch's keys are those it gets alone."""
    geom, plan = jax.jit(jax.vmap(env.view))(states)[:2]
    yaw = physics.heading_angle(states.heading)
    args = (geom, states.xy[:, 0], states.xy[:, 1], yaw, plan)
    kernel = BatchKernel(env.caster)
    cast = lambda *a: kernel.batch_keys(*a[:4], RES, a[4])   # noqa: E731
    halves = jax.tree.map(lambda a: a.reshape(2, N // 2, *a.shape[1:]), args)
    together = jax.jit(jax.vmap(cast))(*halves)
    alone = [jax.jit(cast)(*jax.tree.map(lambda a: a[i], halves)) for i in range(2)]
    np.testing.assert_array_equal(np.asarray(together), np.stack(alone))


def test_env_with_the_kernel_steps_and_observes_the_same_images(env, states):
    """batch_step through the kernel, on the last step of every episode: the final images
    (the finished envs' group) and the fresh episodes' images are those that the XLA caster
    renders for the same states."""
    pallas_env = GesThorEnv(EnvConfig(room_type="all", split="val", resolution=RES, num_envs=N,
                                      segmentation=True, ray_kernel="pallas"),
                            scenes=env.scenes, personas=env.personas)
    assert isinstance(pallas_env.renderer.keys, BatchKernel)
    last = states._replace(t=jnp.full((N,), env.cfg.max_steps - 1, jnp.int32))
    action = jnp.array([physics.STOP, 0, 1, 2, physics.STOP, 0])
    obs, out, _, terminated, truncated, info = jax.jit(pallas_env.batch_step)(
        jax.random.PRNGKey(1), last, action)
    assert np.all(np.asarray(terminated | truncated))
    after = jax.jit(env.batch_advance)(last, action)[0]
    observe = jax.jit(jax.vmap(env.observe))
    for images, state in ((obs, out), (info["final_obs"], after)):
        expected = observe(state)
        assert np.mean(np.asarray(images["segmentation"] == expected["segmentation"])) > 0.999
        np.testing.assert_allclose(images["depth"], expected["depth"], atol=1e-3)


def test_bad_kernel_settings_are_named():
    with pytest.raises(ValueError, match="ray_kernel"):
        EnvConfig(ray_kernel="cuda")
    with pytest.raises(ValueError, match="cull_fraction"):
        EnvConfig(ray_kernel="pallas", cull_fraction=0.5)
    with pytest.raises(ValueError, match="power of two"):
        BatchKernel(None, tile=24)


def test_which_kernel_an_env_config_gets(monkeypatch):
    """A named kernel is kept; None is "xla" when a cull fraction asks for strip culling,
    else the backend's default; the Pallas kernel never culls."""
    assert machine.ray_kernel_of("pallas", None) == "pallas"
    assert machine.ray_kernel_of("xla", 0.0) == "xla"
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    assert machine.ray_kernel_of(None, 0.35) == "xla"
    assert machine.ray_kernel_of(None, None) == machine.ray_kernel_of(None, 0.0) == "pallas"
    assert machine.ray_setup(224) == ("pallas", 0.0)
    assert machine.ray_setup(224, "xla") == ("xla", 0.35)


def test_a_gpu_env_casts_through_the_kernel_and_a_cpu_env_through_xla(monkeypatch):
    """The default kernel is the one measured faster on the backend: "xla" on this CPU (the
    kernel would run interpreted), "pallas" on a GPU at every resolution, 224x224 included
    (the kernel beat the culled XLA caster there too)."""
    assert machine.default("ray_kernel") == "xla"
    on_cpu = GesThorEnv(EnvConfig(room_type="kitchen", resolution=64, num_envs=2))
    assert not isinstance(on_cpu.renderer.keys, BatchKernel)
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    assert machine.default("ray_kernel") == "pallas"
    for res in (64, 224):
        env = GesThorEnv(EnvConfig(room_type="kitchen", resolution=res, num_envs=2))
        assert isinstance(env.renderer.keys, BatchKernel) and env.renderer.kernel == "pallas"


def test_a_run_casts_through_the_kernel_only_on_one_device(monkeypatch):
    """--ray-kernel auto leaves the env its backend's default on one device and asks for the
    XLA caster over several devices or hosts (a program sharded by envs cannot split the
    kernel's custom call); a named kernel is passed on as it is."""
    from gesjax.runs import training
    from gesjax.experiment import TrainConfig, env_config, resolve_defaults

    run = resolve_defaults(TrainConfig(room_type="kitchen"))
    assert env_config(run).ray_kernel is None
    assert env_config(dataclasses.replace(run, num_devices=2)).ray_kernel == "xla"
    assert env_config(dataclasses.replace(run, distributed=True)).ray_kernel == "xla"
    monkeypatch.setattr(jax, "devices", lambda: [None] * 4)     # four local devices, all used
    assert env_config(run).ray_kernel == "xla"
    for kernel in ("xla", "pallas"):
        named = dataclasses.replace(run, ray_kernel=kernel, num_devices=2)
        assert env_config(named).ray_kernel == kernel
        assert f"images by the {kernel} ray kernel" in training.where(named)   # its first line
