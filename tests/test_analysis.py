"""gesjax.analysis: probes on planted signals, the gesture shuffle, float16 exports, recorded
trajectories and the evidence command on a tiny trained run."""

import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from analysis_runs import export_set, trained_referencing
from gesjax.analysis import __main__ as cli
from gesjax.analysis.conditions import CONDITIONS, ConditionRunner, roll_block, shuffle_batch_size
from gesjax.statistics import paired_difference
from gesjax.analysis.embedding import bearing_r2, pca_2d
from gesjax.runs.export import STORAGE_DTYPE, export_record, to_storage
from gesjax.runs.layout import CHECKPOINT_NAME, EXPORT_NAME, RunLoadError
from gesjax.runs.policies import eval_episodes, load_policy, load_run
from gesjax.analysis.probe import bearing_labels, probe_accuracy, relative_bearing
from gesjax.analysis.intervention import answered, away_degrees, showcase_episode, turn_response
from gesjax.analysis.trajectories import Trajectories, render_frames
from gesjax.errors import UserError
from gesjax.experiment import config_from_dict
from gesjax.ppo.checkpoint import CheckpointError, save_checkpoint
from gesjax.sim.methods import gesture_spec
from gesjax.sim.physics import heading_angle

pytestmark = pytest.mark.slow  # trains, exports and evaluates tiny runs

EPISODES_PER_SCENE = 2          # kitchen test: 5 scenes -> 10 episodes
BATCH = 256


# ----- numpy pieces -------------------------------------------------------------------------

def test_probe_recovers_a_planted_linear_signal_and_not_shuffled_labels():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 32))
    side = (x @ rng.normal(size=32) > 0).astype(int)
    r = probe_accuracy(x, side, 2, seed=1)
    assert r["accuracy"] > 0.9
    assert abs(r["chance"] - 0.5) < 0.1 and r["shuffled_label_accuracy"] < r["chance"] + 0.1
    sector = np.argmax(x @ rng.normal(size=(32, 8)), axis=1)
    r8 = probe_accuracy(x, sector, 8, seed=1)
    assert r8["accuracy"] > 0.5 > r8["chance"] + 0.2
    assert r8["shuffled_label_accuracy"] < r8["chance"] + 0.1
    noise = probe_accuracy(rng.normal(size=(400, 32)), side, 2, seed=1)
    assert noise["accuracy"] < noise["chance"] + 0.1
    with pytest.raises(ValueError, match="at least 8"):
        probe_accuracy(x[:5], side[:5], 2)


def test_bearing_labels_follow_the_agent_frame():
    # Agent at the origin facing +y (yaw 90 deg): +x is to its right, -x to its left.
    targets = np.array([[0, 2], [-2, 0], [2, 0], [0, -2], [-1, 1]], float)
    b = np.rad2deg(relative_bearing(np.zeros((5, 2)), np.full(5, np.pi / 2), targets))
    np.testing.assert_allclose(b, [0, 90, -90, -180, 45], atol=1e-9)
    assert bearing_labels(np.deg2rad(b), "side").tolist() == [0, 1, 0, 0, 1]
    assert bearing_labels(np.deg2rad(b), "sector8").tolist() == [0, 2, 6, 4, 1]
    with pytest.raises(ValueError, match="unknown label kind"):
        bearing_labels(b, "octant")


def test_roll_block_gives_every_env_of_the_block_another_gesture_and_keeps_the_rest():
    obs = {"gesture": jnp.arange(7.0)[:, None, None] * jnp.ones((7, 100, 95)), "rgb": jnp.ones((7, 2))}
    rolled = roll_block(2, 6)(obs)
    assert rolled["rgb"] is obs["rgb"]
    assert np.asarray(rolled["gesture"][:, 0, 0]).tolist() == [0, 1, 5, 2, 3, 4, 6]
    for n in range(2, 70):
        for requested in range(1, 40):
            size = shuffle_batch_size(n, requested)
            assert n % size != 1 or size == n, (n, requested, size)  # never a lone real episode
    with pytest.raises(ValueError):
        shuffle_batch_size(1, 8)


def test_pca_and_paired_difference():
    bearing = np.linspace(-90, 90, 50)
    x = np.stack([np.cos(np.deg2rad(bearing)), np.sin(np.deg2rad(bearing)), np.zeros(50)], -1) @ \
        np.random.default_rng(0).normal(size=(3, 16))
    coords, var = pca_2d(x)
    assert var.sum() == pytest.approx(1.0, abs=1e-9) and bearing_r2(coords, bearing) > 0.999
    assert bearing_r2(np.random.default_rng(1).normal(size=(50, 2)), bearing) < 0.3
    d = paired_difference(np.ones(40), np.r_[np.ones(20), np.zeros(20)])
    assert d["mean"] == pytest.approx(50.0) and d["ci95"][0] > 30 and d["episodes"] == 40


def test_unit_activity_counts_dead_and_live_units():
    """Units that never rise above zero for any gesture are dead; the per-gesture count is the
    mean number of positive outputs."""
    from gesjax.analysis.embedding import unit_activity

    f = np.zeros((4, 6), np.float32)
    f[:, 0] = [0.0, 1.0, 2.0, 0.0]     # alive for two of the four gestures
    f[:, 1] = [3.0, 3.0, 3.0, 3.0]     # above zero but constant: carries nothing
    f[2, 2] = 0.5                      # alive for one gesture
    r = unit_activity(f)
    assert r == {"active_units": 2, "active_per_gesture": (2 + 4 + 1) / 4, "gesture_dim": 6}


def test_turn_response_counts_rotations_with_and_without_the_rejective_gesture():
    t = Trajectories(episodes=None, metrics={}, steps={
        "gesture_kind": np.array([[2, 2, 0, 0, 2, 0], [0, 0, 0, 0, 0, 0]]),
        "gesture_visible": np.array([[1, 1, 0, 0, 1, 0], [0, 0, 0, 0, 0, 0]], np.float32),
        "active": np.array([[1, 1, 1, 1, 1, 0], [1, 1, 1, 0, 0, 0]], bool),
        "action": np.array([[1, 1, 0, 0, 2, 3], [2, 0, 3, 0, 0, 0]]),
        "xy": np.zeros((2, 6, 2)), "heading": np.zeros((2, 6), np.int32)})
    r = turn_response(t)
    assert (r["steps_with_gesture"], r["steps_without"], r["answered"]) == (3, 5, 1)
    assert r["p_rotate_with_gesture"] == 1.0 and r["p_rotate_without"] == pytest.approx(1 / 5)
    assert answered(t).tolist() == [1, 0] and showcase_episode(t) == 0
    np.testing.assert_allclose(away_degrees(t, np.array([[0.0, 1.0], [-1.0, 0.0]]))[:, 0], [90, 180], atol=1e-4)


# ----- exports ------------------------------------------------------------------------------

@pytest.mark.slow
def test_export_round_trips_within_float16_and_is_small():
    run_dir = trained_referencing()
    cfg, _, full, _ = load_policy(run_dir)
    _, _, exported, path = load_policy(export_set() / "referencing")
    assert path.name == "params.npz"
    for a, b in zip(jax.tree.leaves(full), jax.tree.leaves(exported)):
        a, b = np.asarray(a), np.asarray(b)
        assert b.dtype == np.float32
        np.testing.assert_allclose(b, a, rtol=2.0 ** -11, atol=6e-8)
    assert path.stat().st_size < 0.5 * (run_dir / CHECKPOINT_NAME).stat().st_size
    stored = json.loads((path.parent.parent / "config.json").read_text())
    assert config_from_dict(stored) == cfg and cfg.physics == "planar"
    # A config.json from before --physics existed describes an MJX run.
    assert config_from_dict({k: v for k, v in stored.items() if k != "physics"}).physics == "mjx"


@pytest.mark.slow
def test_int8_export_is_within_half_a_step_per_column_and_acts_like_the_float_policy(tmp_path):
    """int8: each matrix within half a quantization step of its column's scale (vectors as
    float16), a quarter of the float32 size or less, and the policy's logits and values on
    real observations barely move; the quantizer's own arithmetic on a hand-made matrix."""
    from gesjax.runs.export import dequantize, quantize_int8
    w = np.array([[0.5, -2.0, 0.0], [-1.0, 1.0, 0.0]], np.float32)
    q = quantize_int8(w)
    assert q["q"].dtype == np.int8 and q["q"][:, 1].tolist() == [-127, 64]  # -2 -> -127, 1 -> 63.5 -> 64
    np.testing.assert_allclose(q["scale"], [1.0 / 127, 2.0 / 127, 1.0])  # an all-zero column keeps scale 1
    assert np.all(np.abs(np.asarray(dequantize(q)) - w) <= np.abs(w).max(0) / 254 + 1e-9)

    src = export_set() / "referencing"
    cli.main(["export", "--run-dir", str(src), "--out", str(tmp_path / "int8"), "--precision", "int8"])
    cfg, policy, f16, _ = load_policy(src)
    _, _, i8, path = load_policy(tmp_path / "int8")
    for a, b in zip(jax.tree.leaves(f16), jax.tree.leaves(i8)):
        a, b = np.asarray(a), np.asarray(b)
        assert b.dtype == np.float32 and a.shape == b.shape
        step = np.abs(a.reshape(-1, a.shape[-1])).max(0) / 127 if a.ndim >= 2 else np.abs(a) * 2.0 ** -11
        assert np.all(np.abs(b - a).reshape(-1, a.shape[-1] if a.ndim >= 2 else 1) <= step.reshape(1, -1) / 2 + 1e-7)
    n_float32 = sum(np.asarray(x).size for x in jax.tree.leaves(f16)) * 4
    assert path.stat().st_size < n_float32 / 4 + 4096
    run = load_run(tmp_path / "int8", split="test")
    # Jitted (one compile each, not one per op); both precisions run the one compiled step.
    obs, _ = jax.jit(jax.vmap(run.env.reset))(jax.random.split(jax.random.PRNGKey(3), 4))
    obs, h = jax.jit(run.env.expand_obs)(obs), policy.initial_hidden(4)
    step = jax.jit(policy.apply_step)
    (la, va), (lb, vb) = (step(p, h, obs, jnp.ones(4, bool))[1:] for p in (f16, i8))
    np.testing.assert_allclose(np.asarray(lb), np.asarray(la), atol=0.05)
    np.testing.assert_allclose(np.asarray(vb), np.asarray(va), atol=0.05)
    with pytest.raises(ValueError, match="export precision must be one of float16, int8"):
        to_storage(f16, precision="int4")


@pytest.mark.slow
def test_export_rejects_nan_out_of_range_and_wrong_shapes(tmp_path):
    src = export_set() / "referencing"
    cfg, _, params, _ = load_policy(src)
    with pytest.raises(CheckpointError, match=r"\['gru'\]\['w_h'\].*NaN"):
        to_storage({**params, "gru": {**params["gru"], "w_h": params["gru"]["w_h"].at[0, 0].set(jnp.nan)}})
    with pytest.raises(CheckpointError, match="float16 range"):
        to_storage({"w": jnp.array([1e6])})

    def write(bad_params, name):
        d = tmp_path / name
        shutil.copytree(src, d)
        save_checkpoint(str(d / EXPORT_NAME), bad_params, export_record(cfg))
        return d

    f16 = to_storage(params)
    nan = write({**f16, "actor": [{**f16["actor"][0], "w": np.full_like(f16["actor"][0]["w"], np.nan)}]}, "nan")
    with pytest.raises(RunLoadError, match=r"nan/checkpoints/params.npz.*\['actor'\]\[0\]\['w'\].*NaN"):
        load_run(nan)
    wrong = write({**f16, "gru": {**f16["gru"], "b_h": np.zeros(7, STORAGE_DTYPE)}}, "shape")
    with pytest.raises(RunLoadError, match=r"shape/checkpoints/params.npz.*\['gru'\]\['b_h'\] is float16\[7\]"):
        load_run(wrong)
    other = tmp_path / "other"
    shutil.copytree(src, other)
    config = json.loads((other / "config.json").read_text())
    (other / "config.json").write_text(json.dumps({**config, "gru_size": 64}))
    with pytest.raises(RunLoadError, match="gru_size"):
        load_run(other)
    full = tmp_path / "full"
    shutil.copytree(trained_referencing(), full)
    (full / "config.json").write_text(json.dumps({**config, "method": "baseline"}))
    with pytest.raises(RunLoadError, match="latest.npz was written with a different config: method"):
        load_run(full)
    (full / "config.json").write_text(json.dumps({**config, "physics": "mjx"}))
    with pytest.raises(RunLoadError, match="different config: physics: checkpoint 'planar'"):
        load_run(full)
    with pytest.raises(UserError, match="nowhere: no such directory"):
        cli.main(["export", "--run-dir", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x")])
    with pytest.raises(UserError, match="--probe-steps: every k must be >= 1"):
        cli.main(["probe", "--run-dir", str(src), "--probe-steps", "0,3", "--out", str(tmp_path / "x")])
    with pytest.raises(UserError, match="--batch-size must be >= 1"):
        cli.main(["shuffle", "--run-dir", str(src), "--batch-size", "0", "--out", str(tmp_path / "x")])
    with pytest.raises(UserError, match="--probe-steps 1,101: k beyond the episodes' 100 steps"):
        cli.main(["probe", "--run-dir", str(src), "--probe-steps", "1,101", "--out", str(tmp_path / "x")])
    with pytest.raises(UserError, match="--baseline-run-dir .*: a referencing agent; the comparison needs a baseline"):
        cli.main(["probe", "--run-dir", str(src), "--baseline-run-dir", str(src), "--out", str(tmp_path / "x")])
    # Exporting a run onto itself would replace the parameters it reads.
    before = (src / EXPORT_NAME).read_bytes()
    with pytest.raises(UserError, match="--out .*: the --run-dir it reads"):
        cli.main(["export", "--run-dir", str(src), "--out", str(src), "--precision", "int8"])
    assert (src / EXPORT_NAME).read_bytes() == before
    (tmp_path / "a_file").write_text("kept")
    with pytest.raises(UserError, match="--out .*a_file/x: .*a_file is a file, not a directory"):
        cli.main(["probe", "--run-dir", str(src), "--out", str(tmp_path / "a_file" / "x")])
    with pytest.raises(RunLoadError, match="neither"):
        (tmp_path / "empty").mkdir()
        (tmp_path / "empty" / "config.json").write_text(json.dumps(config))
        load_run(tmp_path / "empty")


# ----- on the env ---------------------------------------------------------------------------

@pytest.mark.slow
def test_shuffle_moves_real_gestures_and_leaves_baseline_inputs_alone():
    runs = export_set()
    episodes = jax.tree.map(lambda x: x[:4], eval_episodes(load_run(runs / "referencing").env, 1))
    for name, shown in (("referencing", True), ("baseline", False)):
        env = load_run(runs / name).env

        def spec(ep):  # the gesture spec of each episode's first step
            return gesture_spec(env.method_id, ep, env.tables.target_pos[ep.scene, ep.instance],
                                ep.start_xy, heading_angle(ep.start_heading))

        expanded = jax.jit(lambda eps: env.expand_obs({"gesture_spec": jax.vmap(spec)(eps)}))(episodes)
        g, rolled = np.asarray(expanded["gesture"]), np.asarray(roll_block(0, 4)(expanded)["gesture"])
        if shown:  # four different pointing gestures, each replaced by another episode's
            assert all(np.abs(g[i]).sum() > 1 for i in range(4))
            assert all(np.abs(rolled[i] - g[i]).max() > 0.05 for i in range(4))
            np.testing.assert_array_equal(rolled[1:], g[:-1])
        else:      # the baseline sees zeros: shuffling changes nothing it is given
            assert not g.any() and not rolled.any()


@pytest.fixture(scope="module")
def evidence(tmp_path_factory):
    runs = export_set()
    out = tmp_path_factory.mktemp("evidence")
    assert cli.main(["evidence", "--run-dir", str(runs / "referencing"), "--baseline-run-dir",
                     str(runs / "baseline"), "--split", "test", "--episodes-per-scene",
                     str(EPISODES_PER_SCENE), "--batch-size", str(BATCH), "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_evidence_command_writes_every_piece(evidence):
    for name in ("shuffle", "probe", "personas", "embedding"):
        data = json.loads((evidence / f"{name}.json").read_text())
        assert data["meta"]["episodes"] == 10 and data["meta"]["method"] == "referencing"
        assert (evidence / f"{name}.md").read_text().startswith("## ")
    shuffle = json.loads((evidence / "shuffle.json").read_text())["result"]
    assert set(shuffle["conditions"]) == {"unshuffled", "shuffled", "baseline", "baseline, shuffled"}
    for cond in shuffle["conditions"].values():
        assert cond["1"]["episodes"] == 10 and 0 <= cond["1"]["SPL"] <= cond["1"]["SR"] <= cond["inf"]["SR"]
    # The baseline sees zeros either way, and shares the action sampling: shuffling moves nothing.
    assert shuffle["conditions"]["baseline, shuffled"] == shuffle["conditions"]["baseline"]
    assert shuffle["difference_from_reference"]["baseline, shuffled"] == shuffle["difference_from_reference"]["baseline"]
    personas = json.loads((evidence / "personas.json").read_text())["result"]
    assert set(personas["conditions"]) == {"train", "test"} and personas["reference"] == "test"
    assert set(personas["difference_from_reference"]["train"]) == {"SR@1", "SPL@1", "SR@inf"}
    probe = json.loads((evidence / "probe.json").read_text())["result"]
    for agent in ("referencing", "baseline"):
        for kind, classes in (("side", 2), ("sector8", 8)):
            for k in ("1", "3", "5"):
                r = probe[agent][kind][k]
                assert r["classes"] == classes and r["fit_episodes"] + r["test_episodes"] == 10
                assert 0 <= r["accuracy"] <= 1 and 1 / classes <= r["chance"] <= 1
    emb = json.loads((evidence / "embedding.json").read_text())["result"]
    # 4 test personas x 13 bearings x 2 noise draws
    assert len(emb["referencing"]["coords"]) == 104 and len(emb["baseline"]["bearing_deg"]) == 104
    assert "# Evidence: referencing on kitchen" in (evidence / "evidence.md").read_text()


@pytest.mark.slow
def test_trajectories_record_the_episode_the_evaluator_scored(evidence):
    run = load_run(export_set() / "referencing", persona_split="all")
    episodes = eval_episodes(run.env, EPISODES_PER_SCENE)
    runs = ConditionRunner(run.env, run.policy, episodes, batch_size=BATCH)(run.params)  # the CLI's program
    assert set(runs) == set(CONDITIONS)
    shuffle = json.loads((evidence / "shuffle.json").read_text())["result"]
    traj = runs["unshuffled"]
    assert 100 * traj.metrics["success_1"].mean() == pytest.approx(shuffle["conditions"]["unshuffled"]["1"]["SR"])
    assert 100 * runs["shuffled"].metrics["success"].mean() == pytest.approx(shuffle["conditions"]["shuffled"]["inf"]["SR"])
    steps, length = traj.steps, traj.length
    np.testing.assert_array_equal(length, traj.metrics["steps"])
    np.testing.assert_allclose(steps["xy"][:, 0], np.asarray(episodes.start_xy))
    np.testing.assert_array_equal(steps["heading"][:, 0], np.asarray(episodes.start_heading))
    for name, t in runs.items():  # the same episodes in every condition, their personas remapped
        np.testing.assert_array_equal(t.episodes.instance, np.asarray(episodes.instance))
    np.testing.assert_array_equal(traj.episodes.persona, 20 + np.asarray(episodes.persona))  # test: 20-23
    assert runs["train_personas"].episodes.persona.max() < 16                                 # train: 0-15
    active = steps["active"]
    np.testing.assert_array_equal((steps["success"] & active).any(axis=1), traj.metrics["success"] > 0)
    np.testing.assert_array_equal(((steps["action"] == 3) & active).sum(axis=1), traj.metrics["stops"])
    assert np.all(steps["gesture_visible"][active] == 1)       # referencing: pointing every step
    assert steps["hidden"].shape == (10, 100, 32) and np.abs(steps["hidden"][:, 0]).max() > 0
    moved = np.linalg.norm(np.diff(steps["xy"], axis=1), axis=-1)[active[:, 1:]]
    assert moved.max() <= 0.25 + 1e-3                          # at most one MoveAhead per step
    rgb, depth = render_frames(run.env, traj, 0)
    obs, _ = jax.jit(run.env.reset_to)(traj.episode(0))  # jitted: one compile, not one per op
    assert rgb.shape == (length[0], 32, 32, 3) and depth.shape == (length[0], 32, 32, 1)
    np.testing.assert_allclose(rgb[0], np.asarray(obs["rgb"]), atol=1e-3)
    np.testing.assert_allclose(depth[0], np.asarray(obs["depth"]), atol=1e-3)


def test_evidence_refuses_a_baseline_of_another_room_split_or_physics():
    from types import SimpleNamespace as NS

    from gesjax.analysis.evidence import check_same_task
    from gesjax.sim import EnvConfig

    def run(room="kitchen", split="test", physics="planar"):
        return NS(cfg=NS(room_type=room), env=NS(cfg=EnvConfig(room_type=room, split=split, physics=physics)))
    check_same_task(run(), run())
    with pytest.raises(ValueError, match="room type 'bedroom'"):
        check_same_task(run(), run(room="bedroom"))
    with pytest.raises(ValueError, match="split 'val'"):
        check_same_task(run(), run(split="val"))
    with pytest.raises(ValueError, match="baseline run moves under 'mjx' physics, the agent under 'planar'"):
        check_same_task(run(), run(physics="mjx"))
