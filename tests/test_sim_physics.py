"""Agent motion through MJX physics on a tiny template scene (docs/interfaces.md layout):
exact moves and turns in free space, no penetration, sliding along walls, collision flags,
and what MJX checks of the agent's contacts (its nearest geoms, a box corner's contact)."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax.mjx_import import mjx
from gesjax.sim import EnvConfig, mjx_contacts, physics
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


# ----- what MJX checks of the agent's contacts (gesjax.sim.mjx_contacts) ---------------------

#: The tiny room with two long partitions: near the crate their bounding spheres and the
#: walls' come closer to the agent's than the crate's does, so MJX's own broad phase, kept to
#: max_geom_pairs (4) pairs, would leave the crate out.
CROWDED_XML = ROOM_XML.replace(
    '<geom name="crate"',
    '<geom name="bar_1" type="box" pos="0.5 0 0.5" size="0.05 2 0.5"/>\n    '
    '<geom name="bar_2" type="box" pos="-0.2 0.3 0.5" size="1.5 0.05 0.5"/>\n    '
    '<geom name="crate"')
BESIDE_CRATE = (-0.69, -1.2)          # the agent 1 cm from the crate's east face


def _place(mj, xy):
    """MuJoCo data with the agent at ``xy`` (kinematics done)."""
    d = mujoco.MjData(mj)
    d.qpos[:2] = xy
    mujoco.mj_kinematics(mj, d)
    return d


def _gap(mj, xy, geom):
    """MuJoCo's (CPU) signed distance between the agent at ``xy`` and ``geom``."""
    g = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, geom)
    return mujoco.mj_geomDistance(mj, _place(mj, xy), physics.agent_layout(mj).geom, g, 5.0, None)


@pytest.fixture(scope="module")
def crowded():
    mj = physics.tune_model(mujoco.MjModel.from_xml_string(CROWDED_XML), 0.05, 4)
    return mj, mjx.put_model(mj), physics.agent_layout(mj), mjx.make_data(mj)


def test_mjx_own_broad_phase_would_drop_the_crate(crowded):
    """The crowded room exercises the broad phase: by MJX's bounding-sphere key the crate is
    not among the max_geom_pairs pairs checked when the agent is beside it."""
    mj, _, layout, _ = crowded
    d = _place(mj, BESIDE_CRATE)
    ids = np.asarray(layout.contacts.geom)
    key = (np.linalg.norm(d.geom_xpos[ids] - d.geom_xpos[layout.geom], axis=1)
           - mj.geom_rbound[ids] - mj.geom_rbound[layout.geom])
    kept = {mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, int(g))
            for g in ids[np.argsort(key)[:4]]}
    assert "crate" not in kept and len(ids) == 7, kept


def test_ranked_keys_are_the_true_distances(crowded):
    """With ``ranked_model`` the broad-phase key of every pair of the agent is MuJoCo's own
    capsule-box distance, wherever the agent stands (touching, apart, slightly inside)."""
    mj, model, layout, data0 = crowded
    c = layout.contacts
    ids = np.asarray(c.geom)
    poses = np.array([BESIDE_CRATE, (-0.72, -1.2), (-0.75, -0.85), (1.75, 2.0), (0.0, 0.0)],
                     np.float32)

    @jax.jit
    def keys(xy):
        d = mjx.kinematics(model, physics.set_pose(layout, data0, xy, 0))
        m = mjx_contacts.ranked_model(c, model, d)
        return (jnp.linalg.norm(d.geom_xpos[ids] - d.geom_xpos[c.agent], axis=1)
                - m.geom_rbound[ids] - m.geom_rbound[c.agent])

    for xy in poses:
        got = np.asarray(keys(jnp.asarray(xy)))
        d = _place(mj, xy)
        want = [mujoco.mj_geomDistance(mj, d, c.agent, int(g), 5.0, None) for g in ids]
        np.testing.assert_allclose(got, want, atol=1e-4, err_msg=str(xy))


def test_walking_into_a_crowded_crate_never_sinks_into_it(crowded):
    _, model, layout, data0 = crowded

    @jax.jit
    def walk(xy):
        def body(carry, _):
            d, h = carry
            r = physics.act(model, layout, d, h, physics.MOVE_AHEAD, SUBSTEPS)
            return (r.data, r.heading), r.xy
        return jax.lax.scan(body, (physics.set_pose(layout, data0, xy, 12), jnp.int32(12)),
                            None, length=6)[1]

    xy = np.asarray(walk(jnp.array([0.1, -1.2], jnp.float32)))       # heading 12: towards -x
    mj = crowded[0]
    gaps = np.array([_gap(mj, p, "crate") for p in xy])
    assert gaps.min() > -0.02 and gaps[-1] < 0.02, gaps                # it reaches the crate


def test_a_contact_beside_a_box_corner_is_found():
    """Just past the end of the crate's east face, within a few degrees of its normal, the
    agent overlaps the crate's vertical edge: MJX's own capsule-box collider finds no contact
    there (a step with the crate among the checked pairs leaves the agent where it is);
    ``mjx_contacts.step`` pushes it out."""
    mj = physics.tune_model(mujoco.MjModel.from_xml_string(ROOM_XML), 0.05, 4)
    model, layout = mjx.put_model(mj), physics.agent_layout(mj)
    corner = np.array([-0.9, -0.9])                                    # the crate's (+x, +y) corner
    xy = (corner + [0.1525, 0.0075]).astype(np.float32)        # 0.1527 m off: 4.7 cm inside
    assert _gap(mj, xy, "crate") < -0.04
    d = physics.set_pose(layout, mjx.make_data(mj), jnp.asarray(xy), 0)
    ranked = jax.jit(lambda d: mjx.step(mjx_contacts.ranked_model(layout.contacts, model, d), d))
    plain = np.asarray(ranked(d).qpos[:2])
    fixed = np.asarray(jax.jit(lambda d: mjx_contacts.step(layout.contacts, model, d))(d).qpos[:2])
    np.testing.assert_allclose(plain, xy, atol=1e-6)                   # no contact, no push
    assert abs(_gap(mj, fixed, "crate")) < 0.002, fixed                # pushed out, touching
