"""Bad input to `python -m gesjax.train` and `python -m gesjax.evaluate` fails fast and clearly,
before anything is built or written."""

import dataclasses
import json
from pathlib import Path

import pytest

from gesjax import GESTURES_DIR, errors, evaluate, train
from gesjax.errors import UserError
from gesjax.experiment import parse_train_args, resolve_defaults

README = Path(__file__).resolve().parents[1] / "README.md"
SMALL = ["--total-steps", "64", "--num-envs", "4", "--num-steps", "16"]  # one update


@pytest.mark.parametrize("argv, message", [
    (["--method", "pointing"], "--method: unknown value 'pointing'"),
    (["--room-type", "garage"], "--room-type: unknown value 'garage'"),
    (["--num-envs", "0"], "--num-envs must be >= 1"),
    (["--num-envs", "6", "--num-minibatches", "4"], "must be divisible by --num-minibatches"),
    (["--lr", "-1"], "--lr must be a finite number > 0"),
    (["--lr", "nan"], "--lr must be a finite number > 0, got nan"),
    (["--resolution", "16"], r"--resolution must lie in \[32, 224\], got 16"),
    (["--compute-dtype", "float16"], "--compute-dtype: unknown value 'float16'; expected one of"),
    (["--eval-split", "holdout"], "--eval-split: unknown value 'holdout'; expected one of"),
    (["--num-devices", "-2"], "--num-devices must be >= 0"),
    (["--gesture-encoder", "lstm"], "--gesture-encoder: unknown value 'lstm'; expected one of flatten"),
    (["--physics", "bogus"], "--physics: unknown value 'bogus'"),
    (["--cnn-impl", "winograd"], "--cnn-impl: unknown value 'winograd'; expected one of"),
    (["--image-encoder", "resnet18"], "--image-encoder: unknown value 'resnet18'; expected one of"),
    (["--ray-kernel", "cuda"], "--ray-kernel: unknown value 'cuda'; expected one of auto, xla, pallas"),
    (["--lr-scaling", "cubic"], "--lr-scaling: unknown value 'cubic'; expected one of none, sqrt, linear"),
    (["--lr-schedule", "step"], "--lr-schedule: unknown value 'step'; expected one of linear, constant, cosine"),
    (["--lr-warmup", "-1"], r"--lr-warmup must be >= 0 \(updates\), got -1"),
    (SMALL + ["--lr-warmup", "1"], r"--lr-warmup 1 is not shorter than the run's 1 update\(s\)"),
    (["--lr-reference-samples", "0"], "--lr-reference-samples must be >= 1, got 0"),
    # the CPU default's minibatch: 16 envs x 32 steps / 4 = 128 env steps, 128 x 1e308 overflows
    (["--lr", "1e308", "--lr-scaling", "linear", "--lr-reference-samples", "1"],
     r"--lr 1e\+308 with --lr-scaling linear \(128 / --lr-reference-samples 1\) gives inf: not a finite number > 0"),
    (["--clip-eps", "0"], "--clip-eps must be a finite number > 0, got 0.0"),
    (["--vf-coef", "nan"], "--vf-coef must be a finite number > 0, got nan"),
    (["--max-grad-norm", "inf"], "--max-grad-norm must be a finite number > 0, got inf"),
    (["--ent-coef", "-0.01"], "--ent-coef must be a finite number >= 0, got -0.01"),
    # 100 env steps in batches of 64: one update would train 64 and leave out 36%
    (["--total-steps", "100", "--num-envs", "4", "--num-steps", "16"],
     r"--total-steps 100 is not a multiple of one update's batch \(--num-envs 4 x --num-steps 16 = 64 env steps\): "
     r"1 update\(s\) would leave out 36% of it; give --total-steps 64 or 128"),
    (["--gesture-bank", "no/such/bank.npz"], "--gesture-bank: no such file"),
    (["--gesture-bank", str(README)], "--gesture-bank: .*README.md: not a gesture bank npz"),
    # The bank of rejective clips holds no pointing clip for referencing to show.
    (["--gesture-bank", str(GESTURES_DIR / "intervention_bank.npz"), "--method", "referencing"],
     "--gesture-bank: .*intervention_bank.npz: the method shows pointing gestures but the bank has no"),
    (["--gesture-bank", str(GESTURES_DIR / "gesthor_sample.npz"), "--method", "intervention"],
     r"--gesture-bank: .*gesthor_sample.npz: the method shows rejective gestures but the bank has no clip"),
])
def test_train_rejects_bad_flags(argv, message, tmp_path):
    with pytest.raises(UserError, match=message):
        train.main(argv + ["--run-dir", str(tmp_path / "run")])
    assert not (tmp_path / "run").exists()


def test_train_rejects_unknown_flag(capsys):
    assert errors.run(train.main, ["--totl-steps", "5"]) == 2
    assert "unrecognized arguments: --totl-steps" in capsys.readouterr().err


def test_resume_needs_a_run_with_a_checkpoint(tmp_path):
    with pytest.raises(UserError, match="--resume: .* is not a gesjax run directory"):
        train.main(["--resume", str(tmp_path)])
    (tmp_path / "config.json").write_text(json.dumps({"method": "baseline"}))
    with pytest.raises(UserError, match="no checkpoint"):
        train.main(["--resume", str(tmp_path)])


def test_train_names_a_run_dir_it_cannot_create(tmp_path):
    (tmp_path / "a_file").write_text("kept")
    with pytest.raises(UserError, match="--run-dir .*a_file: cannot create it"):
        train.main(["--run-dir", str(tmp_path / "a_file"), *SMALL])
    assert (tmp_path / "a_file").read_text() == "kept"


def test_train_refuses_to_overwrite_a_run(tmp_path):
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(UserError, match="stopped before its first checkpoint"):
        train.main(["--run-dir", str(tmp_path), *SMALL])
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "latest.npz").write_bytes(b"kept")
    with pytest.raises(UserError, match="already holds a run; use --resume"):
        train.main(["--run-dir", str(tmp_path), *SMALL])
    assert (tmp_path / "config.json").read_text() == "{}"
    assert (tmp_path / "checkpoints" / "latest.npz").read_bytes() == b"kept"


def an_export(out: Path) -> Path:
    """An export of untrained parameters of a small run's config."""
    from analysis_runs import untrained_export
    cfg = resolve_defaults(parse_train_args(SMALL + ["--run-dir", str(out)]))
    return untrained_export(dataclasses.asdict(cfg), "baseline", out)


def test_evaluate_errors(tmp_path):
    with pytest.raises(UserError, match="no checkpoint"):
        evaluate.main(["--run-dir", str(tmp_path)])
    with pytest.raises(UserError, match="no such directory"):
        evaluate.main(["--run-dir", str(tmp_path / "nope")])
    with pytest.raises(UserError, match="unknown split"):
        evaluate.main(["--run-dir", str(tmp_path), "--split", "dev"])
    with pytest.raises(UserError, match="unknown split"):
        evaluate.main(["--run-dir", str(tmp_path), "--split", ","])
    with pytest.raises(UserError, match="no such file"):
        evaluate.main(["--checkpoint", str(tmp_path / "x.npz")])
    with pytest.raises(UserError, match=r"--checkpoint .*README.md: not inside a run directory's checkpoints/"):
        evaluate.main(["--checkpoint", str(README)])
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "latest.npz").write_bytes(b"kept")
    with pytest.raises(UserError, match=r"not inside a run directory's checkpoints/ \(no .*config.json"):
        evaluate.main(["--checkpoint", str(tmp_path / "checkpoints" / "latest.npz")])
    with pytest.raises(UserError, match="--batch-size must be >= 1"):
        evaluate.main(["--run-dir", str(tmp_path), "--batch-size", "0"])
    # An output path that cannot be a directory fails before the evaluation, not after it.
    (tmp_path / "a_file").write_text("kept")
    with pytest.raises(UserError, match="--out .*a_file/eval: .*a_file is a file, not a directory"):
        evaluate.main(["--run-dir", str(an_export(tmp_path / "export")), "--out", str(tmp_path / "a_file" / "eval")])
    assert (tmp_path / "a_file").read_text() == "kept"
