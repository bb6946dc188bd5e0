"""Gesture synthesis: muscles, personas, referencing (IK/FK agreement, informativeness), interventions.

One jitted, vmapped function per synthesizer, always called with the same batch shape, so
each compiles once for the whole module.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.gestures import (INTERVENTION_NAMES, MUSCLE_NAMES, NUM_FRAMES, NUM_INTERVENTIONS,
                             NUM_MUSCLES, intervention, load_bank, load_personas, mirror,
                             reference, without_pointing_error)
from gesjax.gestures import muscles as M
from gesjax.gestures import skeleton as S
from gesjax.gestures.bank import build_intervention_bank
from gesjax.gestures.calibration import rest_pose
from gesjax.gestures.interventions import intervention_tables
from gesjax.gestures.personas import build_personas, split_indices
from gesjax import GESTURES_DIR

BATCH = 160


@pytest.fixture(scope="module")
def table():
    return load_personas("all")


@pytest.fixture(scope="module")
def synth_reference():
    """(seed, persona table, persona ids[B], targets[B, 3]) -> gestures [B, 100, 95] (numpy)."""
    fn = jax.jit(jax.vmap(lambda k, t, i, x: reference(k, jax.tree.map(lambda a: a[i], t), x),
                          in_axes=(0, None, 0, 0)))

    def run(seed, personas, pid, targets):
        keys = jax.random.split(jax.random.key(seed), BATCH)
        return np.asarray(fn(keys, personas, jnp.asarray(pid, jnp.int32), jnp.asarray(targets, jnp.float32)))
    return run


@pytest.fixture(scope="module")
def synth_intervention(table):
    fn = jax.jit(jax.vmap(lambda k, i, g: intervention(k, jax.tree.map(lambda a: a[i], table), g)))

    def run(seed, pid, gid):
        keys = jax.random.split(jax.random.key(seed), BATCH)
        return np.asarray(fn(keys, jnp.asarray(pid, jnp.int32), jnp.asarray(gid, jnp.int32)))
    return run


@pytest.fixture(scope="module")
def fk_batch():
    return jax.jit(jax.vmap(S.forward_kinematics))


def _targets(rng, n, max_bearing=np.pi / 2):
    bearing = rng.uniform(-max_bearing, max_bearing, n)
    dist = rng.uniform(1.0, 5.0, n)
    height = rng.uniform(0.2, 2.0, n)
    return np.stack([dist * np.cos(bearing), dist * np.sin(bearing), height], 1), bearing


def _stroke(gestures):
    """(side, frame) of the arm that moved most and the frame of its largest displacement."""
    out = []
    for g in gestures:
        moved = [np.abs(g[:, b:b + 9] - g[0, b:b + 9]).sum(1) for b in (37, 46)]
        side = int(np.argmax([m.max() for m in moved]))
        out.append((side, int(np.argmax(moved[side]))))
    return out


# ---------------------------------------------------------------- muscles and personas

def test_muscle_table_matches_unity_order_and_ranges():
    assert len(MUSCLE_NAMES) == NUM_MUSCLES == 95
    expect = {0: ("Spine Front-Back", -40, 40), 8: ("UpperChest Twist Left-Right", -20, 20),
              14: ("Head Turn Left-Right", -40, 40), 15: ("Left Eye Down-Up", -10, 15),
              21: ("Left Upper Leg Front-Back", -90, 50), 32: ("Right Lower Leg Stretch", -80, 80),
              37: ("Left Shoulder Down-Up", -15, 30), 39: ("Left Arm Down-Up", -60, 100),
              51: ("Right Forearm Stretch", -80, 80), 55: ("LeftHand.Thumb.1 Stretched", -40, 40),
              80: ("RightHand.Index.Spread", -20, 20), 94: ("RightHand.Little.3 Stretched", -45, 45)}
    for i, (name, lo, hi) in expect.items():
        assert MUSCLE_NAMES[i] == name and tuple(M.MUSCLE_RANGES_DEG[i]) == (lo, hi)
    v = np.stack([np.full(95, -1.0), np.zeros(95), np.full(95, 0.5), np.ones(95)]).astype(np.float32)
    deg = M.to_degrees(v)
    np.testing.assert_allclose(deg[:, 39], [-60, 0, 50, 100])      # Arm Down-Up: -1 min, +1 max
    np.testing.assert_allclose(deg[:, 15], [-10, 0, 7.5, 15])      # Eye Down-Up
    np.testing.assert_allclose(M.from_degrees(deg), v, atol=1e-6)
    np.testing.assert_array_equal(mirror(mirror(v)), v)
    assert M.MIRROR_PERMUTATION[39] == 48 and M.MIRROR_SIGN[11] == -1 and M.MIRROR_SIGN[9] == 1


def test_personas_table_splits_and_determinism(table):
    n = table.handedness.shape[0]
    assert n >= 24
    for split, size in (("train", 16), ("val", 4), ("test", 4)):
        assert load_personas(split).amplitude.shape == (size,)
    ids = [set(split_indices(s)) for s in ("train", "val", "test")]
    assert not (ids[0] & ids[1] or ids[0] & ids[2] or ids[1] & ids[2])
    built = build_personas(n)
    for field, value in built.items():
        np.testing.assert_array_equal(np.asarray(getattr(table, field)), value, err_msg=field)
    assert 0 < (np.asarray(table.handedness) < 0).sum() < n // 2
    np.testing.assert_allclose(np.asarray(table.shape_pref).sum(1), 1.0, rtol=1e-5)
    with pytest.raises(ValueError, match="unknown persona split 'dev'"):
        load_personas("dev")


# ---------------------------------------------------------------- referencing

@pytest.fixture(scope="module")
def error_free_pointing(table, synth_reference):
    rng = np.random.default_rng(11)
    targets, bearing = _targets(rng, BATCH)
    pid = rng.integers(0, table.handedness.shape[0], BATCH)
    g = synth_reference(3, without_pointing_error(table), pid, targets)
    return g, targets, bearing, pid


def test_reference_format(error_free_pointing):
    g = error_free_pointing[0]
    assert g.shape == (BATCH, NUM_FRAMES, NUM_MUSCLES) and g.dtype == np.float32
    assert np.isfinite(g).all() and np.abs(g).max() <= 1.0
    np.testing.assert_allclose(g * 1000, np.round(g * 1000), atol=2e-3)


def test_reference_is_deterministic_and_varies(table, synth_reference, error_free_pointing):
    g, targets, _, pid = error_free_pointing
    again = synth_reference(3, without_pointing_error(table), pid, targets)
    np.testing.assert_array_equal(again, g)
    other = synth_reference(4, without_pointing_error(table), pid, targets)
    assert np.abs(other - g).mean() > 0.005


def _pointing_errors(g, targets, fk_batch):
    """Angle (deg) between FK's shoulder -> fingertip line at the stroke and shoulder -> target."""
    stroke = _stroke(g)
    poses = np.stack([g[n, t] for n, (_, t) in enumerate(stroke)])
    sk = fk_batch(jnp.asarray(poses))
    errors = []
    for n, (side, _) in enumerate(stroke):
        tip, shoulder = np.asarray(sk.fingertip[n, side]), np.asarray(sk.shoulder[n, side])
        d, want = tip - shoulder, targets[n] - shoulder
        cos = d @ want / np.linalg.norm(d) / np.linalg.norm(want)
        errors.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.array(errors)


def test_fk_recovers_intended_direction(table, synth_reference, error_free_pointing, fk_batch):
    g, targets, _, pid = error_free_pointing
    errors = _pointing_errors(g, targets, fk_batch)
    assert np.median(errors) < 10.0, np.median(errors)      # measured: 1.1 deg
    assert np.percentile(errors, 90) < 15.0
    # The personas' deliberate error (bias + scatter) is a few degrees on top.
    with_error = _pointing_errors(synth_reference(3, table, pid, targets), targets, fk_batch)
    assert 2.0 < np.median(with_error) < 8.0, np.median(with_error)   # measured: 4.0 deg
    assert np.median(with_error) > np.median(errors) + 1.0


def test_hand_follows_target_side_and_handedness(table, synth_reference, error_free_pointing):
    g, _, bearing, pid = error_free_pointing
    side = np.array([s for s, _ in _stroke(g)])
    far_left, far_right = bearing > np.radians(50), bearing < np.radians(-50)
    assert far_left.sum() > 10 and far_right.sum() > 10
    assert (side[far_left] == 0).all() and (side[far_right] == 1).all()
    # Targets nearly straight ahead: the dominant hand points (or both hands).
    rng = np.random.default_rng(4)
    ahead = np.radians(rng.uniform(-4, 4, BATCH))
    pid = np.arange(BATCH) % table.handedness.shape[0]
    g = synth_reference(6, table, pid, np.stack([3 * np.cos(ahead), 3 * np.sin(ahead), np.ones(BATCH)], 1))
    rest = rest_pose()
    moved = np.stack([np.abs(g[:, :, b:b + 9] - rest[b:b + 9]).max((1, 2)) for b in (37, 46)], 1)
    one_handed = (moved < 0.15).any(1)
    assert one_handed.sum() > BATCH // 2
    dominant = np.where(np.asarray(table.handedness)[pid] > 0, 1, 0)
    np.testing.assert_array_equal(moved[one_handed].argmax(1), dominant[one_handed])


def test_hand_shapes_index_open_and_two_hands(table, error_free_pointing, fk_batch):
    """At the stroke, the pointing hand shows one of the three shapes; two hands only for
    targets roughly in front."""
    g, _, bearing, _ = error_free_pointing
    rest = rest_pose()
    shapes = []
    for n, (side, t) in enumerate(_stroke(g)):
        f = g[n, t, M.FINGERS[S.SIDES[side]]:M.FINGERS[S.SIDES[side]] + 20]
        index, middle = f[4:8][[0, 2, 3]].mean(), f[8:12][[0, 2, 3]].mean()
        both = all(np.abs(g[n, :, b:b + 9] - rest[b:b + 9]).max() > 0.3 for b in (37, 46))
        shapes.append("two" if both else "index" if index - middle > 1.0 else
                      "open" if min(index, middle) > 0.85 else "other")
    shapes = np.array(shapes)
    assert {"index", "open", "two"} <= set(shapes) and (shapes != "other").all(), shapes
    assert (np.abs(np.degrees(bearing[shapes == "two"])) < 30).all()
    # Finger kinematics: an index point's index finger runs along the hand, the other
    # fingers curl back; an open hand's fingers all run along it.
    stroke = _stroke(g)
    poses = jnp.asarray(np.stack([g[n, t] for n, (_, t) in enumerate(stroke)]))
    both = jax.jit(jax.vmap(lambda p: jnp.stack([S.finger_directions(p, 0), S.finger_directions(p, 1)])))
    fingers = np.asarray(both(poses))                                        # [B, 2, 5, 3]
    sk = fk_batch(poses)
    hand = np.array(sk.fingertip - sk.wrist)                                  # [B, 2, 3]
    hand /= np.linalg.norm(hand, axis=-1, keepdims=True)
    for n, (side, _) in enumerate(stroke):
        angle = np.degrees(np.arccos(np.clip(fingers[n, side] @ hand[n, side], -1, 1)))
        if shapes[n] == "index":
            assert angle[1] < 25 and (angle[2:] > 90).all(), angle
        elif shapes[n] == "open":
            assert (angle[1:] < 20).all(), angle


def test_legacy_and_typed_keys_give_distinct_deterministic_seeds():
    from gesjax.gestures.noise import normal, seed_from_key, uniform
    a, b = seed_from_key(jax.random.PRNGKey(1)), seed_from_key(jax.random.PRNGKey(2))
    assert a.dtype == jnp.uint32 and int(a) != int(b)
    assert int(seed_from_key(jax.random.PRNGKey(1))) == int(a)
    assert int(seed_from_key(jax.random.key(1))) != int(seed_from_key(jax.random.key(2)))
    u = np.asarray(uniform(a, (20000,), "jitter"))
    z = np.asarray(normal(a, (20000,), "aim_error"))
    assert abs(u.mean() - 0.5) < 0.01 and 0.0 <= u.min() and u.max() < 1.0
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.03
    with pytest.raises(ValueError, match="unknown noise stream 'wobble'"):
        uniform(a, (2,), "wobble")


def test_head_turns_before_the_hand(error_free_pointing):
    g, _, bearing, _ = error_free_pointing
    leads = []
    for n in np.flatnonzero(np.abs(bearing) > np.radians(30)):
        head = np.abs(g[n, :, M.NECK + M.TURN] - g[n, 0, M.NECK + M.TURN])
        arm = np.abs(g[n, :, 37:55] - g[n, 0, 37:55]).sum(1)
        head_on = np.argmax(head > 0.5 * head.max())
        arm_on = np.argmax(arm > 0.5 * arm.max())
        leads.append(arm_on - head_on)
    assert np.median(leads) >= 2, leads


def test_torso_twists_toward_targets_behind(table, synth_reference):
    bearing = np.where(np.arange(BATCH) % 2 == 0, 1.0, -1.0) * np.radians(150)
    targets = np.stack([3 * np.cos(bearing), 3 * np.sin(bearing), np.full(BATCH, 1.0)], 1)
    g = synth_reference(5, table, np.arange(BATCH) % 16, targets)
    twist = g[:, :, M.SPINE + M.TWIST].min(1), g[:, :, M.SPINE + M.TWIST].max(1)
    left = bearing > 0
    # "Twist Left-Right": negative turns left.
    assert (twist[0][left] < rest_pose()[M.SPINE + M.TWIST] - 0.4).all()
    assert (twist[1][~left] > rest_pose()[M.SPINE + M.TWIST] + 0.4).all()
    ahead = _targets(np.random.default_rng(2), BATCH, np.radians(60))[0]
    g = synth_reference(5, table, np.arange(BATCH) % 16, ahead)
    assert np.abs(g[:, :, M.SPINE + M.TWIST] - rest_pose()[M.SPINE + M.TWIST]).max() < 0.1


REFERENCING_MOVES = set(range(37, 95)) | {M.SPINE + M.TWIST, M.CHEST + M.TWIST, M.NECK + M.NOD,
                                         M.NECK + M.TURN, M.HEAD + M.NOD, M.HEAD + M.TURN}


def test_unmoved_muscles_stay_near_sample_rest(error_free_pointing, synth_intervention):
    rest = rest_pose()
    g = error_free_pointing[0]
    still = np.array([i for i in range(95) if i not in REFERENCING_MOVES])
    assert np.abs(g[:, :, still] - rest[still]).max() < 0.15
    # The idle arm of one-handed pointing stays put too.
    for n, (side, _) in enumerate(_stroke(g)):
        other = np.r_[37:46, 55:75] if side == 1 else np.r_[46:55, 75:95]
        if np.abs(g[n][:, other] - rest[other]).max() >= 0.15:
            assert np.abs(g[n, :, 37:46] - rest[37:46]).max() > 0.3   # only if both hands point
            assert np.abs(g[n, :, 46:55] - rest[46:55]).max() > 0.3
    gid = np.arange(BATCH) % NUM_INTERVENTIONS
    gi = synth_intervention(8, np.arange(BATCH) % 16, gid)
    tables = intervention_tables()
    for n in range(BATCH):
        moves = (tables.body[gid[n]] != 0) | (tables.fingers[gid[n]] != 0) | (tables.swing[gid[n]] != 0)
        moves = moves | mirror(moves.astype(np.float32)).astype(bool)
        assert np.abs(gi[n][:, ~moves] - rest[~moves]).max() < 0.15


def _ridge_fit_predict(x_train, y_train, x_test, lam=100.0):
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-3
    a, b = (x_train - mu) / sd, (x_test - mu) / sd
    y_mu = y_train.mean(0)
    alpha = np.linalg.solve(a @ a.T + lam * np.eye(len(a)), y_train - y_mu)   # dual closed form
    return b @ (a.T @ alpha) + y_mu


def test_gesture_predicts_target_bearing_on_unseen_personas(table, synth_reference):
    rng = np.random.default_rng(21)
    train_ids, test_ids = split_indices("train"), split_indices("test")
    x_train, y_train = [], []
    for chunk in range(4):
        targets, bearing = _targets(rng, BATCH)
        g = synth_reference(100 + chunk, table, rng.choice(train_ids, BATCH), targets)
        x_train.append(g.reshape(BATCH, -1))
        y_train.append(bearing)
    x_train, y_train = np.concatenate(x_train), np.concatenate(y_train)
    targets, y_test = _targets(rng, BATCH)
    x_test = synth_reference(200, table, rng.choice(test_ids, BATCH), targets).reshape(BATCH, -1)

    def median_error(x_fit, bearing_fit):
        pred = _ridge_fit_predict(x_fit, np.stack([np.cos(bearing_fit), np.sin(bearing_fit)], 1), x_test)
        diff = np.angle(np.exp(1j * (np.arctan2(pred[:, 1], pred[:, 0]) - y_test)))
        return np.degrees(np.median(np.abs(diff)))

    informative = median_error(x_train, y_train)
    shuffled = median_error(x_train[rng.permutation(len(x_train))], y_train)
    assert informative < 20.0, informative
    assert shuffled > 35.0, shuffled


# ---------------------------------------------------------------- interventions

def test_interventions_are_distinct_across_unseen_personas(synth_intervention):
    """Nearest-centroid on the gesture's deviation from rest: centroids from train personas,
    evaluated on test personas (whose handedness, tempo and amplitude differ)."""
    assert NUM_INTERVENTIONS == len(INTERVENTION_NAMES) == 10
    gid = np.arange(BATCH) % NUM_INTERVENTIONS
    rng = np.random.default_rng(5)
    train = synth_intervention(30, rng.choice(split_indices("train"), BATCH), gid)
    test = synth_intervention(31, rng.choice(split_indices("test"), BATCH), gid)
    rest = rest_pose()

    def feature(g):   # handedness-free: both mirror images, peak deviation per muscle
        dev = np.abs(g - rest).max(1)
        return dev + np.abs(mirror(g) - rest).max(1)
    centroids = np.stack([feature(train[gid == k]).mean(0) for k in range(NUM_INTERVENTIONS)])
    dist = ((feature(test)[:, None] - centroids[None]) ** 2).sum(-1)
    accuracy = (dist.argmin(1) == gid).mean()
    assert accuracy > 0.9, accuracy
    assert train.shape == (BATCH, 100, 95) and np.abs(train).max() <= 1.0


def test_left_handed_intervention_is_mirrored(table, synth_intervention):
    handed = np.asarray(table.handedness)
    lefty, righty = int(np.flatnonzero(handed < 0)[0]), int(np.flatnonzero(handed > 0)[0])
    gid = np.full(BATCH, 1)      # palm-out stop: one arm
    g = synth_intervention(40, np.where(np.arange(BATCH) % 2 == 0, lefty, righty), gid)
    rest = rest_pose()
    left_arm = np.abs(g[:, :, 37:46] - rest[37:46]).max((1, 2))
    right_arm = np.abs(g[:, :, 46:55] - rest[46:55]).max((1, 2))
    is_lefty = np.arange(BATCH) % 2 == 0
    assert (left_arm[is_lefty] > 0.3).all() and (right_arm[is_lefty] < 0.15).all()
    assert (right_arm[~is_lefty] > 0.3).all() and (left_arm[~is_lefty] < 0.15).all()


def test_stored_intervention_bank_matches_synthesis():
    stored = load_bank(GESTURES_DIR / "intervention_bank.npz")
    fresh = build_intervention_bank()
    assert stored.clips.shape == (20, 100, 95)
    np.testing.assert_allclose(stored.clips, fresh.clips, atol=1.01e-3)
    assert sorted(set(stored.gesture_id.tolist())) == list(range(10))
    assert np.isnan(stored.target_in_human).all()


def test_synthesis_resembles_the_real_sample(table, synth_reference):
    """Pointing at the sample's own target (4.4 m ahead, 0.38 m left, 1.64 m up), bent-elbow
    right-handers reproduce the volunteer's stroke: the same head-turn direction and arm
    muscles (Arm Down-Up, Front-Back, Twist) within 0.35 of the recording's frame 43."""
    sample = load_bank(GESTURES_DIR / "gesthor_sample.npz")
    clip, target = sample.clips[0], sample.target_in_human[0]
    pid = np.arange(BATCH) % table.handedness.shape[0]
    g = synth_reference(9, table, pid, np.tile(target, (BATCH, 1)))
    rest = rest_pose()
    np.testing.assert_allclose(g[:, 0].mean(0), rest, atol=0.05)
    bent = (np.asarray(table.handedness)[pid] > 0) & (np.asarray(table.elbow_flex_deg)[pid] > 40)
    assert bent.sum() >= 10
    arm = slice(M.ARM["right"] + M.ARM_DU, M.ARM["right"] + M.ARM_TWIST + 1)
    strokes = np.stack([g[n, t] for n, (_, t) in enumerate(_stroke(g))])[bent]
    assert np.abs(np.median(strokes[:, arm], 0) - clip[43, arm]).max() < 0.35
    head = M.NECK + M.TURN
    assert np.sign(np.median(strokes[:, head] - rest[head])) == np.sign(clip[43, head] - clip[0, head])
