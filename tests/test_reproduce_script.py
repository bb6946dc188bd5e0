"""scripts/reproduce_paper.py end to end on a tiny CPU budget: train two methods together in
one jit, in two calls (resumed across the budget), evaluate the finished runs together (one
evaluator, every split, each run under its own method), and build both tables; and how
methods and seeds are split into batches and commands."""

import importlib.util
import json
from types import SimpleNamespace

import numpy as np
import pytest

from gesjax import REPO_ROOT, errors
from gesjax.errors import UserError

pytestmark = pytest.mark.slow  # drives training and evaluation end to end

TINY_TRAIN = ["--", "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
              "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32"]


#: The setup of the committed version-1 results used as fixtures here: scene set version 1,
#: no flipping.
V1 = ["--no-flip", "--scene-version", "1"]

def _script():
    spec = importlib.util.spec_from_file_location("reproduce_paper", REPO_ROOT / "scripts" / "reproduce_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_reproduce_paper_tiny(tmp_path, monkeypatch):
    script = _script()
    calls, evaluated = [], []
    real_train, real_evaluate = script.train_call, script.evaluate_finished
    monkeypatch.setattr(script, "train_call", lambda argv: calls.append(argv) or real_train(argv))

    def evaluate(run_dirs, results, args):  # one call evaluates every finished seed (one compiled evaluator)
        evaluated.append(",".join(map(str, run_dirs)))
        return real_evaluate(run_dirs, results, args)
    monkeypatch.setattr(script, "evaluate_finished", evaluate)
    common = ["--rooms", "kitchen", "--methods", "baseline", "referencing", "--method-batch", "0",
              "--seeds", "1", "--total-steps", "128", "--episodes-per-scene", "1",
              "--runs-dir", str(tmp_path / "runs"), "--results-dir", str(tmp_path / "results")]
    # The first call trains one chunk of two of both methods in one batch and runs out of budget.
    assert script.main(common + ["--chunks-per-call", "1", "--budget-seconds", "10"] + TINY_TRAIN) == 0
    runs = [tmp_path / "runs" / f"kitchen__{m}__1" for m in ("baseline", "referencing")]
    assert len(calls) == 1 and calls[0][calls[0].index("--methods") + 1] == "baseline,referencing"
    for run, method in zip(runs, ("baseline", "referencing")):
        assert (run / "checkpoints" / "latest.npz").is_file() and not script.run_finished(run)
        assert json.loads((run / "config.json").read_text())["method"] == method
    assert not evaluated and not (tmp_path / "results" / "kitchen__referencing__1").exists()
    # The second call resumes both together, finishes, evaluates each and writes the tables.
    assert script.main(common + ["--chunks-per-call", "1", "--export-dir", str(tmp_path / "exports")]
                       + TINY_TRAIN) == 0
    assert calls[1][:2] == ["--resume", ",".join(map(str, runs))] and len(calls) == 2
    assert evaluated == [",".join(map(str, runs))] and all(script.run_finished(run) for run in runs)
    summaries = {}
    for method in ("baseline", "referencing"):
        results = json.loads((tmp_path / "results" / f"kitchen__{method}__1" / "results.json").read_text())
        assert set(results["splits"]) == {"train", "val", "test"} and results["train_seed"] == 1
        assert results["method"] == method and results["splits"]["test"]["episodes"] == 5
        summaries[method] = results["splits"]["train"]["summary"]
    # The notebook's layout: one compact policy per method, loading as its own method.
    from gesjax.runs.policies import load_policy
    for method in ("baseline", "referencing"):
        cfg, _, params, ckpt = load_policy(tmp_path / "exports" / "kitchen" / method)
        assert cfg.method == method and ckpt.name == "params.npz"
    table2 = (tmp_path / "results" / "table2.md").read_text()
    assert "| referencing | Kitchen |" in table2 and "19.2" in table2  # beside the paper's SR@1
    assert "| baseline | Kitchen |" in table2 and "11.5" in table2
    table1 = (tmp_path / "results" / "table1.md").read_text()
    assert "Seeds per cell: 1" in table1 and "±" not in table1.split("\n", 3)[3]  # one seed: no spread
    assert "Agent physics: planar" in table1 and results["physics"] == "planar"
    # Per scene and per episode: every val and test scene, and referencing beside the baseline.
    per_scene = (tmp_path / "results" / "per_scene.md").read_text()
    assert "## Kitchen, test" in per_scene and "| Scene | baseline SR@1 | referencing SR@1 | episodes |" in per_scene
    assert all(f"| kitchen_{i} |" in per_scene for i in range(21, 31))
    paired = (tmp_path / "results" / "paired.md").read_text()
    assert "| Kitchen | val | referencing | 1 |" in paired and "| Kitchen | test | referencing | 1 |" in paired
    # By episode facts (one saved test episode per scene: five), referencing beside the baseline.
    factors = (tmp_path / "results" / "factors.md").read_text()
    assert "## Kitchen, test" in factors and "| all | 5 | 100% |" in factors
    assert "referencing − baseline" in factors and "| starts_away: yes |" in factors


def test_batches_and_commands(tmp_path):
    script = _script()
    assert script.batches([1, 2, 3], 0) == [[1, 2, 3]]
    assert script.batches([1, 2, 3], 2) == [[1, 2], [3]]
    assert script.batches([1, 2, 3], 1) == [[1], [2], [3]]
    # Methods that still need the same seeds start in one call; others in their own.
    assert script.fresh_groups([("baseline", 1), ("baseline", 2), ("referencing", 1),
                                ("referencing", 2), ("intervention", 2)]) == [
        (["baseline", "referencing"], [1, 2]), (["intervention"], [2])]
    args = SimpleNamespace(chunks_per_call=0, total_steps=128, train_args=["--num-envs", "4"],
                           physics="planar", methods=["baseline", "referencing+intervention"])
    one = script.start_command("kitchen", ["baseline"], [1], tmp_path, args)
    assert one[one.index("--seed") + 1] == "1" and "--seeds" not in one and "--methods" not in one
    assert one[one.index("--run-dir") + 1] == str(tmp_path / "kitchen__baseline__1")
    two = script.start_command("kitchen", ["baseline"], [1, 2], tmp_path, args)
    assert two[two.index("--seeds") + 1] == "1,2" and two[two.index("--method") + 1] == "baseline"
    assert two[two.index("--run-dir") + 1] == str(tmp_path / "kitchen__{method}__{seed}")
    assert one[one.index("--physics") + 1] == "planar"
    mixed = script.start_command("kitchen", ["baseline", "referencing+intervention"], [3], tmp_path, args)
    assert mixed[mixed.index("--methods") + 1] == "baseline,referencing+intervention"
    # Every batch carries all four methods, so batches of one size are one program.
    assert {tuple(c[c.index("--env-methods") + 1].split(",")) for c in (one, two, mixed)} == {script.METHODS}
    # A method beyond the paper's joins the env's methods of its own call only, after them.
    args.methods = ["baseline", "referencing-visual", "intervention-visual", "referencing-visual"]
    seen = script.start_command("kitchen", ["referencing-visual"], [1], tmp_path, args)
    assert seen[seen.index("--env-methods") + 1].split(",") == [*script.METHODS, "referencing-visual",
                                                                 "intervention-visual"]
    # The pattern names each run as run_name does ('+' becomes '-').
    from gesjax.runs.prepare import batch_run_dirs
    from gesjax.experiment import TrainConfig
    dirs = batch_run_dirs(TrainConfig(run_dir=str(tmp_path / "kitchen__{method}__{seed}")),
                          [("baseline", 3), ("referencing+intervention", 3)])
    assert dirs == [tmp_path / script.run_name("kitchen", m, 3) for m in ("baseline", "referencing+intervention")]
    args.chunks_per_call = 2
    assert script.resume_command([tmp_path / "a", tmp_path / "b"], args) == [
        "--resume", f"{tmp_path / 'a'},{tmp_path / 'b'}", "--max-chunks", "2"]


def test_tables_never_mix_physics(tmp_path, capsys):
    """A result without a physics (written before --physics existed) counts as MJX: it is done
    and tabled under --physics mjx, retrained and left out under planar; a started run of the
    other physics is refused by name. (The committed results never flipped: --no-flip.)"""
    import shutil
    script = _script()
    legacy = REPO_ROOT / "results" / "v1" / "mjx" / "kitchen__baseline__1"
    shutil.copytree(legacy, tmp_path / "kitchen__baseline__1")
    assert "physics" not in json.loads((legacy / "results.json").read_text())
    mjx, planar = (script.requested_setup(physics, V1) for physics in ("mjx", "planar"))
    assert script.evaluated(tmp_path, "kitchen", "baseline", 1, mjx)
    assert not script.evaluated(tmp_path, "kitchen", "baseline", 1, planar)
    script.aggregate(tmp_path, planar)
    assert "1 result(s) of --physics mjx --gesture-encoder flatten" in capsys.readouterr().out
    assert not (tmp_path / "table1.md").exists()
    script.aggregate(tmp_path, mjx)
    table2 = (tmp_path / "table2.md").read_text()
    assert "Agent physics: mjx" in table2 and "| baseline | Kitchen | 30.3" in table2
    run = tmp_path / "runs" / "kitchen__baseline__1"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "latest.npz").write_bytes(b"a resumable run")
    (run / "config.json").write_text(json.dumps({"method": "baseline", "num_envs": 4}))
    args = SimpleNamespace(setup=planar)
    with pytest.raises(UserError, match="started with --physics mjx .*, not --physics planar"):
        script.train_members(tmp_path / "runs", "kitchen", [("baseline", 1)], args, deadline=0)
    assert (run / "checkpoints" / "latest.npz").read_bytes() == b"a resumable run"


def test_tables_list_methods_in_the_papers_order(tmp_path):
    """Rows follow baseline, referencing, intervention, referencing+intervention, whatever
    order the result directories sort in (alphabetically intervention comes first)."""
    import shutil
    script = _script()
    for method in ("referencing-intervention", "intervention", "referencing", "baseline"):
        name = f"kitchen__{method}__1"
        shutil.copytree(REPO_ROOT / "results" / "v1" / name, tmp_path / name)
    # results of scene set version 1 are left out of the current version's tables
    assert not script.evaluated(tmp_path, "kitchen", "baseline", 1, script.requested_setup(
        "planar", ["--no-flip"]))
    script.aggregate(tmp_path, script.requested_setup("planar", V1))
    table1 = (tmp_path / "table1.md").read_text()
    headings = [line[3:] for line in table1.splitlines() if line.startswith("## ")]
    assert headings == list(script.METHODS)
    table2 = (tmp_path / "table2.md").read_text().split("## within 2")[0]
    rows = [line.split(" | ")[0].lstrip("| ") for line in table2.splitlines() if "| Kitchen |" in line]
    assert rows == list(script.METHODS)
    results = json.loads((tmp_path / "kitchen__intervention__1" / "results.json").read_text())
    sr1 = results["splits"]["test"]["summary"]["kitchen"]["1"]["SR"]
    assert f"| intervention | Kitchen | {sr1:.1f}" in table2


def test_tables_never_mix_learners(tmp_path, capsys):
    """The learner is part of a table's setup: a result without learner keys trained with the
    paper-table learner (1024 envs x 128 steps, 10M steps); one trained with other flags is
    left out, named by them; every training starts from that learner, whatever gesjax.train's
    own defaults, and flags after '--' override it."""
    import shutil
    script = _script()
    legacy = REPO_ROOT / "results" / "v1" / "kitchen__baseline__1"
    shutil.copytree(legacy, tmp_path / "kitchen__baseline__1")
    assert "num_envs" not in json.loads((legacy / "results.json").read_text())
    table = script.requested_setup("planar", V1)
    assert (table["num_envs"], table["num_steps"], table["total_steps"], table["norm_values"]) == \
        (1024, 128, 10_000_000, False)
    assert script.evaluated(tmp_path, "kitchen", "baseline", 1, table)
    for other in (["--norm-values"], ["--num-envs", "4096", "--num-steps", "32"], ["--resolution", "128"]):
        assert not script.evaluated(tmp_path, "kitchen", "baseline", 1, script.requested_setup("planar", V1 + other))
    assert not script.evaluated(tmp_path, "kitchen", "baseline", 1, script.requested_setup("planar", V1, 5_000_000))
    script.aggregate(tmp_path, script.requested_setup("planar", V1 + ["--resolution", "128", "--lr-scaling", "sqrt"]))
    assert "--scene-version 1 --resolution 64 --lr-scaling none" in capsys.readouterr().out
    script.aggregate(tmp_path, table)
    assert "Learner: 1024 envs x 128 steps, 10,000,000 env steps. Seeds" in (tmp_path / "table1.md").read_text()
    args = SimpleNamespace(chunks_per_call=0, total_steps=2048, physics="planar", methods=["baseline"],
                           train_args=["--num-envs", "8", "--no-norm-adv"])
    command = script.start_command("kitchen", ["baseline"], [1], tmp_path, args)
    cfg = script.parse_train_args(command)
    assert (cfg.num_envs, cfg.num_steps, cfg.total_steps, cfg.norm_adv, cfg.lr_schedule) == (8, 128, 2048, False, "linear")


def test_tables_of_several_rooms_keep_each_room_and_average_common_seeds(tmp_path):
    """Kitchen's three committed baseline seeds beside one living-room seed: each room is its
    own row over its own seeds, and the average over rooms is over seed 1 alone, the one
    trained in both (not the four runs averaged as if they were seeds of one room)."""
    import shutil
    script = _script()
    for seed in (1, 2, 3):
        shutil.copytree(REPO_ROOT / "results" / "v1" / f"kitchen__baseline__{seed}", tmp_path / f"kitchen__baseline__{seed}")
    record = json.loads((tmp_path / "kitchen__baseline__1" / "results.json").read_text())
    record["room_type"] = "living_room"
    for split in record["splits"].values():
        split.pop("per_scene", None)
        summary = split["summary"]
        summary["living_room"] = {lim: {**c, "SR": c["SR"] / 2, "SPL": c["SPL"] / 2}
                                  for lim, c in summary.pop("kitchen").items()}
    (tmp_path / "living_room__baseline__1").mkdir()
    (tmp_path / "living_room__baseline__1" / "results.json").write_text(json.dumps(record))
    script.aggregate(tmp_path, script.requested_setup("planar", V1))
    kitchen = [json.loads((tmp_path / f"kitchen__baseline__{s}" / "results.json").read_text())
               ["splits"]["test"]["summary"]["kitchen"]["1"] for s in (1, 2, 3)]
    living = record["splits"]["test"]["summary"]["living_room"]["1"]
    rows = {line.split(" | ")[1]: line.split(" | ")[2:] for line in
            (tmp_path / "table2.md").read_text().split("## within 2")[0].splitlines() if line.startswith("| baseline |")}
    sr = [k["SR"] for k in kitchen]
    assert rows["Kitchen"][0] == f"{np.mean(sr):.1f} ± {np.std(sr, ddof=1):.1f}" and rows["Kitchen"][-1] == "3 |"
    assert rows["Living room"][0] == f"{living['SR']:.1f}" and rows["Living room"][2] == "3.5"  # the paper's
    average = rows["Average (Kitchen, Living room only)"]
    assert average[0] == f"{(kitchen[0]['SR'] + living['SR']) / 2:.1f}" and average[-1] == "1 |"
    table1 = (tmp_path / "table1.md").read_text()
    assert "| Living room |" in table1 and "| Average (Kitchen, Living room only) |" in table1


def test_centred_or_temporal_gesture_runs_are_a_setup_of_their_own(tmp_path, capsys):
    """A result of raw flatten gestures is not done for a centred call (the default; it is
    retrained) and never shares its table; the flags after '--' choose the setup. The one
    exception is the baseline under centring, which shows no gesture and so computes the same.
    Flipping is a setup too: the committed results, which have no ``flip``, never flipped."""
    import shutil
    script = _script()
    for method in ("baseline", "referencing"):
        name = f"kitchen__{method}__1"
        shutil.copytree(REPO_ROOT / "results" / "v1" / "raw" / name, tmp_path / name)
    raw = script.requested_setup("planar", ["--no-centre-gestures"] + V1)
    centred = script.requested_setup("planar", ["--eval-every", "0"] + V1)  # centring is the default
    temporal = script.requested_setup("planar", ["--gesture-encoder", "temporal"] + V1)
    rgbd = script.requested_setup("planar", ["--image-encoder", "rgbd"] + V1)
    flipped = script.requested_setup("planar", ["--no-centre-gestures", "--scene-version", "1"])
    assert raw == {"physics": "planar", "gesture_encoder": "flatten", "centre_gestures": False,
                   "image_encoder": "separate", "flip": False, "scene_version": 1, "human": "rigid",
                   **script.LEGACY_LEARNER}
    assert flipped == {**raw, "flip": True}
    articulated = script.requested_setup("planar", ["--no-centre-gestures", "--human", "articulated"] + V1)
    assert articulated == {**raw, "human": "articulated"}
    assert not script.evaluated(tmp_path, "kitchen", "referencing", 1, articulated)
    assert not script.evaluated(tmp_path, "kitchen", "referencing", 1, flipped)
    assert not script.evaluated(tmp_path, "kitchen", "baseline", 1, flipped)
    assert centred["centre_gestures"] and temporal["gesture_encoder"] == "temporal"
    assert rgbd["image_encoder"] == "rgbd" and not script.evaluated(tmp_path, "kitchen", "baseline", 1, rgbd)
    assert script.evaluated(tmp_path, "kitchen", "referencing", 1, raw)
    assert not script.evaluated(tmp_path, "kitchen", "referencing", 1, centred)
    assert not script.evaluated(tmp_path, "kitchen", "referencing", 1, temporal)
    assert script.evaluated(tmp_path, "kitchen", "baseline", 1, centred)
    assert not script.evaluated(tmp_path, "kitchen", "baseline", 1, temporal)
    script.aggregate(tmp_path, centred)
    assert ("1 result(s) of --physics planar --gesture-encoder flatten --no-centre-gestures "
            "--image-encoder separate --no-flip --human rigid") in capsys.readouterr().out
    table1 = (tmp_path / "table1.md").read_text()
    assert "## baseline" in table1 and "## referencing" not in table1
    script.aggregate(tmp_path, raw)
    table1 = (tmp_path / "table1.md").read_text()
    assert "Gesture encoder: flatten, raw gestures" in table1 and "## referencing" in table1
    assert "RGB and depth CNNs, never mirrored" in table1


def test_a_run_stopped_before_its_first_checkpoint_starts_afresh(tmp_path, monkeypatch):
    """A command cut off during compile leaves config.json and no checkpoint: the next command
    must not fail on '--resume ... no checkpoint' forever, nor delete what is there."""
    script = _script()
    calls = []
    monkeypatch.setattr(script, "train_call", calls.append)
    stale = tmp_path / "kitchen__baseline__1"
    (stale / "checkpoints").mkdir(parents=True)
    (stale / "config.json").write_text(json.dumps({"method": "baseline", "seed": 1}))
    args = SimpleNamespace(chunks_per_call=0, total_steps=128, train_args=[], physics="planar",
                           methods=["baseline"], setup=script.requested_setup("planar", []))
    script.train_members(tmp_path, "kitchen", [("baseline", 1)], args, deadline=float("inf"))
    assert len(calls) == 1 and "--resume" not in calls[0]
    assert calls[0][calls[0].index("--run-dir") + 1] == str(stale)
    aside = [d for d in tmp_path.iterdir() if d.name.startswith("kitchen__baseline__1.no-checkpoint-")]
    assert not stale.exists() and len(aside) == 1
    assert json.loads((aside[0] / "config.json").read_text()) == {"method": "baseline", "seed": 1}


def test_bad_flags_fail_before_any_training(tmp_path, capsys):
    script = _script()
    for argv, message in ((["--rooms", "attic"], "invalid choice: 'attic'"),
                          (["--methods", "pointing"], "invalid choice: 'pointing'"),
                          (["--methods", "baseline", "referencing-visual"],
                           "method referencing-visual shows its gesture only through the articulated human"),
                          (["--episodes-per-scene", "0"], "--episodes-per-scene must be >= 1"),
                          (["--eval-batch-size", "0"], "--eval-batch-size must be >= 1"),
                          (["--chunks-per-call", "-1"], "--chunks-per-call must be >= 0")):
        argv = argv + ["--runs-dir", str(tmp_path / "runs"), "--results-dir", str(tmp_path / "res")]
        assert errors.run(script.main, argv) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def _records(room: str, success_1: np.ndarray) -> dict:
    """Episode records of one run: ``success_1`` per test episode (SPL half of it), five scenes."""
    n = len(success_1)
    success = np.repeat(np.asarray(success_1, np.uint8)[:, None], 4, axis=1)
    return {"split": np.full(n, "test"), "scene": np.array([f"{room}_{i % 5}" for i in range(n)]),
            "success": success, "spl": (success / 2).astype(np.float16),
            **{k: np.zeros(n, np.float32) for k in ("shortest_path", "path_length", "final_geodesic")},
            **{k: np.zeros(n, np.int16) for k in ("collisions", "stops", "steps")}}


def test_ordering_over_rooms_pairs_the_same_episodes_of_every_room(capsys):
    """paired.md's over-rooms rows: each pair's difference is its mean over the rooms that have
    both methods and the seeds every one of them has; unequal episode counts are refused."""
    script = _script()
    rng = np.random.default_rng(0)
    draw = lambda p: (rng.random(40) < p).astype(np.uint8)
    by_room = {
        "kitchen": {("baseline", 1): _records("kitchen", draw(0.2)), ("baseline", 2): _records("kitchen", draw(0.2)),
                    ("referencing", 1): _records("kitchen", draw(0.6)), ("referencing", 2): _records("kitchen", draw(0.6)),
                    ("intervention", 1): _records("kitchen", draw(0.5))},
        "bedroom": {("baseline", 1): _records("bedroom", draw(0.3)), ("baseline", 2): _records("bedroom", draw(0.3)),
                    ("referencing", 1): _records("bedroom", draw(0.4)), ("referencing", 2): _records("bedroom", draw(0.4)),
                    ("intervention", 1): _records("bedroom", draw(0.7)), ("intervention", 3): _records("bedroom", draw(0.7))},
    }
    rows = {row[2]: row for row in script.ordering_differences("test", by_room)}
    sr = lambda method, seeds: np.mean([np.concatenate([by_room[r][method, s]["success"][:, 0] for r in
                                                        ("kitchen", "bedroom")]) for s in seeds], axis=0)
    gain = 100 * (sr("referencing", (1, 2)) - sr("baseline", (1, 2))).mean()
    assert rows["referencing − baseline"][:4] == ["Average (Kitchen, Bedroom only)", "test", "referencing − baseline", "1,2"]
    assert rows["referencing − baseline"][4].startswith(f"{gain:+.1f} (")
    # intervention has only seed 1 in both rooms: the pair uses seed 1 alone, and SPL is half of SR here.
    diff = 100 * (sr("intervention", (1,)) - sr("referencing", (1,))).mean()
    row = rows["intervention − referencing"]
    assert row[3] == "1" and row[4].startswith(f"{diff:+.1f} (") and row[5].startswith(f"{diff / 2:+.1f} (")
    assert "referencing+intervention − intervention" not in rows
    lo, hi = (float(x) for x in row[4].split("(")[1].rstrip(")").split(", "))
    assert lo < diff < hi
    # A room evaluated on other episode counts cannot be pooled as the room average.
    by_room["bedroom"] = {k: _records("bedroom", draw(0.5)[:30]) for k in by_room["bedroom"]}
    assert not any(r[2] == "referencing − baseline" for r in script.ordering_differences("test", by_room))
    assert "unequal test episode counts" in capsys.readouterr().out
    # No seed of intervention in both rooms: its pairs are left out, by name.
    del by_room["bedroom"][("intervention", 1)]
    assert not any("intervention" in r[2] for r in script.ordering_differences("test", by_room))
    assert "intervention − referencing over rooms left out: no seed in every room" in capsys.readouterr().out
