"""scripts/reproduce_paper.py end to end on a tiny CPU budget: train two seeds together in one
jit, in two calls (resumed across the budget), evaluate the finished seeds together (one
evaluator, all three splits), and build both tables; and how seeds are split into
batches and commands."""

import importlib.util
import json
from types import SimpleNamespace

from gesjax import REPO_ROOT

TINY_TRAIN = ["--", "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
              "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32"]


def _script():
    spec = importlib.util.spec_from_file_location("reproduce_paper", REPO_ROOT / "scripts" / "reproduce_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reproduce_paper_tiny(tmp_path, monkeypatch):
    script = _script()
    calls, evaluated = [], []
    real_train, real_evaluate = script.train.main, script.evaluate.main
    monkeypatch.setattr(script.train, "main", lambda argv: calls.append(argv) or real_train(argv))

    def evaluate(argv):  # one call evaluates every finished seed (one compiled evaluator)
        evaluated.append(argv[argv.index("--run-dir") + 1])
        return real_evaluate(argv)
    monkeypatch.setattr(script.evaluate, "main", evaluate)
    common = ["--rooms", "kitchen", "--methods", "referencing", "--seeds", "1", "2",
              "--total-steps", "128", "--episodes-per-scene", "1",
              "--runs-dir", str(tmp_path / "runs"), "--results-dir", str(tmp_path / "results")]
    # The first call trains one chunk of two of both seeds in one batch and runs out of budget.
    assert script.main(common + ["--chunks-per-call", "1", "--budget-seconds", "10"] + TINY_TRAIN) == 0
    runs = [tmp_path / "runs" / f"kitchen__referencing__{s}" for s in (1, 2)]
    assert len(calls) == 1 and calls[0][calls[0].index("--seeds") + 1] == "1,2"
    for run in runs:
        assert (run / "checkpoints" / "latest.npz").is_file() and not script.run_finished(run)
        assert json.loads((run / "config.json").read_text())["seed"] == int(run.name[-1])
    assert not evaluated and not (tmp_path / "results" / "kitchen__referencing__1").exists()
    # The second call resumes both together, finishes, evaluates each and writes the tables.
    assert script.main(common + ["--chunks-per-call", "1"] + TINY_TRAIN) == 0
    assert calls[1][:2] == ["--resume", ",".join(map(str, runs))] and len(calls) == 2
    assert evaluated == [",".join(map(str, runs))] and all(script.run_finished(run) for run in runs)
    for seed in (1, 2):
        results = json.loads((tmp_path / "results" / f"kitchen__referencing__{seed}" / "results.json").read_text())
        assert set(results["splits"]) == {"train", "val", "test"} and results["train_seed"] == seed
        assert results["splits"]["test"]["episodes"] == 5
    table2 = (tmp_path / "results" / "table2.md").read_text()
    assert "| referencing | Kitchen |" in table2 and "19.2" in table2  # beside the paper's SR@1
    assert "± 0.0" in (tmp_path / "results" / "table1.md").read_text()


def test_seed_batches_and_commands(tmp_path):
    script = _script()
    assert script.seed_batches([1, 2, 3], 0) == [[1, 2, 3]]
    assert script.seed_batches([1, 2, 3], 2) == [[1, 2], [3]]
    assert script.seed_batches([1, 2, 3], 1) == [[1], [2], [3]]
    args = SimpleNamespace(chunks_per_call=0, total_steps=128, train_args=["--num-envs", "4"])
    dirs = {s: tmp_path / f"kitchen__baseline__{s}" for s in (1, 2)}
    one = script.train_command("kitchen", "baseline", [1], dirs, args)
    assert one[one.index("--seed") + 1] == "1" and one[one.index("--run-dir") + 1] == str(dirs[1])
    assert "--seeds" not in one  # --seed-batch 1: the plain single-seed command, as before
    two = script.train_command("kitchen", "baseline", [1, 2], dirs, args)
    assert two[two.index("--seeds") + 1] == "1,2"
    assert two[two.index("--run-dir") + 1] == str(tmp_path / "kitchen__baseline__{seed}")
    dirs[1].mkdir()
    (dirs[1] / "config.json").write_text("{}")
    assert script.train_command("kitchen", "baseline", [1], dirs, args) == ["--resume", str(dirs[1])]
