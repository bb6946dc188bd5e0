"""Success sets, geodesic fields and episode starts against the run-time success test: the
precomputed success cells agree with ``GesThorEnv.would_succeed`` over the agent's headings,
successful straight-line and greedy walks never travel much less than the shortest path that
SPL divides by, and episodes start far from success."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.scenes import CELL_SIZE, ROOM_TYPES, UNREACHABLE, load_scenes
from gesjax.scenes.starts import FAR_START_GEODESIC, MIN_START_GEODESIC, start_weights
from gesjax.sim import EnvConfig, GesThorEnv, eval_sets, physics, planar
from gesjax.sim.episodes import geodesic_at

SCENES = ("kitchen_21", "living_room_22", "bedroom_23", "bathroom_24")
AWAY = jnp.array([60.0, 60.0], jnp.float32)      # the human, out of every room
HEADINGS = jnp.arange(physics.NUM_HEADINGS)


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(scene_names=SCENES, split="val", method="baseline",
                                resolution=32, num_envs=1))


def _episode(env, scene, instance, start_xy=(0.0, 0.0), shortest=0.0):
    ep = env.sample_episode(jax.random.PRNGKey(0))
    return ep._replace(scene=jnp.int32(scene), instance=jnp.int32(instance),
                       human_xy=AWAY, start_xy=jnp.asarray(start_xy, jnp.float32),
                       shortest_path=jnp.float32(shortest))


def _succeeds_somehow(env, state):
    """Whether a Stop succeeds at ``state``'s position at some heading."""
    return jax.vmap(lambda h: env.would_succeed(state._replace(heading=h)))(HEADINGS).any()


@pytest.mark.slow
def test_success_cells_are_where_the_run_time_test_succeeds(env):
    rng = np.random.default_rng(0)
    scenes = env.scenes

    @jax.jit
    def check(scene, instance, xy):
        ep = _episode(env, scene, instance)
        base = env.start_state(ep)
        return jax.vmap(lambda p: _succeeds_somehow(env, base._replace(xy=p)))(xy)

    agree = total = positives = 0
    for s in range(len(SCENES)):
        cells = np.argwhere(scenes.navigable[s])
        for k in np.nonzero(scenes.target_valid[s])[0][:4]:
            mask = scenes.success_mask[s, k]
            inside = np.argwhere(mask & scenes.navigable[s])
            pick = np.concatenate([inside[rng.permutation(len(inside))[:48]],
                                   cells[rng.permutation(len(cells))[:48]]])
            xy = scenes.grid_origin[s] + pick[:, ::-1] * CELL_SIZE
            got = np.asarray(check(jnp.int32(s), jnp.int32(k), jnp.asarray(xy, jnp.float32)))
            want = mask[pick[:, 0], pick[:, 1]]
            agree += int((got == want).sum())
            total += len(pick)
            positives += int(want.sum())
    assert positives > 0.3 * total
    # the same test in float64 (build) and float32 (run time): only borderline cells may differ
    assert agree >= 0.995 * total, (agree, total)


def _walks(env, episodes, greedy: bool, max_steps: int):
    """(success, path length) of walks from each episode's start: straight at the heading
    nearest the target's bearing, or greedy down the geodesic field (a free turn to the best
    of the 24 headings before each MoveAhead); each stops where a Stop succeeds."""
    fp_all = env.footprints

    def one(ep):
        fp = planar.select(fp_all, ep.scene)
        disks = planar.human_disks(env.human_shape, ep.human_xy, ep.human_yaw)
        target = env.tables.target_pos[ep.scene, ep.instance, :2]
        bearing = jnp.arctan2(target[1] - ep.start_xy[1], target[0] - ep.start_xy[0])
        h0 = jnp.round(bearing / np.deg2rad(15.0)).astype(jnp.int32) % physics.NUM_HEADINGS
        state0 = env.start_state(ep)._replace(heading=h0)

        def step(carry, _):
            xy, heading, p, done, won = carry
            st = state0._replace(xy=xy, heading=heading)
            ok = _succeeds_somehow(env, st) if greedy else env.would_succeed(st)
            won = won | (~done & ok)
            done = done | ok
            if greedy:
                moves = jax.vmap(lambda h: planar.move(fp, disks, xy, h, physics.MOVE_AHEAD,
                                                       env.cfg.physics_substeps))(HEADINGS)
                score = jax.vmap(lambda q: geodesic_at(env.tables, ep.scene, ep.instance, q))(
                    moves.xy)
                best = jnp.argmin(score)
                new_xy, new_h, moved = moves.xy[best], HEADINGS[best], moves.displacement[best]
            else:
                mv = planar.move(fp, disks, xy, heading, physics.MOVE_AHEAD,
                                 env.cfg.physics_substeps)
                new_xy, new_h, moved = mv.xy, heading, mv.displacement
            stuck = moved < 0.01
            done = done | stuck
            keep = done
            return (jnp.where(keep, xy, new_xy), jnp.where(keep, heading, new_h),
                    jnp.where(keep, p, p + moved), done, won), None

        init = (ep.start_xy, h0, jnp.float32(0.0), jnp.bool_(False), jnp.bool_(False))
        (_, _, p, _, won), _ = jax.lax.scan(step, init, None, length=max_steps)
        return won, p

    return jax.jit(jax.vmap(one))(episodes)


@pytest.mark.slow
def test_successful_walks_are_never_much_shorter_than_the_shortest_path(env):
    eps = eval_sets.load_eval_set(eval_sets.path_for("val"), env.scenes)
    idx = np.concatenate([np.nonzero(np.asarray(eps.scene) == s)[0][:40]
                          for s in range(len(SCENES))])
    eps = jax.tree.map(lambda x: x[idx], eps._replace(human_xy=jnp.broadcast_to(
        AWAY, eps.human_xy.shape)))
    l = np.asarray(eps.shortest_path)
    short, wins = 0, 0
    for greedy, steps in ((False, 40), (True, 60)):
        won, p = (np.asarray(a) for a in _walks(env, eps, greedy, steps))
        short += int((won & (p < l - 0.05)).sum())
        wins += int(won.sum())
        if greedy:
            assert won.mean() > 0.6, won.mean()
    assert wins > 100
    assert short <= 0.01 * wins, (short, wins)


def test_episodes_start_far_from_success():
    for split in ("val", "test"):
        scenes = load_scenes(split, "all")
        eps = eval_sets.load_eval_set(eval_sets.path_for(split), scenes)
        l = np.asarray(eps.shortest_path)
        room = scenes.room_type[np.asarray(eps.scene)]
        assert l.min() >= MIN_START_GEODESIC and l.max() < UNREACHABLE
        for r, name in enumerate(ROOM_TYPES):
            far = (l[room == r] >= FAR_START_GEODESIC).mean()
            if name != "bathroom":
                assert far >= 0.8, (split, name, far)


def test_the_sampler_draws_starts_from_the_start_weights(env):
    tables = env.tables
    keys = jax.random.split(jax.random.PRNGKey(3), 4000)
    eps = jax.jit(jax.vmap(env.sample_episode))(keys)
    scene, inst = np.asarray(eps.scene), np.asarray(eps.instance)
    cell = np.round((np.asarray(eps.start_xy) - np.asarray(tables.grid_origin)[scene])
                    / CELL_SIZE).astype(int)
    w = np.asarray(tables.start_weight)[scene, inst, cell[:, 1], cell[:, 0]]
    assert (w > 0).all()
    l = np.asarray(eps.shortest_path)
    assert l.min() >= MIN_START_GEODESIC
    g = np.asarray(tables.geodesic)[scene, inst, cell[:, 1], cell[:, 0]]
    np.testing.assert_array_equal(l, g)
    # the far share of each scene's draws matches its weights' far share
    for s in range(len(SCENES)):
        sel = scene == s
        weights = start_weights(env.scenes.start_mask[s], env.scenes.geodesic[s],
                                env.scenes.success_mask[s])
        valid = np.nonzero(env.scenes.target_valid[s])[0]
        expect = np.mean([(weights[k] * (env.scenes.geodesic[s, k] >= FAR_START_GEODESIC)).sum()
                          for k in valid])
        got = (l[sel] >= FAR_START_GEODESIC).mean()
        assert abs(got - expect) < 4 * np.sqrt(expect * (1 - expect) / sel.sum()) + 0.01
