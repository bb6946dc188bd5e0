"""The stacked MJX model batches different scenes in one jit, and MJX physics steps them."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax import SCENES_DIR
from gesjax.mjx_import import mjx
from gesjax.scenes import load_scenes

pytestmark = pytest.mark.slow  # steps MJX physics

NAMES = ["kitchen_03", "bathroom_11", "living_room_30", "bedroom_22"]


@pytest.fixture(scope="module")
def stacked():
    batch = load_scenes(names=NAMES)
    model, in_axes = batch.stacked_model()
    return batch, model, in_axes


def _pick(model, in_axes, idx):
    return jax.tree.map(lambda x, a: x[idx] if a == 0 else x, model, in_axes)


def test_vmapped_forward_matches_each_scenes_own_model(stacked):
    batch, model, in_axes = stacked
    assert set(batch.geom_fields) >= {"geom_pos", "geom_size", "geom_rgba", "geom_rbound"}

    @jax.jit
    @jax.vmap
    def xpos(idx):
        m = _pick(model, in_axes, idx)
        return mjx.forward(m, mjx.make_data(m)).geom_xpos

    order = jnp.array([2, 0, 3, 1, 0])
    out = np.asarray(xpos(order))
    for row, idx in enumerate(np.asarray(order)):
        m = mujoco.MjModel.from_xml_path(str(SCENES_DIR / f"{NAMES[idx]}.xml"))
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(out[row], d.geom_xpos, atol=1e-5)
    # the scenes really differ
    assert np.abs(out[0] - out[1]).max() > 0.5


def test_mjx_step_runs_and_the_agent_moves(stacked):
    batch, model, in_axes = stacked

    @jax.jit
    @jax.vmap
    def run(idx, qpos):
        m = _pick(model, in_axes, idx)
        d = mjx.make_data(m).replace(qpos=qpos, ctrl=jnp.array([0.5, 0.0, 1.0]))
        d = jax.lax.fori_loop(0, 4, lambda _, d: mjx.step(m, d), d)
        return d.qpos

    starts = []
    for s in range(2):
        i, j = np.argwhere(batch.start_mask[s])[0]
        x, y = batch.grid_origin[s] + np.array([j, i]) * 0.25
        starts.append([x, y, 0.0])
    q = np.asarray(run(jnp.arange(2), jnp.array(starts, jnp.float32)))
    assert np.isfinite(q).all()
    assert (q[:, 0] > np.array(starts)[:, 0] + 0.02).all()      # moved along +x
    assert (q[:, 2] > 0.05).all()                               # turned
    np.testing.assert_allclose(q[:, 1], np.array(starts)[:, 1], atol=1e-3)
