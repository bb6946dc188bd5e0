"""Planar move-and-slide physics (``gesjax.sim.planar``, ``EnvConfig(physics="planar")``):
exact moves and turns in free space, no penetration of walls or rotated boxes (measured by
MuJoCo's own geom distance), sliding, the human, agreement with the MJX path on real scenes,
and the env built with it."""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax.scenes.mjcf import AGENT_CONAFFINITY, AGENT_CONTYPE, HUMAN_CONAFFINITY, HUMAN_GEOMS
from gesjax.sim import EnvConfig, GesThorEnv, human, physics, planar
from tiny_room import WALL_X, room_xml

pytestmark = pytest.mark.slow  # MJX and planar envs compiled side by side

SUBSTEPS = EnvConfig().physics_substeps
MAX_ACTIONS = 10
FIELDS = ("geom_pos", "geom_quat", "geom_size", "geom_rbound")
FAR = (50.0, 50.0)                # a human standing out of the way


def _human_xml():
    lines = []
    for name, shape, geo, r, collide in HUMAN_GEOMS:
        where = "pos" if shape == "sphere" else "fromto"
        aff = HUMAN_CONAFFINITY if collide else 0
        lines.append(f'<geom name="{name}" type="{shape}" {where}="{" ".join(map(str, geo))}" '
                     f'size="{r}" conaffinity="{aff}"/>')
    return "\n      ".join(lines)


def tiny_xml(extra=""):
    return room_xml("tiny_planar_room",
                    head='<option timestep="0.05"/>\n  <default><geom condim="1" contype="0" '
                         'conaffinity="1"/></default>',
                    furniture=f"""<geom name="crate" type="box" pos="-1.0 -1.2 0.3" size="0.3 0.2 0.3" euler="0 0 30"/>
    <geom name="mat" type="box" pos="1.0 -1.5 0.02" size="0.16 0.16 0.02"/>
    <geom name="shelf" type="box" pos="1.0 1.5 1.95" size="0.3 0.3 0.05"/>
    <geom name="parked" type="box" pos="0 0 -50" size="0.01 0.01 0.01"/>
    {extra}""", human=_human_xml(), agent_contype=AGENT_CONTYPE,
                    agent_conaffinity=AGENT_CONAFFINITY)


def one_scene_fields(mj):
    return {k: np.asarray(getattr(mj, k))[None] for k in FIELDS}


def geom_id(mj, name):
    return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name)


@pytest.fixture(scope="module")
def tiny():
    mj = mujoco.MjModel.from_xml_string(tiny_xml())
    fp = planar.select(planar.scene_footprints(mj, one_scene_fields(mj)), 0)
    shape = planar.human_shape(mj)

    @jax.jit
    def run(xy, heading, actions, human_xy, human_yaw):
        disks = planar.human_disks(shape, human_xy, human_yaw)

        def body(carry, action):
            r = planar.move(fp, disks, carry[0], carry[1], action, SUBSTEPS)
            return (r.xy, r.heading), (r.xy, r.heading, r.displacement, r.collided)

        return jax.lax.scan(body, (xy, jnp.int32(heading)), actions)[1]

    def go(xy, heading, actions, human_xy=FAR, human_yaw=0.0):
        """Positions, headings, displacements, collision flags after each action."""
        n = len(actions)
        padded = list(actions) + [physics.STOP] * (MAX_ACTIONS - n)
        out = run(jnp.asarray(xy, jnp.float32), heading, jnp.asarray(padded, jnp.int32),
                  jnp.asarray(human_xy, jnp.float32), jnp.float32(human_yaw))
        return tuple(np.asarray(x)[:n] for x in jax.device_get(out))

    def distance(xy, geom, human_xy=FAR, human_yaw=0.0):
        """MuJoCo's signed distance between the agent capsule at ``xy`` and a geom."""
        d = mujoco.MjData(mj)
        d.qpos[:2] = xy
        d.mocap_pos[0] = [*human_xy, 0.0]
        d.mocap_quat[0] = [np.cos(human_yaw / 2), 0, 0, np.sin(human_yaw / 2)]
        mujoco.mj_kinematics(mj, d)
        return mujoco.mj_geomDistance(mj, d, geom_id(mj, "agent_geom"), geom_id(mj, geom), 5.0, None)

    return mj, fp, go, distance


def test_footprints_take_only_what_the_agent_can_touch(tiny):
    mj, fp, _, _ = tiny
    valid = np.asarray(fp.valid)
    names = {mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in np.asarray(fp.geom)[valid]}
    assert names == {"wall_e", "wall_w", "wall_n", "wall_s", "crate", "mat"}   # no floor/shelf/parked
    k = list(np.asarray(fp.geom)).index(geom_id(mj, "crate"))
    np.testing.assert_allclose(fp.yaw[k], np.deg2rad(30), atol=1e-6)
    np.testing.assert_allclose(fp.half[k], [0.3, 0.2], atol=1e-6)
    mat = list(np.asarray(fp.geom)).index(geom_id(mj, "mat"))
    # the capsule's rounded end meets a 4 cm box at sqrt(0.2² - 0.16²) = 0.12 m
    np.testing.assert_allclose(fp.clearance[mat], 0.12, atol=1e-6)
    shape = planar.human_shape(mj)
    colliding = [(n, r) for n, _, _, r, c in HUMAN_GEOMS if c]
    assert [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in shape.geom] == \
        [n for n, _ in colliding]
    np.testing.assert_allclose(shape.reach, [r + 0.2 for _, r in colliding], atol=1e-6)


def test_non_yaw_rotations_and_non_boxes_are_rejected():
    tilted = mujoco.MjModel.from_xml_string(tiny_xml(
        '<geom name="ramp" type="box" pos="0 1 0.3" size="0.3 0.3 0.3" euler="20 0 0"/>'))
    with pytest.raises(ValueError, match="'ramp'.*horizontal axis"):
        planar.scene_footprints(tilted, one_scene_fields(tilted))
    ball = mujoco.MjModel.from_xml_string(tiny_xml(
        '<geom name="ball" type="sphere" pos="0 1 0.3" size="0.3"/>'))
    with pytest.raises(ValueError, match="'ball' is not a box"):
        planar.scene_footprints(ball, one_scene_fields(ball))


def test_free_space_moves_turns_and_stop(tiny):
    _, _, go, _ = tiny
    for heading in (0, 3, 7):                       # 0°, 45°, 105°
        xy, _, disp, hit = go([0.0, 0.0], heading, [physics.MOVE_AHEAD] * 3)
        step = np.diff(np.vstack([[0.0, 0.0], xy]), axis=0)
        np.testing.assert_allclose(np.linalg.norm(step, axis=1), 0.25, atol=0.01)
        yaw = np.deg2rad(15 * heading)
        np.testing.assert_allclose(step / 0.25, [[np.cos(yaw), np.sin(yaw)]] * 3, atol=0.02)
        assert not hit.any()
    actions = [physics.ROTATE_LEFT] * 3 + [physics.ROTATE_RIGHT] * 5 + [physics.STOP]
    xy, heading, disp, hit = go([0.5, -0.5], 0, actions)
    np.testing.assert_array_equal(heading, [1, 2, 3, 2, 1, 0, 23, 22, 22])   # 15° a turn
    np.testing.assert_array_equal(xy, [[0.5, -0.5]] * len(actions))
    assert not hit.any() and (disp == 0).all()


def test_walking_into_a_wall_never_penetrates_and_flags_collisions(tiny):
    _, _, go, distance = tiny
    xy, _, disp, hit = go([1.0, 0.0], 0, [physics.MOVE_AHEAD] * 8)
    gaps = np.array([distance(p, "wall_e") for p in xy])
    assert gaps.min() > -0.02, gaps.min()            # the true capsule-box distance
    assert gaps[-1] < 0.02                           # it does reach the wall
    free = xy[:, 0] < WALL_X - 0.2 - 0.25
    assert not hit[:3].any() and hit[-3:].all() and not hit[free].any()
    assert (disp[hit] < 0.24).all()


def test_moving_at_45_degrees_to_a_wall_slides_along_it(tiny):
    _, _, go, distance = tiny
    xy, _, disp, hit = go([1.3, -1.0], 3, [physics.MOVE_AHEAD] * 8)     # 45° towards +x wall
    assert min(distance(p, "wall_e") for p in xy) > -0.02
    assert (np.abs(xy[-4:, 0] - (WALL_X - 0.2)) < 0.02).all()           # on the wall
    dy = np.diff(xy[:, 1])[-3:]
    np.testing.assert_allclose(dy, 0.25 * np.sin(np.deg2rad(45)), atol=0.01)   # slides on +y
    assert hit[-3:].all()


def test_a_yaw_rotated_box_and_a_low_box_are_hit_where_mujoco_says(tiny):
    mj, _, go, distance = tiny
    # (geom, start, heading straight at it, glancing headings that slide along it)
    for geom, start, straight, glancing in (("crate", [-1.0, 0.2], 18, (17, 19)),
                                            ("crate", [0.4, -1.2], 12, (11, 13)),
                                            ("mat", [1.0, -0.2], 18, ())):
        for heading in (straight, *glancing):
            xy, _, _, hit = go(start, heading, [physics.MOVE_AHEAD] * 8)
            gaps = np.array([distance(p, geom) for p in xy])
            assert gaps.min() > -0.02, (geom, heading, gaps.min())        # never inside it
            assert gaps.min() < 0.02, (geom, heading, gaps)                # but it got there
            assert hit.any() or heading != straight, (geom, heading)


def test_the_human_blocks_the_agent(tiny):
    _, _, go, distance = tiny
    for human_yaw in (0.0, 1.0, np.pi):
        xy, _, _, hit = go([-1.8, 1.0], 0, [physics.MOVE_AHEAD] * 6, (-0.5, 1.0), human_yaw)
        gaps = [min(distance(p, g, (-0.5, 1.0), human_yaw)
                    for g in ("human_torso", "human_head", "human_leg_l", "human_leg_r")) for p in xy]
        assert min(gaps) > -0.02 and gaps[-1] < 0.02, gaps
        assert hit[-2:].all()


def test_a_step_takes_the_feasible_displacement_nearest_to_its_increment():
    """A step's displacement meets every overlapping contact (normal · x >= penetration) and
    no displacement that does is nearer to the increment (checked against a dense sample)."""
    rng = np.random.default_rng(1)
    grid = np.stack(np.meshgrid(*[np.linspace(-0.4, 0.4, 401)] * 2), -1).reshape(-1, 2)
    found_some = False
    for _ in range(30):
        angle = rng.uniform(0, 2 * np.pi, 5)
        normal = np.stack([np.cos(angle), np.sin(angle)], -1).astype(np.float32)
        pen = rng.uniform(-0.05, 0.1, 5).astype(np.float32)
        active = pen > 0
        d = rng.normal(0.0, 0.1, 2).astype(np.float32)
        x, found = planar._nearest_feasible(jnp.asarray(pen), jnp.asarray(normal),
                                            jnp.asarray(active), jnp.asarray(d))
        feasible = grid[np.all((grid @ normal.T >= pen) | ~active, axis=1)]
        if not found:
            assert len(feasible) == 0
            continue
        found_some = True
        x = np.asarray(x)
        assert np.all((normal @ x >= pen - 1e-5) | ~active), (x, pen, normal)
        nearest = np.linalg.norm(feasible - d, axis=1).min() if len(feasible) else np.inf
        assert np.linalg.norm(x - d) <= nearest + 1e-6
    assert found_some


# ----- against MJX on real scenes ------------------------------------------------------------

SCENES = ("bathroom_01", "bedroom_02")
N_POSES = 512


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(physics="planar", scene_names=SCENES, resolution=32, num_envs=4,
                                max_steps=6, method="referencing"))


def _start_poses(env, n, rng):
    """Navigable cell centres (3/4 of them next to a blocked cell), random headings; a
    quarter with the human 0.45-0.75 m ahead, the others with the human out of the way."""
    sc = env.scenes
    cells = []
    for s in range(len(sc.names)):
        nav = sc.navigable[s]
        pad = np.pad(nav, 1)
        edge = nav & ~(pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:])
        for mask, near in ((edge, True), (nav, False)):
            i, j = np.nonzero(mask)
            cells.append((np.full(len(i), s), sc.grid_origin[s] + np.stack([j, i], -1) * 0.25, near))
    near = [c for c in cells if c[2]]
    anywhere = [c for c in cells if not c[2]]

    def pick(groups, k):
        scene = np.concatenate([g[0] for g in groups])
        xy = np.concatenate([g[1] for g in groups])
        idx = rng.integers(len(xy), size=k)
        return scene[idx], xy[idx]

    s1, x1 = pick(near, 3 * n // 4)
    s2, x2 = pick(anywhere, n - 3 * n // 4)
    scene, xy = np.concatenate([s1, s2]).astype(np.int32), np.concatenate([x1, x2]).astype(np.float32)
    heading = rng.integers(physics.NUM_HEADINGS, size=n).astype(np.int32)
    yaw = np.deg2rad(15.0 * heading) + rng.uniform(-0.5, 0.5, n)
    ahead = xy + rng.uniform(0.45, 0.75, n)[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], -1)
    with_human = rng.random(n) < 0.25
    human_xy = np.where(with_human[:, None], ahead, np.float32(FAR)).astype(np.float32)
    human_yaw = rng.uniform(-np.pi, np.pi, n).astype(np.float32)
    return scene, xy, heading, human_xy, human_yaw


@pytest.fixture(scope="module")
def agreement(env):
    """MJX (``physics.act`` on the env's own model) against ``planar.move``: every pose takes
    MoveAhead, then one of the four actions from the pose MJX reached (touching walls and
    furniture); planar makes the same moves from the same starts."""
    rng = np.random.default_rng(0)
    scene, xy, heading, human_xy, human_yaw = _start_poses(env, N_POSES, rng)
    second = (np.arange(N_POSES) % physics.NUM_ACTIONS).astype(np.int32)
    sub = env.cfg.physics_substeps
    layout = physics.agent_layout(env.mj_model)   # with MJX's contact candidates

    def mjx_two(scene, xy, heading, human_xy, human_yaw, second):
        m = env.scene_model(scene)
        d = human.place(physics.set_pose(layout, env.data0, xy, heading), env.mocap,
                        human_xy, human_yaw)

        def body(carry, action):
            d, h = carry
            r = physics.act(m, layout, d, h, action, sub)
            return (r.data, r.heading), (r.xy, r.heading, r.collided)

        return jax.lax.scan(body, (d, heading), jnp.stack([jnp.int32(physics.MOVE_AHEAD), second]))[1]

    def planar_one(footprints, scene, xy, heading, human_xy, human_yaw, action):
        disks = planar.human_disks(env.human_shape, human_xy, human_yaw)
        r = planar.move(planar.select(footprints, scene), disks, xy, heading, action, sub)
        return r.xy, r.collided

    mjx_xy, mjx_heading, mjx_hit = jax.device_get(jax.jit(jax.vmap(mjx_two))(
        scene, xy, heading, human_xy, human_yaw, second))
    # the comparisons: (cell start, MoveAhead) and (MJX's pose after it, second action)
    starts = np.concatenate([xy, mjx_xy[:, 0]])
    heads = np.concatenate([heading, mjx_heading[:, 0]])
    actions = np.concatenate([np.zeros(N_POSES, np.int32), second])
    reps = lambda a: np.concatenate([a, a])
    args = (reps(scene), starts, heads, reps(human_xy), reps(human_yaw), actions)
    run = jax.jit(jax.vmap(planar_one, in_axes=(None, 0, 0, 0, 0, 0, 0)))
    pl_xy, pl_hit = jax.device_get(run(env.footprints, *args))
    blind = env.footprints._replace(valid=np.zeros_like(env.footprints.valid))
    blind_xy, _ = jax.device_get(run(blind, args[0], starts, heads, np.full_like(starts, 1e3),
                                     args[4], actions))
    ref_xy = np.concatenate([mjx_xy[:, 0], mjx_xy[:, 1]])
    ref_hit = np.concatenate([mjx_hit[:, 0], mjx_hit[:, 1]])
    return dict(actions=actions, ref_xy=ref_xy, ref_hit=ref_hit, xy=pl_xy, hit=pl_hit,
                blind_xy=blind_xy, starts=starts)


#: The issue's bounds: planar and MJX end within 1 cm of each other in 99.9% of the moves,
#: and neither overlaps anything by more than 2 cm.
AGREE_DISTANCE, AGREE_FRACTION, MAX_OVERLAP = 0.01, 0.999, 0.02


def _agreement(xy, ref_xy, actions) -> dict:
    """The xy error figures of ``xy`` against ``ref_xy``: fractions within 1 and 2 cm (all
    moves, MoveAheads), 99th percentile and maximum (metres)."""
    err = np.linalg.norm(xy - ref_xy, axis=1)
    move = actions == physics.MOVE_AHEAD
    return {"within_1cm": (err < AGREE_DISTANCE).mean(), "within_2cm": (err < 0.02).mean(),
            "move_within_1cm": (err[move] < AGREE_DISTANCE).mean(),
            "p99": np.percentile(err, 99), "max": err.max()}


def _agrees(figures: dict) -> bool:
    return figures["within_1cm"] >= AGREE_FRACTION and figures["p99"] < AGREE_DISTANCE


def _show(label: str, f: dict) -> str:
    return (f"{label}: within 1 cm {f['within_1cm']:.2%} (MoveAhead {f['move_within_1cm']:.2%}), "
            f"within 2 cm {f['within_2cm']:.2%}, error p99 {f['p99']:.4f} m, max {f['max']:.4f} m")


def test_planar_agrees_with_mjx_on_real_scenes(agreement):
    a = agreement
    err = np.linalg.norm(a["xy"] - a["ref_xy"], axis=1)
    move = a["actions"] == physics.MOVE_AHEAD
    figures = _agreement(a["xy"], a["ref_xy"], a["actions"])
    flags = (a["hit"] == a["ref_hit"]).mean()
    print(f"\n{len(err)} moves ({move.sum()} MoveAhead, {a['ref_hit'][move].mean():.1%} of them "
          f"collided); collision flags agree {flags:.2%}\n" + _show("planar vs MJX", figures))
    assert move.sum() >= 200 and a["ref_hit"][move].mean() > 0.2    # the sample tests contacts
    # What disagreement is left comes from the capsule's rounded end against a low box's
    # edge: MJX's contact, linear in the 3-D depth, pushes the agent further than the
    # horizontal clearance planar solves for exactly (both end clear of the box).
    assert _agrees(figures), figures
    assert flags >= 0.99
    for k in range(physics.NUM_ACTIONS):
        sel = a["actions"] == k
        assert sel.sum() >= 100 and (err[sel] < AGREE_DISTANCE).mean() >= 0.99, k
    # The same criteria fail for motion that ignores the obstacles.
    blind = _agreement(a["blind_xy"], a["ref_xy"], a["actions"])
    print(_show("ignoring obstacles", blind))
    assert not _agrees(blind), blind


@pytest.fixture(scope="module")
def batch_fns(env):
    """The planar env's jitted batch_reset and batch_step (traced once for the module)."""
    return jax.jit(env.batch_reset), jax.jit(env.batch_step)


def test_planar_env_steps_a_batch_deterministically(batch_fns):
    reset, step = batch_fns
    actions = jax.random.randint(jax.random.PRNGKey(9), (8, 4), 0, physics.NUM_ACTIONS)

    def rollout():
        obs, state = reset(jax.random.PRNGKey(3))
        log = []
        for k in range(len(actions)):
            obs, state, reward, term, trunc, info = step(jax.random.PRNGKey(k), state, actions[k])
            log.append(jax.device_get((state.xy, state.heading, state.collision, reward, term,
                                       trunc, obs["depth"])))
        return log

    first, again = rollout(), rollout()
    for a, b in zip(first, again):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    for xy, _, _, reward, _, _, depth in first:
        assert np.isfinite(xy).all() and np.isfinite(reward).all() and np.isfinite(depth).all()
    assert len({np.asarray(x[0]).tobytes() for x in first}) > 1             # it moved


def test_unknown_physics_is_rejected():
    with pytest.raises(ValueError, match="EnvConfig.physics.*'bogus'.*mjx.*planar"):
        EnvConfig(physics="bogus")
    assert EnvConfig().physics == "planar"
    assert dataclasses.replace(EnvConfig(), physics="mjx").physics == "mjx"


def test_an_mjx_env_steps_like_the_planar_env(env, batch_fns):
    """The env's MJX branch moves as ``physics.act`` does; from the same starts its agents
    end within 1 cm of where the planar env's do, overlapping nothing (MuJoCo's own collider
    on the CPU measures the overlap), with the same rewards. The MJX env is stepped through
    ``batch_advance``, the step's move, success test and reward without the auto-reset and
    the images (the physics does not touch them; compiling them again took a minute)."""
    mjx_env = GesThorEnv(dataclasses.replace(env.cfg, physics="mjx"), scenes=env.scenes,
                         personas=env.personas)
    action = jnp.array([physics.MOVE_AHEAD, physics.MOVE_AHEAD, physics.ROTATE_LEFT, physics.STOP])
    reset, step = batch_fns
    _, state = reset(jax.random.PRNGKey(3))
    _, after, reward, *_ = step(jax.random.PRNGKey(0), state, action)

    def act(s, a):
        return physics.act(mjx_env.scene_model(s.episode.scene), mjx_env.layout, mjx_env._data(s),
                           s.heading, a, mjx_env.cfg.physics_substeps).xy

    def advance_and_act(s, a):  # one compile for both
        after, reward, *_ = mjx_env.batch_advance(s, a)
        return after.xy, reward, jax.vmap(act)(s, a)
    xy_m, reward_m, xy_act = jax.jit(advance_and_act)(state, action)
    state, xy, reward = jax.device_get((state, after.xy, reward))
    np.testing.assert_allclose(xy_m, xy_act, atol=1e-6)
    assert np.linalg.norm(xy - state.xy, axis=1)[:2].max() > 0.1          # the MoveAheads moved
    assert np.linalg.norm(xy_m - xy, axis=1).max() < AGREE_DISTANCE, (xy, xy_m)
    ep = state.episode
    assert _deepest_overlap(env, ep.scene, xy_m, ep.human_xy, ep.human_yaw).max() < MAX_OVERLAP
    np.testing.assert_allclose(reward_m, reward, atol=1e-6)


def _deepest_overlap(env, scene, xy, human_xy, human_yaw):
    """Per pose, MuJoCo's (CPU, exact collider) deepest overlap in metres of the agent capsule
    with anything it collides with: each scene's geoms in the template, the human placed."""
    mj = env.mj_model.__copy__()
    agent = env.layout.geom
    others = np.nonzero(planar._collides_with(mj, agent, np.arange(mj.ngeom)))[0]
    depth = np.zeros(len(xy))
    for s in np.unique(scene):
        for k, v in env.scenes.geom_fields.items():
            getattr(mj, k)[:] = np.asarray(v)[s]
        d = mujoco.MjData(mj)
        for i in np.nonzero(scene == s)[0]:
            d.qpos[list(env.layout.qpos[:2])] = xy[i]
            d.mocap_pos[0] = [*human_xy[i], 0.0]
            d.mocap_quat[0] = [np.cos(human_yaw[i] / 2), 0, 0, np.sin(human_yaw[i] / 2)]
            mujoco.mj_kinematics(mj, d)
            gap = min(mujoco.mj_geomDistance(mj, d, agent, int(g), 1.0, None) for g in others)
            depth[i] = max(0.0, -gap)
    return depth


def test_neither_physics_enters_furniture(env, agreement):
    """Measured by MuJoCo's own collider on the CPU over the agreement sample: neither
    planar's nor MJX's end poses overlap anything by more than 2 cm (MJX's contacts are its
    nearest geoms by true distance, not by bounding sphere, and none at a box corner is
    missed: ``gesjax.sim.mjx_contacts``)."""
    a = agreement
    rng = np.random.default_rng(0)  # the agreement fixture's draw: the same scenes and humans
    scene, _, _, human_xy, human_yaw = _start_poses(env, N_POSES, rng)
    reps = lambda x: np.concatenate([x, x])
    scene, human_xy, human_yaw = reps(scene), reps(human_xy), reps(human_yaw)
    ours = _deepest_overlap(env, scene, a["xy"], human_xy, human_yaw)
    ref = _deepest_overlap(env, scene, a["ref_xy"], human_xy, human_yaw)
    print(f"\ndeepest overlap: planar {ours.max():.4f} m, MJX {ref.max():.4f} m (over 1 cm: "
          f"planar {(ours > 0.01).sum()}, MJX {(ref > 0.01).sum()} of {len(ref)} poses)")
    assert ours.max() < MAX_OVERLAP
    assert ref.max() < MAX_OVERLAP
