"""`python -m gesjax.train` and `python -m gesjax.evaluate` end to end on a tiny CPU run:
the run directory, a stop after one chunk and an exact resume, repeatable evaluation tables,
and a checkpoint refused by a run of another configuration."""

import json
import shutil

import numpy as np
import pytest

from gesjax import evaluate, train
from gesjax.errors import UserError
from gesjax.runs import MetricsLog

pytestmark = pytest.mark.slow  # trains and evaluates tiny runs

TINY = ["--room-type", "kitchen", "--method", "referencing", "--total-steps", "128",
        "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
        "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32",
        "--eval-episodes-per-scene", "0", "--checkpoint-every", "1", "--seed", "3"]
TIMING = ("charts/SPS", "time/compile_s", "time/train_start_s", "time/wall_s", "time/eval_s",  # vary run to run
          "time/eval_compile_s")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(root for outputs, the uninterrupted run, the run stopped after one chunk and resumed,
    its metrics at the stop). The uninterrupted run is analysis_runs' (the same flags, trained
    once per session and shared with the analysis, evaluation and notebook tests)."""
    from analysis_runs import trained_referencing
    root = tmp_path_factory.mktemp("train")
    straight, split = trained_referencing(), root / "split"
    assert train.main(TINY + ["--run-dir", str(split), "--max-chunks", "1"]) == 0
    first_part = MetricsLog(split).rows()
    assert train.main(["--resume", str(split), "--track", "tensorboard"]) == 0
    return root, straight, split, first_part


EVAL_ARGS = ["--split", "val", "--episodes-per-scene", "1", "--batch-size", "5"]


@pytest.fixture(scope="module")
def evaluated(runs):
    """The straight run evaluated on val (the tables of the full checkpoint, made once for the
    repeatability check and the exports' comparison)."""
    root, straight, _, _ = runs
    assert evaluate.main(["--run-dir", str(straight), "--out", str(root / "e1")] + EVAL_ARGS) == 0
    return root / "e1"


def _without_timing(rows):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.mark.slow
def test_run_directory_holds_config_metrics_and_checkpoint(runs):
    _, straight, _, _ = runs
    config = json.loads((straight / "config.json").read_text())
    assert (config["num_envs"], config["resolution"], config["method"]) == (4, 32, "referencing")
    assert (straight / "checkpoints" / "latest.npz").is_file()
    rows = MetricsLog(straight).rows()
    assert [r["step"] for r in rows] == [64, 128]
    csv_lines = (straight / "metrics.csv").read_text().splitlines()
    assert csv_lines[0].startswith("step,") and len(csv_lines) == 3
    for name in ("losses/policy_loss", "losses/value_loss", "losses/entropy", "losses/approx_kl"):
        assert name in rows[0]


@pytest.mark.slow
def test_stop_and_resume_matches_the_uninterrupted_run(runs):
    _, straight, split, first_part = runs
    assert [r["step"] for r in first_part] == [64]
    resumed = MetricsLog(split).rows()
    assert [r["step"] for r in resumed] == [64, 128]
    assert _without_timing(resumed) == _without_timing(MetricsLog(straight).rows())


@pytest.mark.slow
def test_track_tensorboard_writes_the_resumed_chunks_metrics(runs):
    """--track is a flag of one invocation: a resume may name it, and its event files carry
    the metrics rows that invocation logged, under their own names and steps."""
    from test_tracking import read_events
    _, _, split, _ = runs
    events = read_events(split / "tensorboard")
    row = MetricsLog(split).rows()[-1]
    assert row["step"] == 128
    assert events["losses/value_loss"] == [(128, pytest.approx(row["losses/value_loss"]))]
    assert events["charts/SPS"][0][0] == 128


@pytest.mark.slow
def test_evaluation_is_repeatable_and_checks_the_config(runs, evaluated):
    root, straight, _, _ = runs
    assert evaluate.main(["--run-dir", str(straight), "--out", str(root / "e2")] + EVAL_ARGS) == 0
    for name in ("table1.md", "table2.md", "table2.csv", "results.json"):
        assert (evaluated / name).read_text() == (root / "e2" / name).read_text()
    results = json.loads((evaluated / "results.json").read_text())
    assert results["splits"]["val"]["episodes"] == 5  # kitchen val: scenes 21-25, one each
    assert "| Kitchen |" in (evaluated / "table2.md").read_text()
    # Each episode's outcome is recorded, the same both times, and adds up to the tables.
    from gesjax import episode_records
    records = episode_records.read(evaluated / "episodes.npz")
    again = episode_records.read(root / "e2" / "episodes.npz")
    assert all(np.array_equal(records[k], again[k]) for k in episode_records.KEYS)
    assert records["scene"].tolist() == [f"kitchen_{i}" for i in range(21, 26)]
    kitchen, scenes = results["splits"]["val"]["summary"]["kitchen"], results["splits"]["val"]["per_scene"]
    for k, limit in enumerate(("1", "2", "3", "inf")):
        assert 100 * records["success"][:, k].mean() == pytest.approx(kitchen[limit]["SR"])
        assert np.mean([scenes[s][limit]["SR"] for s in scenes]) == pytest.approx(kitchen[limit]["SR"])
        assert 100 * records["spl"][:, k].astype(float).mean() == pytest.approx(kitchen[limit]["SPL"], abs=0.05)
    assert (records["steps"] >= 1).all() and (records["steps"] <= 100).all()

    other = root / "other"
    shutil.copytree(straight, other)
    config = json.loads((other / "config.json").read_text())
    config["method"] = "baseline"
    (other / "config.json").write_text(json.dumps(config))
    with pytest.raises(UserError, match="different config"):
        evaluate.main(["--run-dir", str(other), "--split", "val", "--episodes-per-scene", "1"])


@pytest.mark.slow
def test_evaluate_takes_a_compact_export_of_either_precision(runs, evaluated):
    """An export (float16 or int8) evaluates like its run: the same tables' layout, the
    export named as the checkpoint, and the same val outcomes as the full checkpoint here."""
    from gesjax.runs.policies import export_run
    root, straight, _, _ = runs
    args = EVAL_ARGS
    full = json.loads((evaluated / "results.json").read_text())["splits"]["val"]["summary"]
    for precision in ("float16", "int8"):
        export = root / f"export_{precision}"
        export_run(straight, export, precision)
        assert evaluate.main(["--run-dir", str(export), "--out", str(root / f"eval_{precision}")] + args) == 0
        results = json.loads((root / f"eval_{precision}" / "results.json").read_text())
        assert results["checkpoint"].endswith("checkpoints/params.npz")
        assert results["splits"]["val"]["episodes"] == 5
        assert results["splits"]["val"]["summary"]["kitchen"]["inf"]["SR"] == full["kitchen"]["inf"]["SR"]
    (root / "export_int8" / "checkpoints" / "params.npz").unlink()
    with pytest.raises(UserError, match="no checkpoint at .* and no export at"):
        evaluate.main(["--run-dir", str(root / "export_int8")] + args)
