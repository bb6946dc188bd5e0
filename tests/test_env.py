"""End-to-end checks of GesThorEnv on the val scenes (one compiled env for the module)."""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax.gestures import NUM_FRAMES, NUM_MUSCLES
from gesjax.scenes import CELL_SIZE, ROOM_TYPES
from gesjax.mjx_import import mjx
from gesjax.sim import EnvConfig, GesThorEnv, eval_sets, human, methods, physics
from gesjax.sim.posing import GeomPoser

N = 8
RES = 32


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(room_type="all", split="val", method="referencing+intervention",
                                resolution=RES, num_envs=N))


@pytest.fixture(scope="module")
def fns(env):
    heads = jnp.arange(physics.NUM_HEADINGS)
    every_heading = lambda s: jax.vmap(lambda h: env.would_succeed(s._replace(heading=h)))(heads)
    return {"step": jax.jit(env.batch_step), "reset_to": jax.jit(jax.vmap(env.reset_to)),
            "reset": jax.jit(env.batch_reset),
            "succeed_any_heading": jax.jit(jax.vmap(every_heading))}


@pytest.fixture(scope="module")
def val_episodes(env):
    """Two saved val episodes per room type (8 envs mixing all four room types)."""
    eps = eval_sets.load_eval_set(eval_sets.path_for("val"), env.scenes)
    room = env.scenes.room_type[np.asarray(eps.scene)]
    idx = np.concatenate([np.nonzero(room == r)[0][[3, 140]] for r in range(len(ROOM_TYPES))])
    return jax.tree.map(lambda x: x[idx], eps)


@pytest.fixture(scope="module")
def random_run(env, fns):
    """200 steps of a random policy from a fresh batch (states, obs, rewards, infos)."""
    obs, state = fns["reset"](jax.random.PRNGKey(7))
    keys = jax.random.split(jax.random.PRNGKey(8), 200)
    actions = jax.random.randint(jax.random.PRNGKey(9), (200, N), 0, physics.NUM_ACTIONS)
    log = []
    for k in range(200):
        out = fns["step"](keys[k], state, actions[k])
        log.append(jax.device_get((state, obs, actions[k]) + out))
        obs, state = out[0], out[1]
    return log


def test_observation_layout_matches_the_contract(env, fns, val_episodes):
    obs, state = fns["reset_to"](val_episodes)
    assert obs["rgb"].shape == (N, RES, RES, 3) and obs["rgb"].dtype == jnp.float32
    assert obs["depth"].shape == (N, RES, RES, 1)
    assert obs["target"].dtype == jnp.int32 and obs["human_pose"].shape == (N, 4)
    assert obs["collision"].shape == (N,)
    np.testing.assert_array_equal(obs["target"], val_episodes.category)
    for k in ("rgb", "depth", "human_pose"):
        assert np.isfinite(np.asarray(obs[k])).all()
    assert 0 <= float(obs["depth"].min()) and float(obs["depth"].max()) <= 1
    assert float(obs["rgb"].std()) > 0.05            # shaded scenes, not a flat colour
    rooms = env.scenes.room_type[np.asarray(state.episode.scene)]
    assert set(rooms.tolist()) == set(range(len(ROOM_TYPES)))
    hp = np.asarray(obs["human_pose"])
    np.testing.assert_allclose(hp[:, 2] ** 2 + hp[:, 3] ** 2, 1, atol=1e-5)
    # The human figure is at the relative position the pose reports.
    yaw = np.deg2rad(15.0 * np.asarray(state.heading))
    d = np.asarray(state.episode.human_xy - state.xy)
    np.testing.assert_allclose(hp[:, 0], np.cos(yaw) * d[:, 0] + np.sin(yaw) * d[:, 1], atol=1e-5)


def test_depth_and_segmentation_match_mujoco_mj_ray(env, fns, val_episodes):
    obs, state = fns["reset_to"](val_episodes)
    seg_env = GesThorEnv(dataclasses.replace(env.cfg, segmentation=True), scenes=env.scenes,
                         personas=env.personas)
    seg_obs = jax.jit(jax.vmap(seg_env.observe))(state)
    np.testing.assert_array_equal(seg_obs["depth"], obs["depth"])
    m = env.mj_model.__copy__()
    for e in (0, 5):          # a kitchen and a bedroom episode
        s = int(state.episode.scene[e])
        for field, values in env.scenes.geom_fields.items():
            if hasattr(m, field):
                getattr(m, field)[:] = values[s]
        d = mujoco.MjData(m)
        x, y = np.asarray(state.xy[e], np.float64)
        d.qpos[:3] = [x, y, np.deg2rad(15.0 * int(state.heading[e]))]
        d.mocap_pos[0] = [*np.asarray(state.episode.human_xy[e]), 0]
        hy = float(state.episode.human_yaw[e])
        d.mocap_quat[0] = [np.cos(hy / 2), 0, 0, np.sin(hy / 2)]
        mujoco.mj_forward(m, d)
        yaw = d.qpos[2]
        fwd, right = np.array([np.cos(yaw), np.sin(yaw), 0]), np.array([np.sin(yaw), -np.cos(yaw), 0])
        centres = ((np.arange(RES) + 0.5) / RES * 2 - 1)
        ref = np.zeros((RES, RES))
        ref_gid = np.zeros((RES, RES), np.int32)
        gid = np.zeros(1, np.int32)
        for i in range(RES):
            for j in range(RES):
                vec = fwd + centres[j] * right + np.array([0, 0, -centres[i]])
                t = mujoco.mj_ray(m, d, np.array([x, y, 1.5]), vec, None, 1, env.layout.body, gid)
                ref[i, j] = 10.0 if t < 0 else min(t, 10.0)
                ref_gid[i, j] = gid[0]
        err = np.abs(np.asarray(obs["depth"][e, ..., 0], np.float64) * 10.0 - ref)
        assert err.max() < 1e-3, f"episode {e}: depth error {err.max():.2e} m"
        seg = np.asarray(seg_obs["segmentation"][e])
        assert seg.shape == (RES, RES) and (seg == ref_gid).mean() > 0.99
        assert (seg == ref_gid)[ref < 9.99].mean() > 0.99


def _oracle_actions(env, state, can_succeed):
    """Follows the geodesic field: at a spot where some heading would succeed it turns there
    and stops; otherwise it takes the heading whose 0.25 m move lands nearest the goal
    (geodesic of the landing cell plus the offset from that cell's centre)."""
    tb = jax.device_get(env.tables)
    st = jax.device_get(state)
    acts = np.zeros(N, np.int32)
    angles = np.deg2rad(15.0 * np.arange(physics.NUM_HEADINGS))
    steps = 0.25 * np.stack([np.cos(angles), np.sin(angles)], -1)
    for e in range(N):
        heading = int(st.heading[e])
        ok = np.asarray(can_succeed[e])
        if ok.any():
            turns = (np.nonzero(ok)[0] - heading) % physics.NUM_HEADINGS
            turns = np.where(turns > 12, turns - physics.NUM_HEADINGS, turns)
            best = turns[np.argmin(np.abs(turns))]
            acts[e] = (physics.STOP if best == 0 else
                       physics.ROTATE_LEFT if best > 0 else physics.ROTATE_RIGHT)
            continue
        s, inst = int(st.episode.scene[e]), int(st.episode.instance[e])
        geo, origin = tb.geodesic[s, inst], tb.grid_origin[s]
        land = st.xy[e] + steps                                       # [24, 2]
        j, i = np.round((land - origin) / CELL_SIZE).astype(int).T
        inside = (i >= 0) & (i < geo.shape[0]) & (j >= 0) & (j < geo.shape[1])
        i, j = np.clip(i, 0, geo.shape[0] - 1), np.clip(j, 0, geo.shape[1] - 1)
        centre = origin + np.stack([j, i], -1) * CELL_SIZE
        cost = geo[i, j] + np.linalg.norm(land - centre, axis=-1)
        clear = np.linalg.norm(land - st.episode.human_xy[e], axis=-1) > 0.5
        cost = np.where(inside & clear & (geo[i, j] < 1e5), cost, np.inf)
        turns = (np.arange(physics.NUM_HEADINGS) - heading) % physics.NUM_HEADINGS
        turns = np.where(turns > 12, turns - physics.NUM_HEADINGS, turns)
        best = int(np.argmin(cost + 0.03 * np.abs(turns)))     # a turn costs a step
        acts[e] = (physics.MOVE_AHEAD if turns[best] == 0 else
                   physics.ROTATE_LEFT if turns[best] > 0 else physics.ROTATE_RIGHT)
    return jnp.asarray(acts)


@pytest.mark.slow
def test_oracle_reaches_every_target_with_high_spl(env, fns, val_episodes):
    obs, state = fns["reset_to"](val_episodes)
    done = np.zeros(N, bool)
    results = [None] * N
    for k in range(env.cfg.max_steps):
        acts = _oracle_actions(env, state, fns["succeed_any_heading"](state))
        obs, state, reward, term, trunc, info = fns["step"](jax.random.PRNGKey(k), state, acts)
        ended = np.asarray(term | trunc) & ~done
        for e in np.nonzero(ended)[0]:
            results[e] = {m: float(v[e]) for m, v in info["episode"].items()}
            assert bool(term[e]) and float(reward[e]) == pytest.approx(0.999)
        done |= ended
        if done.all():
            break
    assert done.all(), f"oracle episodes not finished: {np.nonzero(~done)[0]}"
    sr = np.mean([r["success"] for r in results])
    spl = np.mean([r["spl"] for r in results])
    # l is the any-angle shortest path to where the run-time test succeeds; the oracle walks
    # 0.25 m steps at 15° headings chosen from cell-centre costs, so it loses a little to it
    assert sr == 1.0 and spl >= 0.85, (sr, spl, [(r["spl"], r["shortest_path"]) for r in results])
    for r in results:
        assert r["success_1"] == 1.0 and r["stops"] == 1.0 and r["spl_1"] == r["spl"]
        # it stops where the test succeeds; its cell's centre lies within a cell of there
        assert r["final_geodesic"] <= CELL_SIZE


def test_random_policy_rarely_succeeds(random_run):
    """Uniform random actions (a Stop every 4th step on average): over 200 steps of 8 val
    envs, success within the first stop stays under 10%. With unlimited stops a random walk
    in these small rooms succeeds more often (about 15% measured over 195 val episodes),
    so that is bounded at 25%."""
    finished = [(info["episode"]["success"][e], info["episode"]["success_1"][e])
                for *_, term, trunc, info in random_run for e in np.nonzero(term | trunc)[0]]
    assert len(finished) >= 2 * N
    sr, sr_1 = np.mean(finished, axis=0)
    assert sr_1 < 0.1 and sr < 0.25, (sr_1, sr, len(finished))


def test_rewards_follow_the_rules(random_run):
    for state, obs, action, nobs, nstate, reward, term, trunc, info in random_run:
        stop = action == physics.STOP
        success = np.asarray(info["success"])
        collided = np.asarray(info["final_obs"]["collision"])
        expected = (1.0 * success - 0.001 - 0.005 * collided - 0.01 * (stop & ~success))
        np.testing.assert_allclose(reward, expected, atol=1e-6)
        np.testing.assert_array_equal(term, success)
        assert not (term & trunc).any()
        assert np.isfinite(nobs["rgb"]).all() and np.isfinite(nobs["depth"]).all()


def test_truncation_and_auto_reset_start_fresh_episodes(random_run):
    state0 = random_run[0][0]
    for state, obs, action, nobs, nstate, reward, term, trunc, info in random_run:
        for e in np.nonzero(trunc)[0]:
            assert info["episode"]["steps"][e] == 100 and not term[e]
            assert nstate.t[e] == 0 and nstate.stats.steps[e] == 0
            old = (state.episode.scene[e], state.episode.instance[e], *state.episode.start_xy[e])
            new = (nstate.episode.scene[e], nstate.episode.instance[e],
                   *nstate.episode.start_xy[e])
            assert old != new
            assert not np.array_equal(nstate.episode.gesture_key[e], state0.episode.gesture_key[e])
        for e in np.nonzero(~(term | trunc))[0]:
            assert nstate.t[e] == state.t[e] + 1
            np.testing.assert_allclose(info["final_obs"]["depth"][e], nobs["depth"][e], atol=1e-5)
    last = [r for r in random_run if r[7].any()]
    assert last, "no truncation in 100 steps"
    state, obs, action, nobs, nstate, reward, term, trunc, info = last[-1]
    # The final observation shows where the finished episode ended, not the new start.
    e = int(np.nonzero(trunc)[0][0])
    assert not np.array_equal(info["final_obs"]["depth"][e], nobs["depth"][e])


def test_gesture_shown_exactly_when_the_bearing_test_says(env, random_run):
    for state, obs, *_ in random_run:
        yaw = np.deg2rad(15.0 * state.heading)
        target = env.scenes.target_pos[state.episode.scene, state.episode.instance, :2]
        bearing = np.arctan2(target[:, 1] - state.xy[:, 1], target[:, 0] - state.xy[:, 0])
        angle = np.abs((bearing - yaw + np.pi) % (2 * np.pi) - np.pi)
        kind = obs["gesture_spec"]["kind"]
        clear = np.abs(angle - np.pi / 2) > 1e-4
        np.testing.assert_array_equal(kind[clear], np.where(angle > np.pi / 2, 2, 1)[clear])


def test_gestures_regenerate_deterministically(env, random_run):
    # Jitted (one compile each, not one per op); the two calls run the one compiled program.
    gesture = jax.jit(env.gesture)
    spec = jax.tree.map(lambda x: x[0], random_run[0][1]["gesture_spec"])
    g1, g2 = gesture(spec), gesture(spec)
    assert g1.shape == (NUM_FRAMES, NUM_MUSCLES) and g1.dtype == jnp.float32
    np.testing.assert_array_equal(g1, g2)
    assert float(jnp.abs(g1).max()) > 0
    expanded = jax.jit(env.expand_obs)(random_run[0][1])
    assert expanded["gesture"].shape == (N, NUM_FRAMES, NUM_MUSCLES)
    ep = jax.tree.map(lambda x: x[0], random_run[0][0].episode)
    none = jax.jit(lambda ep, target: methods.gesture_spec(methods.BASELINE, ep, target, jnp.zeros(2), 0.0))(
        ep, env.tables.target_pos[0, 0])
    assert int(none["kind"]) == 0 and float(none["visible"]) == 0
    assert float(jnp.abs(gesture(none)).max()) == 0.0


def test_episode_inputs_made_at_its_start_show_every_step_s_gesture(env, random_run):
    """The learner makes each episode's gestures once (``episode_inputs`` at its first
    observation) and shows them with ``expand_with``: over 200 random steps, with pointing
    and rejective gestures alternating inside episodes and episodes ending, that is exactly
    what ``expand_obs`` synthesizes at every step."""
    inputs_of, expand_with, expand, choice_of = (jax.jit(f) for f in (
        env.episode_inputs, env.expand_with, env.expand_obs, env.input_choice))
    inputs = inputs_of(random_run[0][1])
    assert inputs["gesture"].shape == (N, 2, NUM_FRAMES, NUM_MUSCLES)   # pointing, rejective
    kinds, ends, choices = set(), 0, set()
    for k, (_, obs, _, obs_next, _, _, terminated, truncated, _) in enumerate(random_run):
        shown = expand_with(obs, inputs)["gesture"]
        np.testing.assert_array_equal(shown, expand(obs)["gesture"], err_msg=f"step {k}")
        # input_choice names the row shown (the learner may show its encoding instead).
        choice = np.asarray(choice_of(obs))
        picked = np.asarray(inputs["gesture"])[np.arange(N), np.maximum(choice, 0)]
        np.testing.assert_array_equal(shown, np.where(choice[:, None, None] >= 0, picked, 0.0), err_msg=f"step {k}")
        choices |= set(choice.tolist())
        kinds |= set(np.asarray(obs["gesture_spec"]["kind"]).tolist())
        done = np.asarray(terminated | truncated)
        ends += int(done.sum())
        fresh = inputs_of(obs_next)
        inputs = jax.tree.map(lambda new, old: jnp.where(done[:, None, None, None], new, old), fresh, inputs)
    assert kinds == {1, 2} and choices == {0, 1} and ends > 0   # this method always shows one


def test_same_key_same_trajectory(env, fns):
    def run():
        obs, state = fns["reset"](jax.random.PRNGKey(3))
        for k in range(4):
            a = jax.random.randint(jax.random.PRNGKey(100 + k), (N,), 0, 4)
            obs, state, *_ = fns["step"](jax.random.PRNGKey(k), state, a)
        return jax.device_get((obs, state))
    a, b = run(), run()
    jax.tree.map(np.testing.assert_array_equal, a, b)


def test_stop_beside_another_instance_of_the_category_fails(env, fns):
    tb = jax.device_get(env.tables)
    for s in range(len(env.scenes.names)):
        cats = tb.target_category[s][tb.target_valid[s]]
        dup = [c for c in set(cats.tolist()) if (cats == c).sum() >= 2]
        if dup:
            a, b = np.nonzero(tb.target_category[s] == dup[0])[0][:2]
            spots = np.argwhere(tb.success_mask[s, b] & ~tb.success_mask[s, a]
                                & (tb.geodesic[s, a] >= 1.0))
            if len(spots):
                break
    else:
        pytest.skip("no val scene has two instances of one category far apart")
    eps = eval_sets.load_eval_set(eval_sets.path_for("val"), env.scenes)
    pick = int(np.nonzero(np.asarray(eps.scene) == s)[0][0])
    ep = jax.tree.map(lambda x: jnp.stack([x[pick]] * N), eps)
    ep = ep._replace(instance=jnp.array([a, b] * (N // 2), jnp.int32))
    obs, state = fns["reset_to"](ep)
    cell = spots[0]
    xy = tb.grid_origin[s] + cell[::-1] * CELL_SIZE
    state = state._replace(xy=jnp.broadcast_to(jnp.asarray(xy, jnp.float32), (N, 2)))
    ok = np.asarray(fns["succeed_any_heading"](state))
    assert ok[1].any() and not ok[0].any()
    heading = int(np.nonzero(ok[1])[0][0])
    state = state._replace(heading=jnp.full(N, heading, jnp.int32))
    stop = jnp.full(N, physics.STOP, jnp.int32)  # not weakly typed: the step compiled for int32 actions
    obs, nstate, reward, term, trunc, info = fns["step"](jax.random.PRNGKey(0), state, stop)
    assert not term[0] and float(reward[0]) == pytest.approx(-0.011)       # wrong instance
    assert term[1] and float(reward[1]) == pytest.approx(0.999)            # the right one
    # The failed-stop penalty fires on that step only.
    turn = jnp.full(N, physics.ROTATE_LEFT, jnp.int32)
    obs, nstate, reward, *_ = fns["step"](jax.random.PRNGKey(1), nstate, turn)
    assert float(reward[0]) == pytest.approx(-0.001)


def test_eval_sets_are_deterministic_and_replay(env, fns, tmp_path):
    one = eval_sets.generate(env.scenes, env.num_personas, per_scene=2, seed=5)
    two = eval_sets.generate(env.scenes, env.num_personas, per_scene=2, seed=5)
    jax.tree.map(np.testing.assert_array_equal, one, two)
    path = tmp_path / "val.npz"
    eval_sets.save(path, one, env.scenes)
    back = eval_sets.load_eval_set(path, env.scenes)
    jax.tree.map(np.testing.assert_array_equal, one, jax.device_get(back))
    saved = eval_sets.load_eval_set(eval_sets.path_for("val"), env.scenes)
    assert saved.scene.shape[0] == 250 * len(env.scenes.names)
    counts = np.bincount(np.asarray(saved.scene), minlength=len(env.scenes.names))
    assert (counts == 250).all()
    sub = jax.tree.map(lambda x: x[:N], saved)
    a, b = fns["reset_to"](sub), fns["reset_to"](sub)
    jax.tree.map(np.testing.assert_array_equal, jax.device_get(a), jax.device_get(b))


def test_single_env_step_vmapped_equals_batch_step(env, fns, random_run):
    """``jax.vmap(env.step)`` (the single-env API) gives batch_step's results, through an
    auto-reset too (the last step before the synchronised truncation at t = 100)."""
    vstep = jax.jit(jax.vmap(env.step))
    for k in (3, 99):
        state, obs, action = random_run[k][:3]
        key = jax.random.split(jax.random.PRNGKey(8), 200)[k]
        single = jax.device_get(vstep(jax.random.split(key, N), state, action))
        batch = jax.device_get(fns["step"](key, state, action))
        jax.tree_util.tree_map_with_path(
            lambda path, a, b: np.testing.assert_allclose(a, b, atol=_tolerance(path)),
            single, batch)


def _tolerance(path) -> float:
    """Batched images are cast with strip culling: equal up to the caster's packed-key
    precision of t (shading and depth), everything else to float rounding."""
    names = {getattr(p, "key", None) for p in path}
    return 1e-3 if "rgb" in names else 1e-4 if "depth" in names else 1e-5


def test_geom_poser_matches_mjx_kinematics(env, random_run):
    """The env's geom poses (``GeomPoser``: a table per scene, the agent and the human moved)
    equal ``mjx.kinematics`` of the same state, over the random run's states in scenes of
    all four room types, at arbitrary (not only 15°) agent and human headings."""
    states = jax.tree.map(lambda *x: np.concatenate(x), *[random_run[k][0] for k in range(0, 200, 8)])
    count = len(states.xy)
    agent_yaw = jax.random.uniform(jax.random.PRNGKey(3), (count,), minval=-np.pi, maxval=np.pi)
    human_xy = jax.random.uniform(jax.random.PRNGKey(4), (count, 2), minval=-1.0, maxval=8.0)
    human_yaw = jax.random.uniform(jax.random.PRNGKey(5), (count,), minval=-np.pi, maxval=np.pi)
    scene = states.episode.scene

    def reference(s, xy, yaw, hxy, hyaw):
        m = env.scene_model(s)
        qpos = env.data0.qpos.at[jnp.array(env.layout.qpos)].set(jnp.concatenate([xy, yaw[None]]))
        d = human.place(env.data0.replace(qpos=qpos), env.mocap, hxy, hyaw)
        d = mjx.kinematics(m, d)
        return d.geom_xpos, d.geom_xmat.reshape(-1, 9)

    args = (scene, states.xy, agent_yaw, human_xy, human_yaw)
    want_pos, want_mat = jax.jit(jax.vmap(reference))(*args)
    got_pos, got_mat = jax.jit(jax.vmap(env.poser.pose))(*args)
    assert len(set(env.scenes.room_type[np.asarray(scene)].tolist())) == len(ROOM_TYPES)
    moving = np.concatenate([env.poser.agent_geoms, env.poser.human_geoms])
    assert len(env.poser.agent_geoms) == 1 and len(env.poser.human_geoms) >= 10
    assert np.abs(np.asarray(want_pos)[:, moving] - np.asarray(env.poser.xpos)[scene][:, moving]).max() > 0.5
    np.testing.assert_allclose(got_pos, want_pos, atol=2e-5)
    np.testing.assert_allclose(got_mat, want_mat, atol=2e-6)


def test_geom_poser_refuses_a_model_with_other_motion(env):
    """A model whose agent turns about another axis than z cannot be posed by planar motions."""
    bent = env.mj_model.__copy__()
    hinge = int(np.nonzero(bent.jnt_qposadr == env.layout.qpos[2])[0][0])
    bent.jnt_axis[hinge] = (1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="hinge z"):
        GeomPoser(bent, env.scenes.geom_fields, env.layout, env.mocap)
