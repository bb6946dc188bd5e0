"""Left-right flipping for the learner (``EnvConfig.flip``, ``gesjax.sim.flip``): a mirrored
gesture points the mirrored way, a flipped episode replayed with swapped turns is the same
episode seen in a mirror, an env that does not flip is unchanged, and flipping draws half of
the episodes."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.experiment import TrainConfig, config_from_dict, env_config, resolve_defaults, run_config_record
from gesjax.gestures import load_personas, mirror, persona_at, reference, without_pointing_error
from gesjax.gestures import skeleton as S
from gesjax.sim import EnvConfig, GesThorEnv, episodes, physics
from gesjax.sim.camera import pixel_offsets

RES = 32
SCENES = ("bedroom_21", "bathroom_26")
METHOD = "referencing+intervention"      # both gesture kinds


@pytest.fixture(scope="module")
def envs():
    """(plain, flipping) envs on the same two scenes."""
    plain = GesThorEnv(EnvConfig(scene_names=SCENES, split="val", method=METHOD, resolution=RES,
                                 num_envs=2))
    flipping = GesThorEnv(dataclasses.replace(plain.cfg, flip=True), scenes=plain.scenes,
                          personas=plain.personas)
    return plain, flipping


# ------------------------------------------------------------------------------- gestures


def _bearing_deg(v):
    return np.degrees(np.arctan2(v[..., 1], v[..., 0]))


@pytest.mark.parametrize("handed", [0, 1])
def test_mirrored_pointing_gesture_points_at_minus_theta(handed):
    """A pointing gesture at bearing theta, mirrored, is read by the skeleton's own direction
    check (``pointing_direction``: shoulder -> fingertip) as pointing at -theta with the other
    arm. The skeleton is mirror-symmetric, so at every frame the mirrored gesture's direction is
    the reflection of the original's (to float32 rounding). At the stroke (the frame where the
    arm points closest to its target) the mirror points at the target at -theta, seen from its
    shoulder, within 3 deg: error-free personas point 1.1 deg off at the median
    (tests/test_gestures_synthesis.py); sway, jitter and the 3-decimal muscle values leave
    0.1 to 1.7 deg here."""
    table = load_personas("all")
    right_handed = np.nonzero(np.asarray(table.handedness) > 0)[0]
    left_handed = np.nonzero(np.asarray(table.handedness) < 0)[0]
    pid = int((right_handed if handed == 0 else left_handed)[0])
    persona = without_pointing_error(persona_at(table, pid))
    thetas = np.array([-75.0, -40.0, -15.0, 15.0, 40.0, 75.0])
    rad = np.radians(thetas)
    targets = np.stack([3.0 * np.cos(rad), 3.0 * np.sin(rad), np.full_like(rad, 1.2)], 1)
    keys = jax.random.split(jax.random.key(11), len(thetas))
    gestures = jax.jit(jax.vmap(lambda k, t: reference(k, persona, t)))(keys, jnp.asarray(targets))
    gestures = np.asarray(gestures)
    directions = jax.jit(jax.vmap(jax.vmap(lambda p: jnp.stack([S.pointing_direction(p, 0),
                                                               S.pointing_direction(p, 1)]))))
    shoulders = np.asarray(jax.jit(jax.vmap(jax.vmap(lambda p: S.forward_kinematics(p).shoulder)))(gestures))
    d, d_mirror = np.asarray(directions(gestures)), np.asarray(directions(mirror(gestures)))
    sides_used = set()
    for n, theta in enumerate(thetas):
        moved = [np.abs(gestures[n, :, b:b + 9] - gestures[n, 0, b:b + 9]).sum(1).max()
                 for b in (37, 46)]
        side = int(np.argmax(moved))
        sides_used.add(side)
        # Every frame: the mirrored gesture's other arm is the reflection of this one.
        np.testing.assert_allclose(d_mirror[n, :, 1 - side], d[n, :, side] * [1, -1, 1], atol=2e-5)
        want = targets[n] - shoulders[n, :, side]
        want /= np.linalg.norm(want, axis=1, keepdims=True)
        frame = int(np.argmax(np.sum(d[n, :, side] * want, 1)))
        want = want[frame]
        mirrored_want = want * [1, -1, 1]              # the target at -theta, from the mirrored shoulder
        assert np.sign(_bearing_deg(mirrored_want)) == -np.sign(theta)
        error = np.degrees(np.arccos(np.clip(d_mirror[n, frame, 1 - side] @ mirrored_want, -1, 1)))
        assert error < 3.0, (theta, error)
        assert abs(_bearing_deg(d_mirror[n, frame, 1 - side]) - _bearing_deg(mirrored_want)) < 3.0
    assert sides_used == {0, 1}          # targets on both sides: each arm points, and is mirrored


# ------------------------------------------------------------------------------- the env

#: An episode that a greedy geodesic walker ends with a successful Stop (bedroom_21).
REPLAY_EPISODE_KEY = 3
SWAP = np.array([0, 2, 1, 3])            # the learner's action -> the mirrored learner's


def _greedy(env):
    """A jitted walker: outside the success cells, turn toward (or move along) the heading whose
    MoveAhead lowers the geodesic distance most; inside, Stop, and turn left after a failed Stop."""
    headings = jnp.arange(physics.NUM_HEADINGS)

    @jax.jit
    def act(state, last_action):
        ep = state.episode
        geodesic = lambda xy: episodes.geodesic_at(env.tables, ep.scene, ep.instance, xy)  # noqa: E731
        ahead = lambda h: geodesic(env.move(state._replace(heading=h), physics.MOVE_AHEAD).xy)  # noqa: E731
        g = jax.vmap(ahead)(headings) - 1e-3 * (headings == state.heading)
        diff = (jnp.argmin(g) - state.heading) % physics.NUM_HEADINGS
        turn = jnp.where(diff <= physics.NUM_HEADINGS // 2, physics.ROTATE_LEFT, physics.ROTATE_RIGHT)
        walk = jnp.where(diff == 0, physics.MOVE_AHEAD, turn)
        arrived = jnp.where(last_action == physics.STOP, physics.ROTATE_LEFT, physics.STOP)
        return jnp.where(geodesic(state.xy) <= 0, arrived, walk)
    return act


@pytest.mark.slow
def test_mirrored_episode_replayed_with_mirrored_actions_is_the_same_episode(envs):
    """One episode played twice by the flipping env, unflipped and flipped, the flipped one
    with RotateLeft and RotateRight swapped: the world goes through the same poses, rewards,
    success and path, and at every step the flipped learner sees the unflipped one's images
    with their columns reversed (the exact mirror: the pixel centres are symmetric about the
    optical axis), the human's pose mirrored and the gesture ``mirror``ed."""
    u, _ = pixel_offsets(RES)
    np.testing.assert_array_equal(u[::-1], -u)
    _, env = envs
    episode = env.sample_episode(jax.random.PRNGKey(REPLAY_EPISODE_KEY))
    pair = jax.tree.map(lambda x: jnp.stack([x, x]), episode)
    obs, state = jax.jit(jax.vmap(env.reset_to))(pair, None, jnp.array([False, True]))
    act, step = _greedy(env), jax.jit(jax.vmap(env.step))
    gestures = jax.jit(jax.vmap(env.episode_gestures))(obs["gesture_spec"])
    assert gestures.shape[1] == 2                    # pointing and rejective
    np.testing.assert_array_equal(gestures[1], mirror(np.asarray(gestures[0])))
    assert np.abs(np.asarray(gestures[1] - gestures[0])).max() > 0.5
    mirror_pose = np.array([1.0, -1.0, 1.0, -1.0], np.float32)
    actions = [-1]
    for t in range(env.cfg.max_steps):
        for k in ("rgb", "depth"):
            np.testing.assert_array_equal(obs[k][1], obs[k][0][:, ::-1])
        assert np.abs(np.asarray(obs["rgb"][1] - obs["rgb"][0])).max() > 0.1   # not symmetric
        np.testing.assert_array_equal(obs["human_pose"][1], obs["human_pose"][0] * mirror_pose)
        for k in ("kind", "visible", "persona", "key", "target", "gesture_id"):
            np.testing.assert_array_equal(obs["gesture_spec"][k][1], obs["gesture_spec"][k][0])
        np.testing.assert_array_equal(obs["gesture_spec"]["mirrored"], [False, True])
        a = int(act(jax.tree.map(lambda x: x[0], state), actions[-1]))
        actions.append(a)
        key = jax.random.PRNGKey(100 + t)
        obs, after, reward, terminated, truncated, info = step(jnp.stack([key, key]), state,
                                                               jnp.array([a, SWAP[a]]))
        for name, value in (("reward", reward), ("terminated", terminated),
                            ("truncated", truncated), ("success", info["success"])):
            assert value[0] == value[1], (t, name)
        if terminated[0] | truncated[0]:
            break
        np.testing.assert_array_equal(after.xy[1], after.xy[0])
        np.testing.assert_array_equal(after.heading[1], after.heading[0])
        state = after
    assert bool(terminated[0]) and bool(info["success"][0]) and len(actions) > 10
    assert {physics.ROTATE_LEFT, physics.ROTATE_RIGHT} & set(actions)   # the swap was exercised
    final = info["final_obs"]
    np.testing.assert_array_equal(final["rgb"][1], final["rgb"][0][:, ::-1])
    for name, value in info["episode"].items():
        np.testing.assert_array_equal(value[1], value[0], err_msg=name)
    assert float(info["episode"]["path_length"][0]) > 2.0 and float(info["episode"]["spl"][0]) > 0.5


#: What an env that does not flip observes: the keys it observed before flipping existed.
PLAIN_OBS_KEYS = {"rgb", "depth", "target", "gesture_spec", "human_pose", "collision"}
PLAIN_SPEC_KEYS = {"kind", "visible", "persona", "key", "target", "gesture_id"}


@pytest.mark.slow
def test_an_env_that_does_not_flip_is_unchanged(envs):
    """With ``flip`` off (the default, and every evaluation env) the states keep exactly their
    leaves (so checkpoints and saved states load as before), the observations their keys, and
    every value is what the env's parts give unmirrored: the caster's images, the human's pose
    in the agent frame, the synthesized gestures, RotateLeft turning left. The flipping env's
    unflipped episodes observe the same values."""
    from gesjax.gestures import intervention
    from gesjax.sim import human
    from gesjax.sim.render import render

    plain, flipping = envs
    obs, state = jax.jit(plain.batch_reset)(jax.random.PRNGKey(5))
    assert state.flipped is None
    assert len(jax.tree.leaves(state)) == 5 + len(episodes.Episode._fields) + 7
    assert set(obs) == PLAIN_OBS_KEYS and set(obs["gesture_spec"]) == PLAIN_SPEC_KEYS
    assert plain.cfg.flip is False and EnvConfig().flip is False
    def parts(one, spec):
        """The unmirrored parts of one state's observation, from the env's pieces."""
        geom, plan = plain.view(one)[:2]
        yaw = physics.heading_angle(one.heading)
        ep = one.episode
        persona = persona_at(plain.personas, spec["persona"])
        key = jnp.asarray(spec["key"], jnp.uint32)
        return (render(plain.caster, geom, one.xy[0], one.xy[1], yaw, RES, plan),
                human.pose_in_agent_frame(ep.human_xy, ep.human_yaw, one.xy, yaw),
                jnp.stack([reference(key, persona, spec["target"]),
                           intervention(key, persona, spec["gesture_id"])]),
                plain.episode_gestures(spec),
                plain.move(one, physics.ROTATE_LEFT).heading)

    images, pose, gestures, shown, turned = jax.jit(jax.vmap(parts))(state, obs["gesture_spec"])
    # Tolerances: one program against another fuses float32 arithmetic differently.
    for k in ("rgb", "depth"):
        np.testing.assert_allclose(obs[k], images[k], atol=1e-6)
    np.testing.assert_allclose(obs["human_pose"], pose, atol=1e-6)
    np.testing.assert_allclose(shown, gestures, atol=1e-6)
    np.testing.assert_array_equal(turned, (state.heading + 1) % physics.NUM_HEADINGS)
    # The flipping env, on the same episodes unflipped, observes the same.
    same, fstate = jax.jit(jax.vmap(flipping.reset_to))(state.episode)
    np.testing.assert_array_equal(fstate.flipped, [False, False])
    for k in PLAIN_OBS_KEYS - {"gesture_spec"}:
        np.testing.assert_array_equal(same[k], obs[k])
    spec = same["gesture_spec"]
    assert set(spec) == PLAIN_SPEC_KEYS | {"mirrored"}
    for k in PLAIN_SPEC_KEYS:
        np.testing.assert_array_equal(spec[k], obs["gesture_spec"][k])


@pytest.mark.slow
def test_about_half_of_the_episodes_flip(envs):
    """Fresh episodes (reset, batch_reset and auto-reset all start through ``start_sampled``)
    flip with probability 1/2, independently of the episode drawn: 4,000 draws land within
    3.5 standard deviations (0.028) of 1/2, in each scene too, and the episodes are the ones
    the plain env samples from the same keys."""
    plain, flipping = envs
    keys = jax.random.split(jax.random.PRNGKey(21), 4000)
    starts = jax.jit(jax.vmap(flipping.start_sampled))(keys)
    plain_starts = jax.jit(jax.vmap(plain.start_sampled))(keys)
    for a, b in zip(jax.tree.leaves(starts.episode), jax.tree.leaves(plain_starts.episode)):
        np.testing.assert_array_equal(a, b)
    flipped = np.asarray(starts.flipped)
    assert abs(flipped.mean() - 0.5) < 0.028, flipped.mean()
    scene = np.asarray(starts.episode.scene)
    for s in range(len(SCENES)):
        share = flipped[scene == s].mean()
        assert abs(share - 0.5) < 3.5 * 0.5 / np.sqrt((scene == s).sum()), (s, share)
    # reset and the batch: drawn the same way.
    obs, state = jax.jit(flipping.reset)(keys[0])
    assert bool(state.flipped) == bool(flipped[0])
    _, batch = jax.jit(flipping.batch_reset)(jax.random.PRNGKey(3))
    assert batch.flipped.shape == (2,) and batch.flipped.dtype == jnp.bool_


@pytest.mark.slow
def test_the_centring_mean_of_a_flipping_env_is_mirror_symmetric(envs):
    """Half of a flipping env's shown gestures are mirrored, so the mean it centres them by is
    the plain mean averaged with its mirror image."""
    plain, flipping = envs
    key = jax.random.PRNGKey(0)
    m, m_plain = np.asarray(flipping.mean_shown_gesture(key, 8)), np.asarray(plain.mean_shown_gesture(key, 8))
    np.testing.assert_allclose(m, 0.5 * (m_plain + mirror(m_plain)), atol=1e-6)
    np.testing.assert_allclose(mirror(m), m, atol=1e-6)
    assert np.abs(m_plain - mirror(m_plain)).max() > 0.05


# ------------------------------------------------------------------------------- training


def test_training_flips_by_default_and_evaluation_never():
    """``--flip`` is on by default for training, recorded in the run's config and checkpoint
    record; the env config of evaluation (``env_config`` without ``flip``) never flips; a
    config.json from before the flag existed loads as a run that did not flip."""
    cfg = resolve_defaults(TrainConfig())
    assert cfg.flip is True
    assert run_config_record(cfg)["flip"] is True
    assert env_config(cfg).flip is False and env_config(cfg, flip=cfg.flip).flip is True
    old = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "flip"}
    assert config_from_dict(old).flip is False
    assert "flip" not in run_config_record(config_from_dict(old))
