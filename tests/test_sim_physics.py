"""Agent motion through MJX physics on a tiny template scene (docs/interfaces.md layout):
exact moves and turns in free space, no penetration, sliding along walls, collision flags."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax.mjx_import import mjx
from gesjax.sim import EnvConfig, physics
from tiny_room import WALL_X, room_xml

pytestmark = pytest.mark.slow  # steps MJX physics

ROOM_XML = room_xml(
    "tiny_room",
    head="""<option timestep="0.05" integrator="implicitfast"/>
  <custom>
    <numeric name="max_geom_pairs" data="4"/>
    <numeric name="max_contact_points" data="4"/>
  </custom>
  <asset><material name="matte"/></asset>
  <default><geom material="matte" condim="1" contype="0" conaffinity="1"/></default>""",
    furniture='<geom name="crate" type="box" pos="-1.2 -1.2 0.3" size="0.3 0.3 0.3"/>',
    human="""<geom name="human_torso" type="capsule" fromto="0 0 1.02 0 0 1.36" size="0.16" conaffinity="2"/>
      <geom name="human_head" type="sphere" pos="0 0 1.585" size="0.105" conaffinity="2"/>
      <geom name="human_leg_l" type="capsule" fromto="0 0.1 0.82 0 0.1 0.1" size="0.075" conaffinity="2"/>
      <geom name="human_leg_r" type="capsule" fromto="0 -0.1 0.82 0 -0.1 0.1" size="0.075" conaffinity="2"/>""",
    human_pos="-1 1 0")

SUBSTEPS = EnvConfig().physics_substeps
MAX_ACTIONS = 10


@pytest.fixture(scope="module")
def sim():
    mj = physics.tune_model(mujoco.MjModel.from_xml_string(ROOM_XML), 0.05, 4)
    model = mjx.put_model(mj)
    layout = physics.agent_layout(mj)
    data0 = mjx.make_data(mj)

    @jax.jit
    def run(xy, heading, actions):
        """Positions, headings, displacements and collision flags after each action."""
        d = physics.set_pose(layout, data0, xy, heading)

        def body(carry, action):
            d, h = carry
            r = physics.act(model, layout, d, h, action, SUBSTEPS)
            return (r.data, r.heading), (r.xy, r.heading, r.displacement, r.collided,
                                         r.data.qpos[layout.qpos[2]])

        return jax.lax.scan(body, (d, jnp.int32(heading)), actions)[1]

    def go(xy, heading, actions):
        """One compiled length: pad with Stops, return the given actions' results."""
        n = len(actions)
        padded = list(actions) + [physics.STOP] * (MAX_ACTIONS - n)
        out = run(jnp.asarray(xy, jnp.float32), heading, jnp.asarray(padded, jnp.int32))
        return tuple(np.asarray(x)[:n] for x in jax.device_get(out))
    return go


def test_move_ahead_covers_a_quarter_metre_in_free_space(sim):
    for heading in (0, 3, 7):                       # 0°, 45°, 105°
        xy, _, disp, hit, _ = sim([0.0, 0.0], heading, [physics.MOVE_AHEAD] * 3)
        step = np.diff(np.vstack([[0.0, 0.0], xy]), axis=0)
        np.testing.assert_allclose(np.linalg.norm(step, axis=1), 0.25, atol=0.01)
        yaw = np.deg2rad(15 * heading)
        np.testing.assert_allclose(step / 0.25, [[np.cos(yaw), np.sin(yaw)]] * 3, atol=0.02)
        assert not hit.any()


def test_rotations_turn_exactly_fifteen_degrees_and_stop_stays(sim):
    actions = [physics.ROTATE_LEFT] * 3 + [physics.ROTATE_RIGHT] * 5 + [physics.STOP]
    xy, heading, disp, hit, yaw = sim([0.5, -0.5], 0, actions)
    np.testing.assert_array_equal(heading, [1, 2, 3, 2, 1, 0, 23, 22, 22])
    np.testing.assert_allclose(yaw, np.deg2rad(15.0 * heading), atol=1e-6)
    np.testing.assert_allclose(xy, [[0.5, -0.5]] * len(actions), atol=1e-4)
    assert not hit.any()


def test_walking_into_a_wall_never_penetrates_and_flags_collisions(sim):
    xy, _, disp, hit, _ = sim([1.0, 0.0], 0, [physics.MOVE_AHEAD] * 8)
    limit = WALL_X - 0.2                               # capsule surface touches the wall
    assert (xy[:, 0] <= limit + 0.02).all(), xy[:, 0].max() - limit
    assert xy[-1, 0] > limit - 0.02                    # it does reach the wall
    free = xy[:, 0] < limit - 0.25
    assert not hit[:3].any() and hit[-3:].all()
    assert (disp[hit] < 0.24).all() and not hit[free].any()
    assert np.isfinite(xy).all()


def test_moving_at_an_angle_to_a_wall_slides_along_it(sim):
    xy, _, disp, hit, _ = sim([1.3, -1.0], 2, [physics.MOVE_AHEAD] * 10)   # 30° towards +x wall
    assert (xy[:, 0] <= WALL_X - 0.2 + 0.02).all()
    on_wall = xy[:, 0] > WALL_X - 0.2 - 0.02
    assert on_wall[-4:].all()
    dy = np.diff(xy[:, 1])[-3:]
    assert (dy > 0.5 * 0.25 * np.sin(np.deg2rad(30))).all()     # keeps going along +y
    assert hit[-3:].all()


def test_the_human_blocks_the_agent(sim):
    xy, _, disp, hit, _ = sim([-2.0 + 0.3, 1.0], 0, [physics.MOVE_AHEAD] * 6)  # towards (-1, 1)
    assert (xy[:, 0] < -1.0 - 0.16 - 0.2 + 0.02).all()
    assert hit[-2:].all()


def test_turn_wraps_and_layout_names_missing_parts():
    assert int(physics.turn(23, physics.ROTATE_LEFT)) == 0
    assert int(physics.turn(0, physics.ROTATE_RIGHT)) == 23
    assert int(physics.turn(5, physics.MOVE_AHEAD)) == 5
    bare = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    with pytest.raises(ValueError, match="agent_x"):
        physics.agent_layout(bare)
