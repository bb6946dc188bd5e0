"""Bad input to every command, as a new user would give it: each case exits non-zero with one
line ``error: ...`` naming the problem, no traceback, and leaves every file that existed
before byte for byte as it was (nor adds one). The commands run in-process through
``errors.run`` (as ``python -m`` runs them); a few run as real subprocesses, for the exit
status and stderr a shell sees. Every case fails before anything is compiled."""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from gesjax import GESTURES_DIR, REPO_ROOT, SCENES_DIR, errors, evaluate, train
from gesjax.analysis import __main__ as analysis
from gesjax.runs.export import export_params
from gesjax.experiment import config_from_dict, parse_train_args, policy_config, resolve_defaults
from gesjax.runs.layout import CHECKPOINT_NAME
from gesjax.gestures import __main__ as gestures
from gesjax.nn.policy import make_policy
from gesjax.scenes import __main__ as scenes
from gesjax.scenes.build import build_all

BENCHMARKS = REPO_ROOT / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))  # the benchmarks import each other by module name

TINY = ["--room-type", "kitchen", "--method", "referencing", "--total-steps", "128", "--num-envs", "4",
        "--num-steps", "16", "--num-minibatches", "2", "--updates-per-chunk", "1", "--resolution", "32",
        "--gru-size", "32", "--eval-episodes-per-scene", "0", "--no-centre-gestures"]
README = REPO_ROOT / "README.md"
BANK = GESTURES_DIR / "gesthor_sample.npz"
#: Repository folders no bad input may touch, hashed beside the workspace.
WATCHED = (BENCHMARKS / "results", GESTURES_DIR, SCENES_DIR, REPO_ROOT / "episodes")


def snapshot(*roots: Path) -> dict:
    """{path: sha256 of its bytes, or 'dir'} of everything under ``roots``."""
    out = {}
    for root in roots:
        for p in sorted(root.rglob("*")):
            out[str(p)] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def copy_run(src: Path, dst: Path, config: dict | None = None, checkpoint: bytes | None = None) -> Path:
    shutil.copytree(src, dst)
    if config is not None:
        (dst / "config.json").write_text(json.dumps(config) if not isinstance(config, str) else config)
    if checkpoint is not None:
        (dst / CHECKPOINT_NAME).write_bytes(checkpoint)
    return dst


def read_only(path: Path) -> bool:
    """Make ``path`` (a dir) unwritable even for root (chattr +i), or by its mode; True when
    writing there now fails."""
    path.mkdir(parents=True, exist_ok=True)
    if subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode != 0:
        path.chmod(0o555)
    try:
        (path / ".probe").write_text("x")
    except OSError:
        return True
    (path / ".probe").unlink()
    return False


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    """A workspace: a tiny run dir (its config as gesjax.train writes it), copies of it with a
    damaged config.json or checkpoint, an export, damaged npz files, a file in the way, a
    read-only dir and a dir of someone else's files."""
    root = tmp_path_factory.mktemp("bad_input")
    cfg = resolve_defaults(parse_train_args(TINY + ["--run-dir", str(root / "run")]))
    config = dataclasses.asdict(cfg)
    run = root / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.json").write_text(json.dumps(config))
    bank = BANK.read_bytes()
    (run / CHECKPOINT_NAME).write_bytes(bank)  # never read by the cases that use it
    (run / "metrics.jsonl").write_text('{"step": 64}\n')
    copy_run(run, root / "bad_type", {**config, "num_envs": "four"})
    copy_run(run, root / "bad_value", {**config, "num_envs": 0})
    copy_run(run, root / "bad_json", "{not json")
    copy_run(run, root / "bad_list", "[1, 2]")
    copy_run(run, root / "ckpt_truncated", checkpoint=bank[:len(bank) // 2])
    copy_run(run, root / "ckpt_empty", checkpoint=b"")
    flipped = bytearray(bank)
    flipped[len(bank) // 2] ^= 0xFF
    copy_run(run, root / "ckpt_flipped", checkpoint=bytes(flipped))
    copy_run(run, root / "ckpt_foreign", checkpoint=bank)  # an npz, but a gesture bank
    policy = make_policy(policy_config(config_from_dict(config)))
    zeros = jax.tree.map(lambda s: np.zeros(s.shape, s.dtype), jax.eval_shape(policy.init, jax.random.PRNGKey(0)))
    export_params(config, zeros, root / "export")
    (root / "trunc.npz").write_bytes(bank[:len(bank) // 2])
    (root / "flipped.npz").write_bytes(bytes(flipped))
    (root / "a_file").write_text("kept")
    (root / "empty").mkdir()
    (root / "foreign").mkdir()
    (root / "foreign" / "notes.txt").write_text("someone's notes")
    (root / "cwd").mkdir()
    build_all(root / "scene_set", seed=0, room_types=("bathroom",), numbers=(2,))
    shutil.copytree(root / "scene_set", root / "cyl_set")
    xml = root / "cyl_set" / "bathroom_02.xml"
    xml.write_text(xml.read_text().replace('name="wall_00" class="solid" type="box"',
                                           'name="wall_00" class="solid" type="cylinder"', 1))
    ro_ok = read_only(root / "readonly")
    copy_run(run, root / "ro_ckpt")
    ro_ok = read_only(root / "ro_ckpt" / "checkpoints") and ro_ok
    yield root, ro_ok
    for d in (root / "readonly", root / "ro_ckpt" / "checkpoints"):
        subprocess.run(["chattr", "-i", str(d)], capture_output=True)
        d.chmod(0o755)


def bench(name: str):
    return importlib.import_module(name).main


# (id, the command's main, argv with {ws} for the workspace, what the one line must say)
CASES = [
    # ----- gesjax.scenes
    ("scenes-other-seed", scenes.main, ["build", "--out", "{ws}/scene_set", "--seed", "3", "-q"],
     "holds the scene set of seed 0; building seed 3 there would replace it"),
    ("scenes-foreign-out", scenes.main, ["build", "--out", "{ws}/foreign", "-q"],
     "holds files that are not part of a scene set .notes.txt"),
    ("scenes-out-is-file", scenes.main, ["build", "--out", "{ws}/a_file", "-q"], "a_file: exists and is not a folder"),
    ("scenes-out-nowhere", scenes.main, ["build", "--out", "{ws}/none/deeper/set", "-q"], "no such folder"),
    ("scenes-build-read-only", scenes.main, ["build", "--out", "{ws}/readonly/set", "-q"],
     "readonly: cannot write the scene set beside it"),
    ("scenes-show-read-only", scenes.main, ["show", "bathroom_02", "--out", "{ws}/readonly/m.png", "--scenes-dir",
                                            "{ws}/scene_set"], "readonly/m.png: (Permission denied|Operation not permitted)"),
    ("scenes-jobs-0", scenes.main, ["build", "--out", "{ws}/new_set", "--jobs", "0"], "--jobs must be >= 1, got 0"),
    ("scenes-seed-text", scenes.main, ["build", "--seed", "seven"], "invalid int value: 'seven'"),
    ("scenes-unknown-command", scenes.main, ["rebuild"], "invalid choice: 'rebuild'"),
    ("scenes-show-unknown", scenes.main, ["show", "kitchen_99", "--out", "{ws}/m.png", "--scenes-dir",
                                          "{ws}/scene_set"], r"unknown scene\(s\) \['kitchen_99'\]"),
    ("scenes-show-no-manifest", scenes.main, ["show", "bathroom_02", "--out", "{ws}/m.png", "--scenes-dir",
                                              "{ws}/empty"], "scene manifest not found"),
    ("scenes-show-cylinder", scenes.main, ["show", "bathroom_02", "--out", "{ws}/m.png", "--scenes-dir",
                                           "{ws}/cyl_set"], "geom 'wall_00' is a cylinder"),
    ("scenes-navigate-no-manifest", scenes.main, ["navigate", "--scenes-dir", "{ws}/foreign"],
     "scene manifest not found"),
    ("scenes-stats-episodes", scenes.main, ["stats", "--scenes-dirs", "{ws}/scene_set", "--episodes",
                                            "{ws}/a.npz", "{ws}/b.npz"], "--episodes: 2 sets for 1"),
    ("scenes-stats-no-episodes", scenes.main, ["stats", "--scenes-dirs", "{ws}/scene_set", "--episodes",
                                               "{ws}/none.npz"], "none.npz: no such episode set"),
    # ----- gesjax.train: flags
    ("train-method", train.main, ["--method", "pointing"], "--method: unknown value 'pointing'"),
    ("train-room", train.main, ["--room-type", "garage"], "--room-type: unknown value 'garage'"),
    ("train-envs-0", train.main, ["--num-envs", "0"], "--num-envs must be >= 1, got 0"),
    ("train-envs-text", train.main, ["--num-envs", "four"], "--num-envs: invalid int value: 'four'"),
    ("train-lr-nan", train.main, ["--lr", "nan"], "--lr must be a finite number > 0, got nan"),
    ("train-resolution", train.main, ["--resolution", "16"], r"--resolution must lie in \[32, 224\], got 16"),
    ("train-less-than-a-batch", train.main, ["--total-steps", "10", "--num-envs", "4", "--num-steps", "16"],
     "--total-steps 10 is less than one update's batch: --num-envs 4 x --num-steps 16 = 64 env steps"),
    ("train-seed-and-seeds", train.main, ["--seed", "5", "--seeds", "1,2"],
     "--seed 5 and --seeds 1,2: give one of them"),
    ("train-method-and-methods", train.main, ["--method", "baseline", "--methods", "baseline,referencing"],
     "--method baseline and --methods baseline,referencing: give one of them"),
    ("train-seeds-repeat", train.main, ["--seeds", "1,1"], "--seeds: duplicate seeds"),
    ("train-seeds-text", train.main, ["--seeds", "a,b"], "--seeds: expected comma-separated integers"),
    ("train-methods-unknown", train.main, ["--methods", "pointing,baseline"], r"--methods: unknown method\(s\)"),
    ("train-env-methods", train.main, ["--methods", "baseline,referencing", "--env-methods", "baseline"],
     "--env-methods baseline: lacks referencing"),
    ("train-minibatches", train.main, ["--num-envs", "6", "--num-minibatches", "4"],
     "must be divisible by --num-minibatches"),
    ("train-eval-split", train.main, ["--eval-split", "holdout"], "--eval-split: unknown value 'holdout'"),
    ("train-lr-scaling", train.main, ["--lr-scaling", "cubic"], "--lr-scaling: unknown value 'cubic'"),
    ("train-total-not-whole-updates", train.main, ["--total-steps", "100", "--num-envs", "4", "--num-steps", "16"],
     "would leave out 36% of it; give --total-steps 64 or 128"),
    ("train-lr-warmup", train.main, [*TINY, "--lr-warmup", "2", "--run-dir", "{ws}/new"],
     r"--lr-warmup 2 is not shorter than the run's 2 update\(s\)"),
    ("train-human", train.main, ["--human", "puppet"], "--human: unknown value 'puppet'"),
    ("train-visual-rigid", train.main, ["--method", "referencing-visual"],
     "method referencing-visual shows its gesture only through the articulated human: add --human articulated"),
    ("train-unknown-flag", train.main, ["--totl-steps", "5"], "unrecognized arguments: --totl-steps 5"),
    ("train-bank-missing", train.main, ["--gesture-bank", "{ws}/nope.npz"], "--gesture-bank: no such file"),
    ("train-bank-truncated", train.main, ["--gesture-bank", "{ws}/trunc.npz"],
     "--gesture-bank: .*trunc.npz: not a gesture bank npz"),
    ("train-bank-flipped", train.main, ["--gesture-bank", "{ws}/flipped.npz"],
     "--gesture-bank: .*flipped.npz: not a gesture bank npz"),
    ("train-bank-readme", train.main, ["--gesture-bank", str(README)], "--gesture-bank: .*README.md: not a gesture bank"),
    # ----- gesjax.train: run dirs
    ("train-run-dir-file", train.main, [*TINY, "--run-dir", "{ws}/a_file/run"], "--run-dir .*a_file/run: cannot create it"),
    ("train-run-dir-taken", train.main, [*TINY, "--run-dir", "{ws}/run"], "already holds a run; use --resume"),
    ("train-run-dir-read-only", train.main, [*TINY, "--run-dir", "{ws}/readonly/run"],
     "--run-dir .*readonly/run: cannot create it"),
    # ----- gesjax.train --resume
    ("resume-missing", train.main, ["--resume", "{ws}/nowhere"], "--resume: .*nowhere is not a gesjax run directory"),
    ("resume-not-a-run", train.main, ["--resume", "{ws}/empty"], "--resume: .*empty is not a gesjax run directory"),
    ("resume-fixed-flags", train.main, ["--resume", "{ws}/run", "--num-envs", "8", "--lr", "0.01"],
     r"cannot change --num-envs 8 \(the run has 4\); --lr 0.01 \(the run has 0.0003\)"),
    ("resume-resolution", train.main, ["--resume", "{ws}/run", "--resolution", "64"],
     r"cannot change --resolution 64 \(the run has 32\)"),
    ("resume-method", train.main, ["--resume", "{ws}/run", "--method", "baseline"],
     r"cannot change --method 'baseline' \(the run has 'referencing'\)"),
    ("resume-lr-schedule", train.main, ["--resume", "{ws}/run", "--lr-schedule", "cosine"],
     r"cannot change --lr-schedule 'cosine' \(the run has 'linear'\)"),
    ("resume-human", train.main, ["--resume", "{ws}/run", "--human", "articulated"],
     r"cannot change --human 'articulated' \(the run has 'rigid'\)"),
    ("resume-gru", train.main, ["--resume", "{ws}/run", "--gru-size", "64"], r"cannot change --gru-size 64"),
    ("resume-other-run-dir", train.main, ["--resume", "{ws}/run", "--run-dir", "{ws}/elsewhere"],
     r"--run-dir .*elsewhere \(a resumed run stays in"),
    ("resume-with-seeds", train.main, ["--resume", "{ws}/run", "--seeds", "1,2"], "--seeds/--methods start new runs"),
    ("resume-less-than-a-batch", train.main, ["--resume", "{ws}/run", "--total-steps", "10"],
     "--total-steps 10 is less than one update's batch"),
    ("resume-config-type", train.main, ["--resume", "{ws}/bad_type"],
     r"bad_type/config.json: num_envs is 'four'; expected int"),
    ("resume-config-value", train.main, ["--resume", "{ws}/bad_value"],
     r"bad_value/config.json: --num-envs must be >= 1, got 0"),
    ("resume-config-json", train.main, ["--resume", "{ws}/bad_json"], r"bad_json/config.json is not valid JSON"),
    ("resume-config-list", train.main, ["--resume", "{ws}/bad_list"], r"bad_list/config.json: expected a JSON object"),
    ("resume-read-only-checkpoints", train.main, ["--resume", "{ws}/ro_ckpt"],
     "--resume .*ro_ckpt/checkpoints: cannot write there"),
    ("resume-ckpt-truncated", train.main, ["--resume", "{ws}/ckpt_truncated"], "--resume: checkpoint .*corrupt"),
    ("resume-ckpt-empty", train.main, ["--resume", "{ws}/ckpt_empty"], "--resume: checkpoint .*corrupt"),
    ("resume-ckpt-flipped", train.main, ["--resume", "{ws}/ckpt_flipped"], "--resume: checkpoint .*corrupt"),
    ("resume-ckpt-foreign", train.main, ["--resume", "{ws}/ckpt_foreign"], "--resume: checkpoint .*not a gesjax checkpoint"),
    # ----- gesjax.evaluate
    ("eval-run-missing", evaluate.main, ["--run-dir", "{ws}/nowhere"], "--run-dir .*nowhere: no such directory"),
    ("eval-no-checkpoint", evaluate.main, ["--run-dir", "{ws}/empty"], "--run-dir .*empty: no checkpoint at"),
    ("eval-split", evaluate.main, ["--run-dir", "{ws}/export", "--split", "dev"], r"--split: unknown split\(s\)"),
    ("eval-max-stops", evaluate.main, ["--run-dir", "{ws}/export", "--max-stops", "5"], "--max-stops: expected some of"),
    ("eval-human", evaluate.main, ["--run-dir", "{ws}/export", "--human", "puppet"],
     "--human: unknown value 'puppet'"),
    ("eval-batch-0", evaluate.main, ["--run-dir", "{ws}/export", "--batch-size", "0"], "--batch-size must be >= 1"),
    ("eval-episodes-0", evaluate.main, ["--run-dir", "{ws}/export", "--episodes-per-scene", "0"],
     "--episodes-per-scene must be >= 1"),
    ("eval-checkpoint-missing", evaluate.main, ["--checkpoint", "{ws}/x.npz"], "--checkpoint .*x.npz: no such file"),
    ("eval-checkpoint-loose", evaluate.main, ["--checkpoint", str(README)], "not inside a run directory's checkpoints/"),
    ("eval-out-file", evaluate.main, ["--run-dir", "{ws}/export", "--out", "{ws}/a_file/eval"],
     "--out .*a_file/eval: .*a_file is a file, not a directory"),
    ("eval-out-read-only", evaluate.main, ["--run-dir", "{ws}/export", "--out", "{ws}/readonly/eval"],
     "--out .*readonly/eval: cannot write there"),
    ("eval-out-several", evaluate.main, ["--run-dir", "{ws}/export,{ws}/export", "--out", "{ws}/o"], "--out takes one run"),
    ("eval-config-type", evaluate.main, ["--run-dir", "{ws}/bad_type"], "num_envs is 'four'"),
    ("eval-no-source", evaluate.main, [], "one of the arguments --run-dir --checkpoint is required"),
    # ----- python -m gesjax.gestures
    ("gestures-no-command", gestures.main, [], "the following arguments are required: command"),
    ("gestures-import-missing", gestures.main, ["import-gesthor", "{ws}/nowhere", "--out", "{ws}/b.npz"], "nowhere"),
    ("gestures-import-read-only", gestures.main, ["import-gesthor", "{ws}/empty", "--out", "{ws}/readonly/b.npz"],
     "--out .*readonly: cannot write there"),
    ("gestures-bank-truncated", gestures.main, ["show", "bank", "--bank", "{ws}/trunc.npz", "--out", "{ws}/g.png"],
     "trunc.npz: not a gesture bank npz"),
    ("gestures-bank-readme", gestures.main, ["show", "bank", "--bank", str(README), "--out", "{ws}/g.png"],
     "README.md: not a gesture bank npz"),
    ("gestures-index", gestures.main, ["show", "bank", "--index", "99", "--out", "{ws}/g.png"], "--index 99: out of range"),
    ("gestures-persona", gestures.main, ["show", "reference", "--persona", "99", "--out", "{ws}/g.png"],
     "--persona 99: out of range"),
    ("gestures-intervention", gestures.main, ["show", "intervention", "--gesture", "10", "--out", "{ws}/g.png"],
     "--gesture 10: out of range"),
    ("gestures-target", gestures.main, ["show", "reference", "--target", "nan", "0", "1", "--out", "{ws}/g.png"],
     "must be finite"),
    ("gestures-kind", gestures.main, ["show", "dance", "--out", "{ws}/g.png"], "invalid choice: 'dance'"),
    # ----- python -m gesjax.analysis
    ("analysis-run-missing", analysis.main, ["export", "--run-dir", "{ws}/nowhere", "--out", "{ws}/x"],
     "nowhere: no such directory"),
    ("analysis-export-onto-a-run", analysis.main, ["export", "--run-dir", "{ws}/export", "--out", "{ws}/run"],
     r"--out .*run: holds checkpoints/latest.npz and 1 more, which an export never writes"),
    ("analysis-export-onto-foreign", analysis.main, ["export", "--run-dir", "{ws}/export", "--out", "{ws}/foreign"],
     "--out .*foreign: holds notes.txt, which an export never writes"),
    ("analysis-export-onto-itself", analysis.main, ["export", "--run-dir", "{ws}/export", "--out", "{ws}/export"],
     "the --run-dir it reads"),
    ("analysis-export-read-only", analysis.main, ["export", "--run-dir", "{ws}/export", "--out", "{ws}/readonly/x"],
     "--out .*readonly/x: cannot write there"),
    ("analysis-export-precision", analysis.main, ["export", "--run-dir", "{ws}/export", "--out", "{ws}/x",
                                                  "--precision", "float8"], "invalid choice: 'float8'"),
    ("analysis-probe-steps", analysis.main, ["probe", "--run-dir", "{ws}/export", "--probe-steps", "0,3",
                                             "--out", "{ws}/x"], "--probe-steps: every k must be >= 1"),
    ("analysis-batch-0", analysis.main, ["shuffle", "--run-dir", "{ws}/export", "--batch-size", "0", "--out", "{ws}/x"],
     "--batch-size must be >= 1"),
    ("analysis-evidence-foreign", analysis.main, ["evidence", "--run-dir", "{ws}/export", "--out", "{ws}/foreign"],
     "--out .*foreign: holds notes.txt, which python -m gesjax.analysis never writes"),
    ("analysis-split", analysis.main, ["evidence", "--run-dir", "{ws}/export", "--split", "dev", "--out", "{ws}/x"],
     "invalid choice: 'dev'"),
    # ----- scripts/reproduce_paper.py (argv after the script's own flags: the dirs of the workspace)
    ("reproduce-room", "reproduce", ["--rooms", "attic"], "invalid choice: 'attic'"),
    ("reproduce-episodes", "reproduce", ["--episodes-per-scene", "0"], "--episodes-per-scene must be >= 1"),
    ("reproduce-chunks", "reproduce", ["--chunks-per-call", "-1"], "--chunks-per-call must be >= 0"),
    ("reproduce-seeds", "reproduce", ["--seeds", "1", "1"], "--seeds must be distinct"),
    ("reproduce-seed-batch", "reproduce", ["--seed-batch", "-1"], "--seed-batch and --method-batch must be >= 0"),
    ("reproduce-train-flag", "reproduce", ["--", "--gesture-encoder", "lstm"], "invalid choice|unknown value 'lstm'"),
    # ----- benchmarks
    ("bench-env-envs-0", "env_throughput", ["--quick", "--num-envs", "0", "--out-dir", "{ws}/b"],
     "--num-envs: must be >= 1, got 0"),
    ("bench-env-room", "env_throughput", ["--room-type", "garage", "--out-dir", "{ws}/b"],
     "--room-type: unknown value 'garage'"),
    ("bench-env-resolution", "env_throughput", ["--resolutions", "7", "--out-dir", "{ws}/b"],
     r"--resolutions: must lie in \[32, 224\], got 7"),
    ("bench-env-humans", "env_throughput", ["--humans", "puppet", "--out-dir", "{ws}/b"],
     "--humans: unknown value 'puppet'"),
    ("bench-env-visual", "env_throughput", ["--method", "intervention-visual", "--out-dir", "{ws}/b"],
     "--method intervention-visual is only seen"),
    ("bench-gesture-batch-0", "gesture_throughput", ["--batch", "0"], "--batch: must be >= 1, got 0"),
    ("bench-train-envs-0", "train_throughput", ["--num-envs", "0", "--out", "{ws}/b"], "--num-envs: must be >= 1"),
    ("bench-train-resolution", "train_throughput", ["--resolution", "500", "--out", "{ws}/b"],
     r"--resolution: must lie in \[32, 224\], got 500"),
    ("bench-train-method", "train_throughput", ["--method", "pointing", "--out", "{ws}/b"],
     "--method: unknown value 'pointing'"),
    ("bench-learn-batch-0", "learn_breakdown", ["--batch", "0", "--out", "{ws}/b"], "--batch: must be >= 1"),
    ("bench-conv-resolution", "conv_gradients", ["--resolution", "8", "--out", "{ws}/b"], "--resolution: must lie in"),
    ("bench-ray-kernel-room", "ray_kernel_throughput", ["--room-type", "attic", "--out-dir", "{ws}/b"],
     "--room-type: unknown value 'attic'"),
    ("bench-raycast-envs-0", "raycast_throughput", ["--num-envs", "0", "--out-dir", "{ws}/b"], "--num-envs: must be >= 1"),
    ("bench-strip-split", "strip_candidates", ["--split", "dev", "--out", "{ws}/b"], "--split: unknown value 'dev'"),
    ("bench-ttq-config", "time_to_quality", ["--configs", "nosuch", "--out", "{ws}/b"],
     "--configs: unknown configuration 'nosuch'"),
    ("bench-ttq-targets", "time_to_quality", ["--targets", "35", "--out", "{ws}/b"],
     r"--targets: every target is a fraction in \(0, 1\]"),
    ("bench-ttq-train-flags", "time_to_quality", ["--configs", "odd: --num-envs 6 --num-minibatches 4",
                                                  "--out", "{ws}/b"],
     r"--configs odd: --num-envs \(6\) must be divisible by --num-minibatches \(4\)"),
    ("bench-ttq-unknown-flag", "time_to_quality", ["--totl-steps", "6", "--out", "{ws}/b"],
     "unrecognized arguments: --totl-steps 6"),
    ("bench-cost-sps", "learner_cost", ["--sps", "rgbd=fast", "--out", "{ws}/b"],
     "--sps: expected ENCODER=STEPS_PER_S such as separate=120000"),
    ("bench-program-method", "train_program_size", ["--method", "pointing", "--out", "{ws}/b"],
     "--method: unknown value 'pointing'"),
    ("bench-scene-loading-repeats", "scene_loading", ["--repeats", "0"], "--repeats: must be >= 1"),
]


def main_of(command):
    if callable(command):
        return command
    if command == "reproduce":
        spec = importlib.util.spec_from_file_location("reproduce_paper", REPO_ROOT / "scripts" / "reproduce_paper.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.main
    return bench(command)


def expand(argv, root: Path, command) -> list[str]:
    argv = [a.replace("{ws}", str(root)) for a in argv]
    if command == "reproduce":  # its own dirs inside the workspace, before any '--'
        own = ["--runs-dir", str(root / "runs"), "--results-dir", str(root / "results")]
        cut = argv.index("--") if "--" in argv else len(argv)
        argv = argv[:cut] + own + argv[cut:]
    return argv


def one_line_error(err: str, message: str) -> None:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert re.search(message, lines[0]), (message, lines[0])


@pytest.mark.parametrize("command, argv, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_fails_in_one_line_and_changes_nothing(command, argv, message, ws, capsys, monkeypatch):
    root, read_only_works = ws
    if "readonly" in " ".join(argv) + " ".join(map(str, argv)) or "ro_ckpt" in " ".join(argv):
        if not read_only_works:
            pytest.skip("no directory here is read-only for this user")
    monkeypatch.chdir(root / "cwd")  # a default output path would land (and be seen) here
    main = main_of(command)
    argv = expand(argv, root, command)
    before = snapshot(root, *WATCHED)
    capsys.readouterr()
    status = errors.run(main, argv)
    err = capsys.readouterr().err
    assert status == errors.EXIT_USER_ERROR, (status, err)
    one_line_error(err, message)
    assert snapshot(root, *WATCHED) == before


def test_the_suite_is_large_enough():
    commands = {c[1] if isinstance(c[1], str) else c[1].__module__ for c in CASES}
    assert len(CASES) >= 60 and len(commands) >= 15, (len(CASES), commands)


@pytest.mark.parametrize("argv, message", [
    ([sys.executable, "-m", "gesjax.train", "--num-envs", "0"], "--num-envs must be >= 1, got 0"),
    ([sys.executable, "-m", "gesjax.evaluate", "--run-dir", "nowhere"], "--run-dir nowhere: no such directory"),
    ([sys.executable, "-m", "gesjax.gestures", "show", "bank", "--index", "99", "--out", "g.png"],
     "--index 99: out of range"),
    ([sys.executable, str(BENCHMARKS / "gesture_throughput.py"), "--batch", "0"], "--batch: must be >= 1, got 0"),
], ids=["train", "evaluate", "gestures", "benchmark"])
def test_a_shell_sees_status_2_and_one_line(argv, message, tmp_path):
    before = snapshot(*WATCHED)
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 2, done.stderr
    one_line_error(done.stderr, message)
    assert list(tmp_path.iterdir()) == [] and snapshot(*WATCHED) == before


def test_an_unexpected_error_keeps_its_traceback(capsys):
    def broken(argv):
        raise KeyError("a bug")
    with pytest.raises(KeyError):
        errors.run(broken, [])
    assert errors.run(lambda argv: None, []) == 0
