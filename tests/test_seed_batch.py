"""`python -m gesjax.train --seeds`: several seeds in one vmapped jit on a tiny CPU run (the
tiny config of test_train_end_to_end) match the same seeds trained separately, resume exactly (as a batch and one seed alone), stop on a
NaN seed keeping the last good checkpoints, and reject bad seed flags clearly."""

import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import train
from gesjax.experiment import CHECKPOINT_NAME, build_trainer, config_from_dict
from gesjax.ppo.seeds import SeedBatch, check_seeds
from gesjax.ppo.trainer import NonFiniteLossError
from gesjax.runs import MetricsLog

TINY = ["--room-type", "kitchen", "--method", "referencing", "--total-steps", "128",
        "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
        "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32",
        "--eval-episodes-per-scene", "0", "--checkpoint-every", "1"]
TIMING = ("charts/SPS", "time/compile_s")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """CLI: a batch of seeds 1, 2 stopped after one chunk and resumed by its base dir; seed 1
    trained alone; seed 2's dir of the stopped batch resumed alone. In process: the same batch
    uninterrupted (a SeedBatch, reused by the NaN test)."""
    root = tmp_path_factory.mktemp("seeds")
    assert train.main(TINY + ["--seeds", "1,2", "--run-dir", str(root / "split"), "--max-chunks", "1"]) == 0
    shutil.copytree(root / "split" / "seed2", root / "single2")
    assert train.main(["--resume", str(root / "split")]) == 0
    assert train.main(TINY + ["--seed", "1", "--run-dir", str(root / "single1")]) == 0
    assert train.main(["--resume", str(root / "single2")]) == 0
    cfg = config_from_dict(json.loads((root / "single1" / "config.json").read_text()))
    batch = SeedBatch(build_trainer(cfg)[2], [1, 2])
    ts, history = batch.train(batch.init())
    return root, batch, jax.device_get(ts), history


def _value(v):
    return float("nan") if v == "nan" else v


def _rows(run_dir):
    return [{k: _value(v) for k, v in r.items() if k not in TIMING and k != "step"}
            for r in MetricsLog(run_dir).rows()]


def _assert_rows(got, want, exact=False):
    assert len(got) == len(want) == 2
    for g, w in zip(got, want):
        assert g.keys() == w.keys()
        for k in w:
            if exact:
                np.testing.assert_array_equal(g[k], w[k], err_msg=k)
            else:
                np.testing.assert_allclose(g[k], w[k], rtol=1e-4, atol=1e-6, err_msg=k)


def _arrays(run_dir):
    with np.load(run_dir / CHECKPOINT_NAME) as data:
        return {k: data[k] for k in data.files if k != "__config__"}


def _in_process(history, i):
    return [{k: v for k, v in chunk[i].items() if k not in TIMING} for chunk in history]


def test_batched_seeds_match_separate_runs(runs):
    """Seed 1 against its own single run; seed 2 against its batch checkpoint resumed alone."""
    root = runs[0]
    for seed in (1, 2):
        _assert_rows(_rows(root / "split" / f"seed{seed}"), _rows(root / f"single{seed}"))
        got, want = _arrays(root / "split" / f"seed{seed}"), _arrays(root / f"single{seed}")
        assert got.keys() == want.keys()
        for k in want:
            np.testing.assert_allclose(got[k], want[k], rtol=1e-4, atol=1e-6, err_msg=k)
    # The two seeds really differ (a batch that ran one seed twice would fail here).
    assert _rows(root / "single1")[0]["losses/loss"] != _rows(root / "single2")[0]["losses/loss"]


def test_each_seed_writes_an_ordinary_run_dir(runs):
    root = runs[0]
    assert sorted(p.name for p in (root / "split").iterdir()) == ["seed1", "seed2"]
    for seed in (1, 2):
        run = root / "split" / f"seed{seed}"
        config = json.loads((run / "config.json").read_text())
        assert (config["seed"], config["seeds"], config["run_dir"]) == (seed, "", str(run))
        assert [r["step"] for r in MetricsLog(run).rows()] == [64, 128]
        assert (run / "metrics.csv").read_text().splitlines()[0].startswith("step,")


def test_resume_of_a_batch_matches_the_uninterrupted_batch(runs):
    root, batch, ts, history = runs
    for i, seed in enumerate((1, 2)):
        _assert_rows(_rows(root / "split" / f"seed{seed}"), _in_process(history, i), exact=True)
        saved = _arrays(root / "split" / f"seed{seed}")
        one = batch.split(ts)[i]
        for path, leaf in jax.tree_util.tree_flatten_with_path(one)[0]:
            np.testing.assert_array_equal(saved[jax.tree_util.keystr(path)], leaf)


def test_a_nan_seed_stops_the_batch_and_keeps_the_checkpoints(runs, tmp_path):
    root, batch, _, _ = runs
    paths = [str(tmp_path / f"seed{s}.npz") for s in (1, 2)]
    for s, p in zip((1, 2), paths):
        shutil.copy(root / "split" / f"seed{s}" / CHECKPOINT_NAME, p)
    before = [open(p, "rb").read() for p in paths]
    ts = batch.load(paths)
    assert ts.update.tolist() == [2, 2]
    leaves = jax.tree.leaves(ts.params)
    bad = jax.tree.unflatten(jax.tree.structure(ts.params), [leaves[0].at[1].set(jnp.nan)] + leaves[1:])
    with pytest.raises(NonFiniteLossError, match=r"non-finite seed 2 .*last good checkpoints kept at"):
        batch.train(ts._replace(params=bad), num_chunks=1, checkpoint_paths=paths)
    assert [open(p, "rb").read() for p in paths] == before


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "1,2,1"], r"--seeds: duplicate seeds \[1\]"),
    (["--seeds", "1,two"], "--seeds: expected comma-separated integers"),
    (["--seeds", "1,,2"], "--seeds: expected comma-separated integers"),
    (["--seeds", "1,2", "--num-devices", "2"], "--seeds .* cannot be combined with --num-devices"),
    (["--seeds", "1,2", "--distributed"], "--seeds .* cannot be combined with --num-devices > 1 or --distributed"),
])
def test_bad_seed_flags_fail_before_anything_is_written(argv, message, tmp_path):
    with pytest.raises(SystemExit, match=message):
        train.main(argv + ["--run-dir", str(tmp_path / "run")])
    assert not (tmp_path / "run").exists()


def test_seed_batch_rejects_bad_seeds_and_a_mesh(runs):
    root = runs[0]
    with pytest.raises(ValueError, match=r"duplicate seeds \[3\]"):
        check_seeds([3, 4, 3])
    with pytest.raises(ValueError, match="seeds must be integers, got 1.5"):
        check_seeds([1, 1.5])
    with pytest.raises(ValueError, match="at least one seed"):
        check_seeds([])
    cfg = config_from_dict(json.loads((root / "single1" / "config.json").read_text()))
    mesh = jax.sharding.Mesh(np.array(jax.devices()[:1]), ("envs",))
    _, _, trainer = build_trainer(cfg, mesh=mesh)
    with pytest.raises(ValueError, match="cannot batch seeds of a Trainer with a mesh"):
        SeedBatch(trainer, [1, 2])


def test_group_resume_refuses_mixed_runs(runs, tmp_path):
    root = runs[0]
    with pytest.raises(SystemExit, match="--seeds starts new runs"):
        train.main(["--resume", str(root / "split"), "--seeds", "1,2"])
    with pytest.raises(SystemExit, match="repeat a seed"):
        train.main(["--resume", f"{root / 'split' / 'seed1'},{root / 'single1'}"])
    other = tmp_path / "other"
    shutil.copytree(root / "single2", other)
    config = json.loads((other / "config.json").read_text())
    config["lr"] = 1e-3
    (other / "config.json").write_text(json.dumps(config))
    with pytest.raises(SystemExit, match="differ in lr"):
        train.main(["--resume", f"{root / 'single1'},{other}"])
