"""`python -m gesjax.train --methods ... --seeds ...`: several methods and seeds in one vmapped
jit on a tiny CPU run (the tiny config of test_train_end_to_end) match the same runs trained
separately, resume exactly (as a batch and one run alone), stop on a NaN run keeping the last
good checkpoints, and reject bad seed and method flags clearly."""

import json
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import machine, train
from gesjax.errors import UserError
from gesjax.experiment import build_trainer, config_from_dict, parse_train_args
from gesjax.ppo.checkpoint import read_config as read_checkpoint_config
from gesjax.ppo.batch import RunBatch, check_seeds, fit
from gesjax.ppo.trainer import NonFiniteLossError, without_episode_inputs
from gesjax.runs.layout import CHECKPOINT_NAME, MetricsLog
from gesjax.runs.prepare import Run, batch_engine
from gesjax.sim import METHODS, PAPER_METHODS

pytestmark = pytest.mark.slow  # compiles batched trainers

TINY = ["--room-type", "kitchen", "--total-steps", "128",
        "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
        "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32",
        "--eval-episodes-per-scene", "0", "--checkpoint-every", "1"]
TIMING = ("charts/SPS", "time/compile_s", "time/train_start_s", "time/wall_s", "time/eval_s",  # vary run to run
          "time/eval_compile_s")


# Seeds 3 and 4: referencing seed 3 alone is analysis_runs' tiny run (TINY + --seed 3), trained
# once per session for the analysis, evaluation and end-to-end tests too.
MEMBERS = [("baseline", 3), ("baseline", 4), ("referencing", 3), ("referencing", 4)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """CLI: a batch of baseline and referencing × seeds 3, 4 stopped after one chunk and
    resumed by its base dir; referencing seed 3 trained alone (a copy of analysis_runs' run of
    these flags); baseline seed 4's dir of the stopped batch resumed alone. In process: the
    same batch uninterrupted (a RunBatch, reused by the NaN test)."""
    from analysis_runs import trained_referencing
    root = tmp_path_factory.mktemp("seeds")
    assert train.main(TINY + ["--methods", "baseline,referencing", "--seeds", "3,4",
                              "--run-dir", str(root / "split"), "--max-chunks", "1"]) == 0
    shutil.copytree(root / "split" / "baseline-seed4", root / "single4")
    assert train.main(["--resume", str(root / "split")]) == 0
    shutil.copytree(trained_referencing(), root / "single3")  # TINY + --seed 3, trained alone
    assert train.main(["--resume", str(root / "single4")]) == 0
    dirs = [root / "split" / f"{m}-seed{s}" for m, s in MEMBERS]
    runs = [Run(config_from_dict(json.loads((d / "config.json").read_text())), d) for d in dirs]
    _, _, batch = batch_engine(runs)
    ts, history = fit(batch, batch.init())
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


@pytest.mark.slow
def test_batched_runs_match_separate_runs(runs):
    """Referencing seed 3 against its own single run; baseline seed 4 against its batch
    checkpoint resumed alone (a plain baseline env, which synthesizes no gesture)."""
    root = runs[0]
    for member, single in (("referencing-seed3", "single3"), ("baseline-seed4", "single4")):
        _assert_rows(_rows(root / "split" / member), _rows(root / single))
        got, want = _arrays(root / "split" / member), _arrays(root / single)
        assert got.keys() == want.keys()
        for k in want:
            np.testing.assert_allclose(got[k], want[k], rtol=1e-4, atol=1e-6, err_msg=k)
    # The runs really differ: seeds, and methods with one seed (a batch that ran one member
    # several times, or showed every member the same gestures, would fail here).
    loss = {d: _rows(root / "split" / d)[0]["losses/loss"] for d in
            ("baseline-seed3", "baseline-seed4", "referencing-seed3", "referencing-seed4")}
    assert len(set(loss.values())) == 4, loss


@pytest.mark.slow
def test_each_run_writes_an_ordinary_run_dir(runs):
    root = runs[0]
    assert sorted(p.name for p in (root / "split").iterdir()) == [f"{m}-seed{s}" for m, s in MEMBERS]
    for method, seed in MEMBERS:
        run = root / "split" / f"{method}-seed{seed}"
        config = json.loads((run / "config.json").read_text())
        assert (config["method"], config["seed"], config["seeds"], config["methods"],
                config["run_dir"]) == (method, seed, "", "", str(run))
        assert [r["step"] for r in MetricsLog(run).rows()] == [64, 128]
        assert (run / "metrics.csv").read_text().splitlines()[0].startswith("step,")
        # Each checkpoint records its own method (so the run resumes or evaluates alone).
        assert read_checkpoint_config(str(run / CHECKPOINT_NAME))["method"] == method


@pytest.mark.slow
def test_resume_of_a_batch_matches_the_uninterrupted_batch(runs):
    root, batch, ts, history = runs
    for i, (method, seed) in enumerate(MEMBERS):
        run = root / "split" / f"{method}-seed{seed}"
        _assert_rows(_rows(run), _in_process(history, i), exact=True)
        saved = _arrays(run)
        one = batch.split(ts)[i]
        # The whole state but the episode inputs (the gestures), which a load remakes.
        stored = jax.tree_util.tree_flatten_with_path(without_episode_inputs(one))[0]
        assert sorted(saved) == sorted(jax.tree_util.keystr(path) for path, _ in stored)
        for path, leaf in stored:
            np.testing.assert_array_equal(saved[jax.tree_util.keystr(path)], leaf)
        # Every env of the member runs under its own method.
        assert set(np.asarray(one.runner.env_state.method).tolist()) == {METHODS.index(method)}


@pytest.mark.slow
def test_a_nan_seed_stops_the_batch_and_keeps_the_checkpoints(runs, tmp_path):
    root, batch, _, _ = runs
    paths = [str(tmp_path / f"{m}-seed{s}.npz") for m, s in MEMBERS]
    for (m, s), p in zip(MEMBERS, paths):
        shutil.copy(root / "split" / f"{m}-seed{s}" / CHECKPOINT_NAME, p)
    before = [open(p, "rb").read() for p in paths]
    ts = batch.load(paths)
    assert ts.update.tolist() == [2, 2, 2, 2]
    leaves = jax.tree.leaves(ts.params)
    bad = jax.tree.unflatten(jax.tree.structure(ts.params), [leaves[0].at[1].set(jnp.nan)] + leaves[1:])
    with pytest.raises(NonFiniteLossError, match=r"non-finite baseline seed 4 .*last good checkpoints kept at"):
        fit(batch, ts._replace(params=bad), num_chunks=1, checkpoint_paths=paths)
    assert [open(p, "rb").read() for p in paths] == before


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "1,2,1"], r"--seeds: duplicate seeds \[1\]"),
    (["--seeds", "1,two"], "--seeds: expected comma-separated integers"),
    (["--seeds", "1,,2"], "--seeds: expected comma-separated integers"),
    (["--seeds", "1,2", "--num-devices", "2"], "--seeds .* cannot be combined with --num-devices"),
    (["--seeds", "1,2", "--distributed"], "--seeds .* cannot be combined with --num-devices > 1 or --distributed"),
    (["--methods", "baseline,pointing"], r"--methods: unknown method\(s\) \['pointing'\]"),
    (["--methods", "baseline,baseline"], r"--methods: duplicate method\(s\) \['baseline'\]"),
    (["--methods", "baseline,referencing", "--num-devices", "2"], "--methods .* cannot be combined"),
    (["--methods", "baseline,referencing", "--seeds", "1,2", "--run-dir", "x/{seed}"],
     r"needs \{method\} in the pattern"),
])
def test_bad_seed_flags_fail_before_anything_is_written(argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError, match=message):
        train.main(argv + ([] if "--run-dir" in argv else ["--run-dir", str(tmp_path / "run")]))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_seed_batch_rejects_bad_seeds_and_a_mesh(runs):
    root = runs[0]
    with pytest.raises(ValueError, match=r"duplicate seeds \[3\]"):
        check_seeds([3, 4, 3])
    with pytest.raises(ValueError, match="seeds must be integers, got 1.5"):
        check_seeds([1, 1.5])
    with pytest.raises(ValueError, match="at least one seed"):
        check_seeds([])
    cfg = config_from_dict(json.loads((root / "single3" / "config.json").read_text()))
    mesh = jax.sharding.Mesh(np.array(jax.devices()[:1]), ("envs",))
    _, _, trainer = build_trainer(cfg, mesh=mesh)
    with pytest.raises(ValueError, match="cannot batch runs of a Trainer with a mesh"):
        RunBatch(trainer, [1, 2])
    assert RunBatch(trainer, [1]).size == 1  # one run may be sharded
    plain = runs[1].trainer
    with pytest.raises(ValueError, match=r"1 env_args for 2 seeds \[1, 2\]"):
        RunBatch(plain, [1, 2], env_args=[{"method": 0}])
    with pytest.raises(ValueError, match="members of a seed batch must be distinct"):
        RunBatch(plain, [1, 1], env_args=[{"method": 0}] * 2)


@pytest.mark.slow
def test_group_resume_refuses_mixed_runs(runs, tmp_path):
    root = runs[0]
    with pytest.raises(UserError, match="--seeds/--methods start new runs"):
        train.main(["--resume", str(root / "split"), "--seeds", "1,2"])
    with pytest.raises(UserError, match="repeat a method and seed"):
        train.main(["--resume", f"{root / 'split' / 'referencing-seed3'},{root / 'single3'}"])
    other = tmp_path / "other"
    shutil.copytree(root / "single4", other)
    config = json.loads((other / "config.json").read_text())
    config["lr"] = 1e-3
    (other / "config.json").write_text(json.dumps(config))
    with pytest.raises(UserError, match="differ in lr"):
        train.main(["--resume", f"{root / 'single3'},{other}"])


def _lowered_batch(methods, env_methods="", abstract=False):
    """The text of the compiled-chunk program of a batch of ``methods`` (seed 1 each), lowered
    for a fresh stacked state or (``abstract``) for its shapes alone (``jax.eval_shape``: no
    init to compile and run; the same text)."""
    import dataclasses
    from gesjax.experiment import resolve_defaults
    cfg = resolve_defaults(parse_train_args(TINY + (["--env-methods", env_methods] if env_methods else [])))
    runs = [Run(dataclasses.replace(cfg, method=m), Path(f"unused-{m}")) for m in methods]
    _, _, batch = batch_engine(runs)
    return batch._chunk.lower(jax.eval_shape(batch.init) if abstract else batch.init()).as_text()


@pytest.mark.slow
def test_batches_naming_one_env_methods_set_compile_to_one_program(monkeypatch):
    """--env-methods widens what the env carries: two batches of different methods are then one
    program (what lets a compilation cache carried between device commands skip the compile);
    without it they are two, and a set that lacks a trained method is refused by name.
    Images are cast without strip culling, as on a GPU (where the cache is carried): with it,
    a second lowering in the same process numbers a few helper functions differently."""
    monkeypatch.setattr(machine, "cull_fraction", lambda resolution: 0.0)
    every = ",".join(PAPER_METHODS)
    # The first lowered for a real state, the others for its shapes: an abstract lowering that
    # differed from a real one would fail the equality, so the inequality cannot pass by it.
    first = _lowered_batch(["baseline", "referencing"], every)
    assert first == _lowered_batch(["intervention", "referencing+intervention"], every, abstract=True)
    assert first != _lowered_batch(["baseline", "referencing"], abstract=True)
    with pytest.raises(UserError, match="--env-methods baseline: lacks referencing"):
        train.main(TINY + ["--methods", "baseline,referencing", "--env-methods", "baseline"])
