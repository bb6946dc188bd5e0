"""A training run SIGKILLed at five random points (one in the middle of a checkpoint save),
resumed after each, ends bit for bit where the uninterrupted run ends, and the next start
removes the temporary file the killed save left."""

import json
import os
import random
import signal
import subprocess
import sys

import numpy as np
import pytest

from gesjax.ppo.checkpoint import TMP_PREFIX

UPDATES = 6
TINY = ["--room-type", "kitchen", "--method", "referencing", "--total-steps", str(64 * UPDATES),
        "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2", "--updates-per-chunk", "1",
        "--resolution", "32", "--gru-size", "32", "--eval-episodes-per-scene", "0", "--checkpoint-every", "1",
        "--no-centre-gestures", "--seed", "4"]

#: Runs gesjax.train (argv: sys.argv[1:]) and SIGKILLs itself at $KILL_AT ("update:phase"):
#: "before" the chunk that starts at that update, "after" the chunk that ends there (before
#: its save), or "save" inside its save, once the temporary file is written and before it
#: replaces the checkpoint.
DRIVER = """
import os, signal, sys
import numpy as np
from gesjax import errors, train
from gesjax.ppo.batch import RunBatch, done_updates
update, phase = os.environ["KILL_AT"].split(":")
update = int(update)
die = lambda: os.kill(os.getpid(), signal.SIGKILL)
run_chunk, savez = RunBatch.run_chunk, np.savez
def chunk(self, ts):
    if phase == "before" and done_updates(ts) == update:
        die()
    ts, metrics = run_chunk(self, ts)
    if phase == "after" and done_updates(ts) == update:
        die()
    return ts, metrics
def save(f, **arrays):
    savez(f, **arrays)
    if phase == "save" and int(arrays[".update"]) == update:
        f.flush()
        die()
RunBatch.run_chunk, np.savez = chunk, save
sys.exit(errors.run(train.main, sys.argv[1:]))
"""
ORDER = {"after": 0, "save": 1, "before": 2}


def kill_points(seed: int = 0) -> list[str]:
    """Four random points of the host loop after the first checkpoint and one in a save, in
    the order a run reaches them."""
    rng = random.Random(seed)
    loop = rng.sample([(u, p) for u in range(2, UPDATES) for p in ("before", "after")], 4)
    points = loop + [(rng.randrange(2, UPDATES), "save")]
    return [f"{u}:{p}" for u, p in sorted(set(points), key=lambda x: (x[0], ORDER[x[1]]))]


def run(argv, kill_at="0:none"):
    env = {**os.environ, "KILL_AT": kill_at, "JAX_PLATFORMS": "cpu", "PYTHONUNBUFFERED": "1"}
    return subprocess.run([sys.executable, "-c", DRIVER, *argv], capture_output=True, text=True, env=env,
                          timeout=900)


def arrays(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def temporaries(run_dir):
    """The names of the temporary files of unfinished writes under ``run_dir``."""
    return sorted(p.name for p in run_dir.rglob("*") if p.is_file() and p.name.startswith((TMP_PREFIX, ".")))


@pytest.mark.slow
def test_sigkill_at_five_points_then_resume_is_bit_exact(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    done = run(TINY + ["--run-dir", str(straight)])
    assert done.returncode == 0, done.stderr
    points = kill_points()
    assert len(points) == 5 and any(p.endswith(":save") for p in points)
    argv, left = TINY + ["--run-dir", str(killed)], []
    for point in points + [None]:  # None: the last start, left to finish
        result = run(argv, point or "0:none")
        assert result.returncode == (0 if point is None else -signal.SIGKILL), (point, result.stderr)
        if left:  # the start after a killed save removed its temporary file, and said so
            assert f"removed {killed / 'checkpoints' / left[0]}" in result.stdout, result.stdout
        left = temporaries(killed)
        assert left == [] if point is None or not point.endswith(":save") else len(left) == 1, (point, left)
        argv = ["--resume", str(killed)]
    a, b = arrays(straight / "checkpoints" / "latest.npz"), arrays(killed / "checkpoints" / "latest.npz")
    assert a.keys() == b.keys() and int(b[".update"]) == UPDATES
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    steps = lambda d: [json.loads(line)["step"] for line in (d / "metrics.jsonl").read_text().splitlines()]
    assert steps(killed) == steps(straight) == [64 * u for u in range(1, UPDATES + 1)]
