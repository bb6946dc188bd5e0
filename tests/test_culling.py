"""Strip culling (gesjax.sim.culling): batched images equal the unculled caster's."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import machine
from gesjax.sim import EnvConfig, GesThorEnv, camera, culling, physics

pytestmark = pytest.mark.slow  # compiles culled and full casters

N = 16
RES = 50          # not a multiple of the strip width: the last strip is padded and cropped


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(room_type="all", split="val", resolution=RES, num_envs=N,
                                segmentation=True))


@pytest.fixture(scope="module")
def states(env):
    """Random poses over all room types; half of them 0.8 m in front of the human, facing it
    (its ten capsules crowd a few strips, which then overflow the budget)."""
    _, state = jax.jit(env.batch_reset)(jax.random.PRNGKey(3))

    @jax.jit  # one compile, not one per op
    def place(state):
        heading = jax.random.randint(jax.random.PRNGKey(4), (N,), 0, physics.NUM_HEADINGS)
        yaw = physics.heading_angle(heading)
        facing = jnp.stack([jnp.cos(yaw), jnp.sin(yaw)], -1)
        near_human = state.episode.human_xy - 0.8 * facing
        close = (jnp.arange(N) % 2 == 0)[:, None]
        return state._replace(heading=heading, xy=jnp.where(close, near_human, state.xy))

    return place(state)


def test_sphere_on_any_ray_of_a_strip_is_kept_and_one_behind_is_culled():
    rng = np.random.default_rng(0)
    frame = camera.camera_frame(1.0, -2.0, 0.7)
    u = culling.strip_offsets(64)[3]
    _, v = camera.pixel_offsets(64)
    us, vs, ts = rng.choice(u, 500), rng.choice(v, 500), rng.uniform(0.05, 9.0, 500)
    dirs = (frame.forward[None] + us[:, None] * frame.right[None] + vs[:, None] * frame.up[None])
    points = ts[:, None] * dirs                       # on a ray, relative to the camera
    radius = rng.uniform(0.01, 0.5, 500)
    offset = rng.normal(size=(500, 3))
    centres = points + 0.99 * radius[:, None] * offset / np.linalg.norm(offset, axis=1,
                                                                        keepdims=True)
    keep = culling.in_pyramid(jnp.asarray(centres, jnp.float32), jnp.asarray(radius, jnp.float32),
                              frame, u[0], u[-1], v[-1], v[0])
    assert np.asarray(keep).all()
    behind = -2.0 * np.asarray(frame.forward)[None] + np.zeros((1, 3))
    left = 3.0 * np.asarray(frame.forward - 2.0 * frame.right)[None]   # far left of strip 3
    out = culling.in_pyramid(jnp.asarray(np.concatenate([behind, left]), jnp.float32),
                             jnp.full((2,), 0.3), frame, u[0], u[-1], v[-1], v[0])
    assert not np.asarray(out).any()


@pytest.fixture(scope="module")
def full_cast(env, states):
    """(geom, x, y, yaw, plan) of the states' views and their unculled keys (the reference
    of both budgets, cast once)."""
    geom, plan = jax.jit(jax.vmap(env.view))(states)[:2]
    yaw = physics.heading_angle(states.heading)
    x, y = states.xy[:, 0], states.xy[:, 1]
    full = jax.jit(jax.vmap(lambda g, x, y, yaw, p: env.caster.nearest_keys(g, x, y, yaw, RES, p)))(
        geom, x, y, yaw, plan)
    return (geom, x, y, yaw, plan), full


@pytest.mark.parametrize("fraction", [0.5, 0.05])
def test_culled_batch_images_equal_the_full_cast(env, full_cast, fraction):
    """At the default budget and at one so small that most strips are cast again (several
    recast groups), every image equals the unculled cast: the same geom per pixel, depth and
    colour within the caster's packed-key precision of t."""
    culler = culling.StripCuller(env.caster, env.plan, fraction)
    (geom, x, y, yaw, plan), full = full_cast
    keys = jax.jit(lambda *a: culler.batch_keys(*a[:4], RES, a[4]))(geom, x, y, yaw, plan)
    hit, gid, t = map(np.asarray, env.caster.decode(full))
    _, got_gid, got_t = map(np.asarray, env.caster.decode(keys))
    np.testing.assert_array_equal(got_gid, gid)
    np.testing.assert_allclose(got_t[hit], t[hit], rtol=2.0 ** -14)
    _, overflow = jax.jit(jax.vmap(culler.culled_strip_keys, in_axes=(0, 0, 0, 0, None, 0)),
                          static_argnums=4)(geom, x, y, yaw, RES, plan)
    share = float(np.mean(overflow))
    assert (share < 0.25) if fraction == 0.5 else (share > 0.5), share


def test_env_batch_images_match_observe(env, states):
    batch = jax.jit(env.batch_images)(states)
    single = jax.jit(jax.vmap(env.observe))(states)
    np.testing.assert_array_equal(batch["segmentation"], single["segmentation"])
    np.testing.assert_allclose(batch["depth"], single["depth"], atol=1e-4)
    np.testing.assert_allclose(batch["rgb"], single["rgb"], atol=1e-3)
    assert batch["rgb"].shape == (N, RES, RES, 3)


def test_budgets_follow_the_fraction(env):
    culler = culling.StripCuller(env.caster, env.plan, 0.5)
    for group, budget in culler.budget.items():
        width = env.plan[group].shape[1]
        assert budget == (0 if width == 0 else max(1, -(-width // 2)))
    with pytest.raises(ValueError, match="cull fraction"):
        culling.StripCuller(env.caster, env.plan, 0.0)


def test_candidate_counts_say_which_strips_overflow(env, full_cast):
    """A strip is recast exactly when one of its groups has more candidates than the
    group's budget, so the counts tell what a cull fraction costs before it runs."""
    culler = culling.StripCuller(env.caster, env.plan, 0.2)
    (geom, x, y, yaw, plan), _ = full_cast
    counts = jax.jit(jax.vmap(culler.candidate_counts, in_axes=(0, 0, 0, 0, None, 0)),
                     static_argnums=4)(geom, x, y, yaw, RES, plan)
    _, overflow = jax.jit(jax.vmap(culler.culled_strip_keys, in_axes=(0, 0, 0, 0, None, 0)),
                          static_argnums=4)(geom, x, y, yaw, RES, plan)
    over = np.zeros(overflow.shape, bool)
    for group, count in counts.items():
        assert count.shape == overflow.shape
        assert np.all(np.asarray(count) <= plan[group].shape[-1])
        over |= np.asarray(count) > culler.budget[group]
    np.testing.assert_array_equal(over, np.asarray(overflow))
    assert 0 < over.mean() < 1
    assert np.asarray(counts["yaw_box"]).max() > 0


def test_default_fraction_culls_on_a_cpu_and_on_an_accelerator_only_at_224(monkeypatch):
    """EnvConfig.cull_fraction None: a CPU culls at every resolution; an accelerator only at
    224x224 (gesjax.machine.DEFAULTS): an env built on one to cast with the XLA caster at 64x64
    renders without a culler, and one at 224x224 with the budgets of fraction 0.35."""
    assert [machine.cull_fraction(r) for r in (32, 64, 224)] == [0.5] * 3
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    assert [machine.cull_fraction(r) for r in (32, 64, 128, 223)] == [0.0] * 4
    assert machine.cull_fraction(224) == 0.35
    xla = dict(room_type="kitchen", num_envs=2, ray_kernel="xla")
    assert GesThorEnv(EnvConfig(resolution=64, **xla)).renderer.keys is None
    at_224 = GesThorEnv(EnvConfig(resolution=224, **xla))
    assert at_224.renderer.keys.budget == culling.StripCuller(at_224.caster, at_224.plan, 0.35).budget
