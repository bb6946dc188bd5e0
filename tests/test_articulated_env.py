"""The env with the articulated human (EnvConfig.human = "articulated") and the methods that
are only seen (referencing-visual, intervention-visual): it resets and steps; the human
performs frame t mod 100 of the gesture its method shows, its joints where skeleton FK puts
them; its pixels move with a pointing gesture and stand still at rest; flipped episodes
mirror; a visual method's observation holds no gesture value; the flags that choose the
human are recorded, checked and fixed on resume."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax import evaluate
from gesjax.errors import UserError
from gesjax.experiment import (TrainConfig, config_from_dict, parse_train_args, resolve_defaults,
                               run_config_record, validate)
from gesjax.gestures import NUM_FRAMES, mirror
from gesjax.gestures import skeleton as S
from gesjax.gestures.calibration import persona_rest_pose
from gesjax.runs.prepare import ResumeError, resumed_config
from gesjax.sim import EnvConfig, GesThorEnv, human_body, methods, physics
from gesjax.sim.env import load_env_scenes
from gesjax.sim.eval_sets import scene_fingerprints
from gesjax.sim.renderer import CulledRenderer, KernelRenderer, Renderer

TOLERANCE_M = 1e-3
SCENE = ("kitchen_01",)
CARRIED = ("baseline", "referencing", "intervention", "referencing-visual", "intervention-visual")
FACING_DISTANCE = 2.0     # metres: where the camera stands in front of the human


@pytest.fixture(scope="module")
def env():
    return GesThorEnv(EnvConfig(method="referencing", batch_methods=CARRIED, resolution=32,
                                scene_names=SCENE, human="articulated", segmentation=True,
                                flip=True, num_envs=3))


@pytest.fixture(scope="module")
def observe(env):
    return jax.jit(env.observe)


@pytest.fixture(scope="module")
def episode(env):
    return env.sample_episode(jax.random.PRNGKey(0))


def facing_human(env, episode, method, t, flipped=False, distance=FACING_DISTANCE):
    """The state of ``episode`` under ``method`` at step ``t`` with the camera ``distance``
    in front of the human, turned towards it (to the nearest 15°)."""
    yaw = episode.human_yaw
    xy = episode.human_xy + distance * jnp.stack([jnp.cos(yaw), jnp.sin(yaw)])
    bearing = jnp.arctan2(episode.human_xy[1] - xy[1], episode.human_xy[0] - xy[0])
    heading = jnp.round(bearing / np.deg2rad(physics.ROTATION_DEGREES)).astype(jnp.int32)
    return env.start_state(episode, method, flipped)._replace(
        xy=xy.astype(jnp.float32), heading=heading % physics.NUM_HEADINGS, t=jnp.int32(t))


def human_pixels(env, obs) -> np.ndarray:
    """bool[R, R]: the pixels that show the articulated human."""
    return np.isin(np.asarray(obs["segmentation"]), env.poser.human_geoms)


def stroke_step(env, episode) -> int:
    """The step whose frame of the episode's pointing gesture is farthest from its first."""
    spec = env._performed_spec(env.start_state(episode, "referencing"))
    clip = np.asarray(env.performed.episode_gestures(spec)[0])
    return int(np.abs(clip - clip[:1]).sum(axis=-1).argmax())


@pytest.mark.slow  # compiles a whole batched reset and step
def test_an_articulated_env_resets_and_steps_in_a_batch(env):
    """Batched reset and three steps; the rigid figure is never cast, the articulated
    human's geoms are in the model beside it, and the committed scene files are unchanged
    (the suite's guard on scenes_mjcf/)."""
    assert human_body.carries_articulated_human(env.mj_model)
    assert env.mj_model.ngeom == 205 + human_body.human_model().ngeom
    cast = np.concatenate([np.asarray(g) for g in env.caster.groups.values()])
    assert not np.isin(env.poser.rigid_geoms, cast).any()
    assert np.isin(env.poser.human_geoms, cast).all()
    reset, step = jax.jit(env.batch_reset), jax.jit(env.batch_step)
    obs, state = reset(jax.random.PRNGKey(1))
    for k in range(3):
        obs, state, reward, *_ = step(jax.random.PRNGKey(2 + k), state, jnp.array([0, 1, 2]))
    assert obs["rgb"].shape == (3, 32, 32, 3) and obs["depth"].shape == (3, 32, 32, 1)
    assert np.isfinite(np.asarray(obs["rgb"])).all() and np.isfinite(np.asarray(reward)).all()
    np.testing.assert_array_equal(np.asarray(state.t), [3, 3, 3])


def test_given_scenes_must_carry_the_configs_human():
    rigid = load_env_scenes(EnvConfig(scene_names=SCENE))
    with pytest.raises(ValueError, match="scenes given lack the articulated human"):
        GesThorEnv(EnvConfig(scene_names=SCENE, human="articulated"), scenes=rigid)
    articulated = load_env_scenes(EnvConfig(scene_names=SCENE, human="articulated"))
    with pytest.raises(ValueError, match="scenes given carry the articulated human"):
        GesThorEnv(EnvConfig(scene_names=SCENE), scenes=articulated)
    # The saved evaluation episodes replay on either: a scene's fingerprint leaves the
    # human's geoms out.
    np.testing.assert_array_equal(scene_fingerprints(rigid), scene_fingerprints(articulated))
    assert len(human_body.attached_geoms(articulated.mj_model)) == 26
    assert len(human_body.attached_geoms(rigid.mj_model)) == 0


def test_the_human_performs_frame_t_mod_100_of_the_gesture_observed(env, episode):
    """Under referencing the human holds the observed gesture's frame t mod 100 (looping);
    under baseline the persona's rest pose."""
    muscles = jax.jit(env.human_muscles)
    start = env.start_state(episode, "referencing")
    observed = np.asarray(env.gesture(env.compact_obs(start)["gesture_spec"]))
    for t in (0, 37, 99, 100, 163):
        np.testing.assert_array_equal(muscles(start._replace(t=jnp.int32(t))), observed[t % NUM_FRAMES])
    rest = np.asarray(persona_rest_pose(env.personas.rest_offset[episode.persona]))
    np.testing.assert_array_equal(muscles(env.start_state(episode, "baseline")._replace(t=jnp.int32(45))), rest)


def test_the_posed_human_of_the_env_stands_where_skeleton_fk_puts_it(env, episode):
    """Every frame of the episode's pointing gesture, posed where the episode's human stands:
    plain MuJoCo's kinematics of the env's model at the poser's qpos puts every joint site
    within 1 mm of skeleton FK (placed at the human's spot and heading), and the env's posed
    geoms where MuJoCo puts them."""
    start = env.start_state(episode, "referencing")
    states = jax.vmap(lambda t: start._replace(t=t))(jnp.arange(NUM_FRAMES, dtype=jnp.int32))
    poses = np.asarray(jax.jit(jax.vmap(env.human_muscles))(states))
    human = env.poser.human
    xy, yaw = episode.human_xy, episode.human_yaw
    qpos = np.asarray(jax.jit(jax.vmap(lambda p: human.qpos(p, xy, yaw)))(poses))
    xpos, _ = jax.jit(jax.vmap(env._geom_poses))(states)
    reference = jax.jit(jax.vmap(S.forward_kinematics))(poses)
    c, s = float(np.cos(yaw)), float(np.sin(yaw))
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shift = np.array([float(xy[0]), float(xy[1]), 0.0])
    model, data = env.mj_model, mujoco.MjData(env.mj_model)
    worst, worst_geom = 0.0, 0.0
    for k in range(NUM_FRAMES):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        for name, ids in human.sites.items():
            want = np.asarray(getattr(reference, name))[k] @ turn.T + shift
            worst = max(worst, float(np.linalg.norm(data.site_xpos[ids] - want, axis=-1).max()))
        ids = env.poser.human_geoms
        worst_geom = max(worst_geom, float(np.abs(np.asarray(xpos)[k, ids] - data.geom_xpos[ids]).max()))
    assert worst < TOLERANCE_M, f"env human joint off by {worst * 1e3:.4f} mm"
    assert worst_geom < 1e-5, f"env human geom off by {worst_geom * 1e3:.4f} mm"


def test_the_humans_pixels_move_with_a_pointing_gesture_and_stand_still_at_rest(env, observe, episode):
    """Seen from 2 m in front: between the gesture's first frame and its stroke only pixels of
    the human change, and some do; the baseline's human (rest pose) shows the same image at
    both steps."""
    stroke = stroke_step(env, episode)
    assert stroke > 10
    first, peak = (observe(facing_human(env, episode, "referencing", t)) for t in (0, stroke))
    seen = human_pixels(env, first) | human_pixels(env, peak)
    assert human_pixels(env, first).sum() >= 20
    changed = np.abs(np.asarray(first["rgb"]) - np.asarray(peak["rgb"])).max(axis=-1) > 0
    assert changed.sum() >= 10 and not (changed & ~seen).any()
    still = [observe(facing_human(env, episode, "baseline", t)) for t in (0, stroke)]
    assert human_pixels(env, still[0]).sum() >= 20
    for key in ("rgb", "depth", "segmentation"):
        np.testing.assert_array_equal(still[0][key], still[1][key])


def test_a_flipped_episode_mirrors_the_images_of_the_human_performing_unmirrored(env, observe, episode):
    """The world is never mirrored: a flipped episode's human holds the same pose, its images
    are the unflipped ones with the columns reversed and its gesture the mirrored one; and the
    mirror image of the posed body is the body posed by the mirrored gesture (so the flipped
    view shows what its gesture observation says), to 1 mm on every joint of every frame."""
    stroke = stroke_step(env, episode)
    plain, flipped = (facing_human(env, episode, "referencing", stroke, f) for f in (False, True))
    np.testing.assert_array_equal(env.human_muscles(plain), env.human_muscles(flipped))
    a, b = observe(plain), observe(flipped)
    assert human_pixels(env, a).sum() >= 20
    for key in ("rgb", "depth", "segmentation"):
        np.testing.assert_array_equal(np.asarray(b[key]), np.flip(np.asarray(a[key]), axis=1))
    np.testing.assert_allclose(b["human_pose"], np.asarray(a["human_pose"]) * [1, -1, 1, -1])
    np.testing.assert_array_equal(env.gesture(b["gesture_spec"]), mirror(env.gesture(a["gesture_spec"])))
    clip = np.asarray(env.gesture(a["gesture_spec"]))
    skeleton = jax.jit(lambda p: env.poser.human.pose_frames(p, table=True))
    straight, mirrored = skeleton(clip), skeleton(np.asarray(mirror(clip)))
    reflect = np.array([1.0, -1.0, 1.0])
    worst = 0.0
    for name in human_body.REQUIRED_JOINTS:
        got, want = np.asarray(getattr(mirrored, name)), np.asarray(getattr(straight, name)) * reflect
        if name in human_body.PAIRED_JOINTS:
            want = want[:, ::-1]
        worst = max(worst, float(np.linalg.norm(got - want, axis=-1).max()))
    assert worst < TOLERANCE_M, f"mirrored body off by {worst * 1e3:.4f} mm"


def _views_of_the_gesturing_human(env, episode):
    """The camera views of 2 states facing the human mid-gesture (referencing, at two steps)."""
    stroke = stroke_step(env, episode)
    states = [facing_human(env, episode, "referencing", t) for t in (stroke // 2, stroke)]
    return jax.vmap(env.view)(jax.tree.map(lambda *x: jnp.stack(x), *states))


def _same_images(got: dict, want: dict):
    np.testing.assert_array_equal(got["segmentation"], want["segmentation"])
    for key in ("rgb", "depth"):
        np.testing.assert_allclose(got[key], want[key], atol=1e-3)


@pytest.mark.slow  # compiles the strip culler beside the XLA caster
def test_the_strip_culler_renders_the_articulated_human_as_the_xla_caster(env, episode):
    views = _views_of_the_gesturing_human(env, episode)
    plain = jax.jit(Renderer(env.caster, 32, True).batch)(views)
    assert np.isin(np.asarray(plain["segmentation"]), env.poser.human_geoms).sum() >= 40
    _same_images(jax.jit(CulledRenderer(env.caster, 32, True, env.plan, 0.3).batch)(views), plain)


@pytest.mark.slow  # the Pallas kernel runs interpreted on the CPU
def test_the_pallas_kernel_renders_the_articulated_human_as_the_xla_caster(env, episode):
    views = _views_of_the_gesturing_human(env, episode)
    plain = jax.jit(Renderer(env.caster, 32, True).batch)(views)
    _same_images(jax.jit(KernelRenderer(env.caster, 32, True).batch)(views), plain)


def _zeroed(spec: dict) -> dict:
    """A gesture spec with every gesture field zero (the flip flag kept)."""
    return {k: v if k == "mirrored" else jnp.zeros_like(v) for k, v in spec.items()}


def test_a_visual_method_observes_the_human_but_no_gesture_value(env, observe, episode):
    """referencing-visual: its observation is referencing's with the gesture spec zeroed,
    images and all (the human performs the same gesture); against the baseline's (the human
    at rest, nothing shown) only the human's pixels differ, and some do. Its gesture input is
    zeros, and another gesture for the same episode changes its images only."""
    stroke = stroke_step(env, episode)
    visual = observe(facing_human(env, episode, "referencing-visual", stroke))
    shown = observe(facing_human(env, episode, "referencing", stroke))
    base = observe(facing_human(env, episode, "baseline", stroke))
    assert int(shown["gesture_spec"]["kind"]) == methods.POINTING
    for k, v in visual["gesture_spec"].items():
        if k != "mirrored":
            assert not np.asarray(v).any(), k
    zeroed = {**shown, "gesture_spec": _zeroed(shown["gesture_spec"])}
    jax.tree.map(np.testing.assert_array_equal, visual, zeroed)
    assert not np.asarray(env.expand_obs(jax.tree.map(lambda x: x[None], visual))["gesture"]).any()
    for key in ("target", "human_pose", "collision"):
        np.testing.assert_array_equal(visual[key], base[key])
    seen = human_pixels(env, visual) | human_pixels(env, base)
    differ = np.abs(np.asarray(visual["rgb"]) - np.asarray(base["rgb"])).max(axis=-1) > 0
    assert differ.sum() >= 10 and not (differ & ~seen).any()
    other = episode._replace(gesture_key=jax.random.PRNGKey(99).astype(episode.gesture_key.dtype))
    again = observe(facing_human(env, other, "referencing-visual", stroke))
    for key in ("gesture_spec", "target", "human_pose", "collision"):
        jax.tree.map(np.testing.assert_array_equal, again[key], visual[key])


def test_intervention_visual_performs_the_rejective_gesture_only_while_heading_away(env, observe, episode):
    """intervention-visual: heading away from the target the human performs intervention's
    rejective gesture while the observation stays intervention's with the spec zeroed;
    facing it, the human stands at rest."""
    rest = np.asarray(persona_rest_pose(env.personas.rest_offset[episode.persona]))
    kinds = set()
    for heading in range(0, physics.NUM_HEADINGS, 3):
        at = lambda m: env.start_state(episode, m)._replace(heading=jnp.int32(heading), t=jnp.int32(50))  # noqa: E731
        visual, shown = observe(at("intervention-visual")), observe(at("intervention"))
        jax.tree.map(np.testing.assert_array_equal, visual,
                     {**shown, "gesture_spec": _zeroed(shown["gesture_spec"])})
        kind = int(shown["gesture_spec"]["kind"])
        kinds.add(kind)
        pose = np.asarray(env.human_muscles(at("intervention-visual")))
        if kind == methods.REJECTIVE:
            np.testing.assert_array_equal(pose, np.asarray(env.gesture(shown["gesture_spec"]))[50])
            assert np.abs(pose - rest).max() > 0.05
        else:
            np.testing.assert_array_equal(pose, rest)
    assert kinds == {methods.NO_GESTURE, methods.REJECTIVE}


def test_visual_methods_are_registered_beside_the_papers_and_need_the_articulated_human():
    assert tuple(methods.PAPER_METHODS) == ("baseline", "referencing", "intervention",
                                            "referencing+intervention")
    assert tuple(methods.METHODS)[4:6] == ("referencing-visual", "intervention-visual")
    ids = [methods.method_id(m) for m in ("referencing-visual", "intervention-visual")]
    assert methods.kinds_shown(ids) == (methods.POINTING, methods.REJECTIVE)
    assert methods.kinds_observed(ids) == () and methods.kinds_observed([1] + ids) == (methods.POINTING,)
    with pytest.raises(ValueError, match="method 'referencing-visual' shows its gesture only "
                                         "through the articulated human; set human='articulated'"):
        EnvConfig(method="referencing-visual")
    with pytest.raises(ValueError, match="method 'intervention-visual'"):
        EnvConfig(method="baseline", batch_methods=("baseline", "intervention-visual"))
    with pytest.raises(ValueError, match="EnvConfig.human: unknown human 'puppet'"):
        EnvConfig(human="puppet")


def test_the_human_flag_is_checked_recorded_and_fixed_on_resume(tmp_path):
    parse = lambda *argv: resolve_defaults(parse_train_args(list(argv)))  # noqa: E731
    with pytest.raises(UserError, match="^method referencing-visual shows its gesture only through "
                                        "the articulated human: add --human articulated"):
        validate(parse("--method", "referencing-visual"))
    with pytest.raises(UserError, match="method intervention-visual"):
        validate(parse("--methods", "baseline,intervention-visual"))
    with pytest.raises(UserError, match="--human: unknown value 'puppet'"):
        validate(parse("--human", "puppet"))
    seen = parse("--method", "referencing-visual", "--human", "articulated")
    validate(seen)
    assert run_config_record(seen)["human"] == "articulated"
    assert "human" not in run_config_record(parse())
    older = {k: v for k, v in dataclasses.asdict(parse()).items() if k != "human"}
    assert config_from_dict(json.loads(json.dumps(older))).human == "rigid"
    assert config_from_dict(dataclasses.asdict(seen)).human == "articulated"
    with pytest.raises(ResumeError, match=r"cannot change --human 'rigid' \(the run has 'articulated'\)"):
        resumed_config(seen, {"human": "rigid"}, tmp_path)
    cfg, changes = resumed_config(seen, {"human": "articulated", "total_steps": 10**6}, tmp_path)
    assert cfg.human == "articulated" and changes == {"total_steps": (seen.total_steps, 10**6)}
    loaded = ([seen, dataclasses.replace(seen, method="referencing")], None, [None, None])
    with pytest.raises(UserError, match="method referencing-visual shows its gesture only"):
        evaluate.with_human(loaded, "rigid")
    assert [c.human for c in evaluate.with_human(loaded, "articulated")[0]] == ["articulated"] * 2
    assert evaluate.with_human(loaded, None) is loaded


@pytest.mark.slow
def test_a_visual_method_trains_and_evaluates_with_the_articulated_human(tmp_path):
    """gesjax.train --method referencing-visual --human articulated: the run records its
    human, its checkpoint's record names it, and gesjax.evaluate evaluates it seeing it."""
    from gesjax import train
    run = tmp_path / "run"
    tiny = ["--room-type", "kitchen", "--method", "referencing-visual", "--human", "articulated",
            "--total-steps", "128", "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
            "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32", "--image-encoder", "rgbd",
            "--eval-episodes-per-scene", "0", "--checkpoint-every", "1", "--run-dir", str(run)]
    assert train.main(tiny) == 0
    stored = json.loads((run / "config.json").read_text())
    assert (stored["method"], stored["human"]) == ("referencing-visual", "articulated")
    out = tmp_path / "eval"
    assert evaluate.main(["--run-dir", str(run), "--out", str(out), "--split", "val",
                          "--episodes-per-scene", "1", "--batch-size", "5"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert (results["method"], results["human"]) == ("referencing-visual", "articulated")
    assert results["splits"]["val"]["episodes"] == 5


def _mujoco_walk(mj_model, xy, heading, actions, substeps):
    """(agent xy after each action [A, 2], the qpos of every joint but the agent's after each
    action [A, n]): ``physics.act``'s drive (the agent's joint velocity set each substep, one
    settling step) in MuJoCo's own physics on the CPU."""
    layout = physics.agent_layout(mj_model)
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    dof, qpos = list(layout.dof), list(layout.qpos)
    others = np.setdiff1d(np.arange(mj_model.nq), qpos)
    dt = mj_model.opt.timestep
    path, rest = [], []
    for action in actions:
        heading = int(np.asarray(physics.turn(heading, action)))
        yaw = float(np.asarray(physics.heading_angle(heading)))
        data.qpos[qpos] = [*data.qpos[qpos[:2]], yaw] if path else [*xy, yaw]
        data.qvel[:] = 0.0
        speed = physics.MOVE_DISTANCE / (substeps * dt) if action == physics.MOVE_AHEAD else 0.0
        for k in range(substeps + 1):
            cmd = [speed * np.cos(yaw), speed * np.sin(yaw), 0.0] if k < substeps else [0.0] * 3
            data.ctrl[list(layout.actuator)] = cmd
            data.qvel[dof] = cmd
            mujoco.mj_step(mj_model, data)
        path.append(data.qpos[qpos[:2]].copy())
        rest.append(data.qpos[others].copy())
    return np.array(path), np.array(rest)


def test_the_articulated_human_leaves_the_agents_physics_as_it_was():
    """MJX physics moves the agent as with the rigid human: the agent's contact candidates
    (``sim.mjx_contacts``, the pairs each MJX step checks) are the same geoms, and in MuJoCo's
    own physics of the env's models (what an MJX step computes) ten moves, turns among them,
    end where the rigid model's do while the human's joints stay at rest (gravity-compensated,
    colliding with nothing)."""
    models, paths = {}, {}
    for who in human_body.HUMANS:
        env = GesThorEnv(EnvConfig(resolution=32, scene_names=SCENE, physics="mjx", human=who))
        models[who] = env.mj_model
        start = env.start_sampled(jax.random.PRNGKey(3))
        paths[who] = _mujoco_walk(env.mj_model, np.asarray(start.xy, np.float64), int(start.heading),
                                  (0, 0, 1, 0, 0, 0, 2, 0, 0, 0), env.cfg.physics_substeps)
    names = {who: [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g))
                   for g in physics.agent_layout(m).contacts.geom] for who, m in models.items()}
    assert names["articulated"] == names["rigid"] and len(names["rigid"]) > 10
    rigid, articulated = paths["rigid"][0], paths["articulated"][0]
    assert np.abs(rigid[-1] - rigid[0]).max() > 0.5
    np.testing.assert_allclose(articulated, rigid, atol=1e-9)
    at_rest = paths["articulated"][1]
    assert at_rest.shape[1] >= 50 and paths["rigid"][1].shape[1] == 0
    np.testing.assert_allclose(at_rest, np.broadcast_to(models["articulated"].qpos0[
        np.setdiff1d(np.arange(models["articulated"].nq), list(physics.agent_layout(models["articulated"]).qpos))],
        at_rest.shape), atol=1e-9)
