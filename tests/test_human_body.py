"""The articulated human (sim.human_body, sim.human_posing): it loads in plain MuJoCo, in MJX
and inside a committed scene; posed by real gesture frames, its joint sites sit where
skeleton.forward_kinematics puts the joints (MJX, plain MuJoCo and the table alike); the frame
shown at step t loops; a description, model or pose lacking a joint is refused by name."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gesjax import GESTURES_DIR, REPO_ROOT, SCENES_DIR
from gesjax.gestures import (NUM_FRAMES, NUM_INTERVENTIONS, intervention, load_bank,
                             load_personas, persona_at, reference)
from gesjax.gestures import skeleton as S
from gesjax.gestures.gesthor_io import read_motion_csv
from gesjax.scenes.loader import CASTABLE
from gesjax.sim import human_body as HB
from gesjax.sim import human_posing as HP

TOLERANCE_M = 1e-3
SAMPLE_CSV = REPO_ROOT.parent / "shared" / "data" / "gesthor_sample" / "2021-05-04_13-22-28_mocap.csv"
SCENE = SCENES_DIR / "kitchen_01.xml"
#: Targets in the human's frame: ahead, left, right, behind, high, low, near, far.
TARGETS = ((3.0, 0.0, 1.0), (1.0, 3.0, 0.5), (1.5, -2.5, 1.2), (-2.0, 1.0, 0.8),
           (2.0, 0.5, 2.4), (1.0, -0.5, 0.1), (0.8, 0.8, 0.9), (6.0, -1.0, 1.5))


@pytest.fixture(scope="module")
def model():
    return HB.human_model()


@pytest.fixture(scope="module")
def poser(model):
    return HP.HumanPoser(model)


def persona_count(personas) -> int:
    return int(jax.tree.leaves(personas)[0].shape[0])


def _recorded_clip() -> np.ndarray:
    """The real Ges-THOR recording: the raw CSV where the shared data is, else its bank."""
    if SAMPLE_CSV.exists():
        return read_motion_csv(SAMPLE_CSV)
    return load_bank(GESTURES_DIR / "gesthor_sample.npz").clips[0]


@pytest.fixture(scope="module")
def clips():
    """float32[19, 100, 95]: 8 referencing and 10 intervention gestures synthesised by varied
    personas, and the recorded clip."""
    personas = load_personas("all")
    n = len(TARGETS) + NUM_INTERVENTIONS
    pid = jnp.arange(n) * 5 % persona_count(personas)
    keys = jax.random.split(jax.random.key(7), n)
    refs = jax.jit(jax.vmap(lambda k, i, x: reference(k, persona_at(personas, i), x)))(
        keys[:len(TARGETS)], pid[:len(TARGETS)], jnp.asarray(TARGETS, jnp.float32))
    ints = jax.jit(jax.vmap(lambda k, i, g: intervention(k, persona_at(personas, i), g)))(
        keys[len(TARGETS):], pid[len(TARGETS):], jnp.arange(NUM_INTERVENTIONS))
    return np.concatenate([np.asarray(refs), np.asarray(ints), _recorded_clip()[None]])


@pytest.fixture(scope="module")
def random_poses():
    """float32[200, 95]: every muscle uniform in [-1, 1] (legs, shoulders and wrists included)."""
    return np.random.default_rng(3).uniform(-1.0, 1.0, (200, 95)).astype(np.float32)


@pytest.fixture(scope="module")
def fk():
    return jax.jit(jax.vmap(S.forward_kinematics))


def _strokes(clips) -> np.ndarray:
    """Per clip, its frame farthest from its first (the stroke) and the one 50 frames on."""
    stroke = np.abs(clips - clips[:, :1]).sum(axis=-1).argmax(axis=1)
    return np.concatenate([clips[np.arange(len(clips)), stroke],
                           clips[np.arange(len(clips)), (stroke + 50) % NUM_FRAMES]])


def _placed(points, xy, yaw):
    """Human-frame points [..., 3] turned by ``yaw`` about z and moved to ``xy``."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points) @ rot.T + np.array([xy[0], xy[1], 0.0])


def _joint_errors(skeleton, reference, xy=None, yaw=None) -> dict[str, float]:
    """Max distance per joint (metres) between a posed Skeleton and skeleton FK's (placed at
    ``xy``/``yaw`` per frame when given); gaze and chest_rotation as max abs differences."""
    out = {}
    for name in HB.REQUIRED_JOINTS:
        ref = np.asarray(getattr(reference, name))
        if xy is not None:
            ref = np.stack([_placed(r, p, a) for r, p, a in zip(ref, xy, yaw)])
        out[name] = float(np.linalg.norm(np.asarray(getattr(skeleton, name)) - ref, axis=-1).max())
    return out


def test_the_body_loads_in_mujoco_and_mjx_and_stands_in_a_t_pose(model, poser):
    assert (model.nbody, model.njnt, model.nq, model.ngeom, model.nsite) == (24, 52, 58, 26, 25)
    assert set(int(t) for t in model.geom_type) <= set(CASTABLE)
    assert not model.geom_contype.any() and not model.geom_conaffinity.any()
    assert poser.mjx[0].nq == model.nq          # loads in MJX
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)          # qpos0: every turn at zero
    site = lambda label: d.site_xpos[model.site(HB.site_name(label)).id]
    for x, s in zip(HB.SIDE_SUFFIX, S.SIDE_SIGNS):
        np.testing.assert_allclose(site(f"elbow_{x}") - site(f"shoulder_{x}"), [0, s * S.UPPER_ARM, 0], atol=1e-9)
        np.testing.assert_allclose(site(f"fingertip_{x}") - site(f"wrist_{x}"), [0, s * S.HAND, 0], atol=1e-9)
        np.testing.assert_allclose(site(f"ankle_{x}") - site(f"hip_{x}"), [0, 0, -S.THIGH - S.SHANK], atol=1e-9)
    np.testing.assert_allclose(site("head_top"), [0, 0, S.PELVIS_HEIGHT + S.SPINE_LENGTH + S.CHEST_LENGTH
                                                  + S.NECK_BASE + S.NECK_LENGTH + S.HEAD_TOP], atol=1e-9)


@pytest.mark.slow  # compiles mjx.kinematics of the 52-joint tree
def test_mjx_kinematics_puts_every_joint_where_skeleton_fk_does(poser, clips, random_poses, fk):
    """48 frames (each clip's stroke and mid-clip frame, 10 random poses), placed at random
    spots and headings, through one vmapped mjx.kinematics; the table's geom poses match
    MJX's for the same states."""
    poses = np.concatenate([_strokes(clips), random_poses[:10]])
    rng = np.random.default_rng(5)
    xy = rng.uniform(-4.0, 4.0, (len(poses), 2)).astype(np.float32)
    yaw = rng.uniform(-np.pi, np.pi, len(poses)).astype(np.float32)

    @jax.jit
    def posed(p, xy, yaw):
        def one(p, xy, yaw):
            d = poser.kinematics(p, xy, yaw)
            return poser.skeleton(d), d.geom_xpos, d.geom_xmat, poser.geom_poses(p, xy, yaw)
        return jax.vmap(one)(p, xy, yaw)

    skeleton, geom_xpos, geom_xmat, (table_xpos, table_xmat) = posed(poses, xy, yaw)
    errors = _joint_errors(skeleton, fk(poses), xy, yaw)
    worst = max(errors, key=errors.get)
    assert errors[worst] < TOLERANCE_M, f"MJX joint {worst} off by {errors[worst] * 1e3:.4f} mm"
    ids = poser.table.geom_ids
    np.testing.assert_allclose(table_xpos, np.asarray(geom_xpos)[:, ids], atol=1e-5)
    np.testing.assert_allclose(table_xmat, np.asarray(geom_xmat)[:, ids], atol=1e-5)


def test_the_table_matches_skeleton_fk_on_every_frame(poser, clips, random_poses, fk):
    """All 1900 gesture frames and 200 random poses, at the human's own frame."""
    poses = np.concatenate([clips.reshape(-1, clips.shape[-1]), random_poses])
    reference = fk(poses)
    skeleton = jax.jit(lambda p: poser.pose_frames(p, table=True))(poses)
    errors = _joint_errors(skeleton, reference)
    assert max(errors.values()) < TOLERANCE_M, errors
    for name in ("gaze", "chest_rotation"):
        np.testing.assert_allclose(getattr(skeleton, name), getattr(reference, name), atol=1e-5)


def test_a_committed_scene_with_the_articulated_human_loads_and_poses_in_plain_mujoco(clips, fk):
    base = mujoco.MjModel.from_xml_path(str(SCENE))
    text_before = SCENE.read_text()
    spec = HB.with_articulated_human(mujoco.MjSpec.from_file(str(SCENE)))
    scene = spec.compile()
    assert SCENE.read_text() == text_before
    rigid = sum(base.geom_bodyid == base.body("human").id)
    assert scene.ngeom == base.ngeom - rigid + HB.human_model().ngeom
    assert mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_BODY, "human") == -1
    np.testing.assert_allclose(scene.body(HB.ATTACH_PREFIX + "human").pos, base.body("human").pos)
    poser = HP.HumanPoser(scene, prefix=HB.ATTACH_PREFIX)
    poses = clips[:, ::20].reshape(-1, clips.shape[-1])
    xy, yaw = (1.5, -0.75), 2.5
    qpos = np.asarray(jax.jit(jax.vmap(lambda p: poser.qpos(p, xy, yaw)))(poses))
    reference = fk(poses)
    d = mujoco.MjData(scene)
    agent = scene.body("agent").id
    worst = 0.0
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(scene, d)
        np.testing.assert_allclose(d.xpos[agent], base.body("agent").pos, atol=1e-9)
        for name, ids in poser.sites.items():
            want = _placed(np.asarray(getattr(reference, name))[k], xy, yaw)
            worst = max(worst, float(np.linalg.norm(d.site_xpos[ids] - want, axis=-1).max()))
    assert worst < TOLERANCE_M, f"plain MuJoCo in the scene: {worst * 1e3:.4f} mm"
    both = HB.with_articulated_human(mujoco.MjSpec.from_file(str(SCENE)), keep_rigid=True).compile()
    assert both.ngeom == scene.ngeom + rigid and both.body("human").mocapid[0] >= 0


def test_the_shown_frame_loops_over_the_clip():
    steps = np.arange(0, 3 * NUM_FRAMES + 17)
    np.testing.assert_array_equal(np.asarray(HP.shown_frame(steps)), steps % NUM_FRAMES)
    gesture = jnp.arange(NUM_FRAMES * 95, dtype=jnp.float32).reshape(NUM_FRAMES, 95)
    for t in (0, 1, 99, 100, 101, 250):
        np.testing.assert_array_equal(HP.pose_at_step(gesture, t), gesture[t % NUM_FRAMES])
    batch = jnp.stack([gesture, -gesture])
    shown = jax.jit(jax.vmap(HP.pose_at_step))(batch, jnp.array([5, 205], jnp.int32))
    np.testing.assert_array_equal(shown, jnp.stack([gesture[5], -gesture[5]]))


@pytest.mark.parametrize("joint", ["elbow", "index_tip", "toe"])
def test_a_description_lacking_a_joint_is_refused_by_name(joint):
    description = HB.skeleton_description()
    del description[joint]
    with pytest.raises(HB.HumanBodyError, match=f"lacks joint '{joint}'"):
        HB.body_tree(description)


def test_a_description_with_a_malformed_offset_is_refused_by_name():
    with pytest.raises(HB.HumanBodyError, match="joint 'wrist' must be an offset of 3"):
        HB.body_tree({**HB.skeleton_description(), "wrist": (0.0, 0.26)})


def test_a_model_or_pose_lacking_a_joint_is_refused_by_name(poser):
    bodies = tuple(b._replace(joints=tuple(j for j in b.joints if j.name != "human_elbow_l"))
                   for b in HB.body_tree())
    with pytest.raises(HB.HumanBodyError, match="no joint 'human_elbow_l'"):
        HP.HumanPoser(HB.human_model(bodies))
    with pytest.raises(HB.HumanBodyError, match="no joint 'human_x'"):
        HP.HumanPoser(mujoco.MjModel.from_xml_path(str(SCENE)))
    with pytest.raises(HB.HumanBodyError, match=r"joint 'human_index_curl_r' reads muscle 81 "
                                                r"\(RightHand.Index.2 Stretched\)"):
        poser.qpos(np.zeros(80, np.float32))
