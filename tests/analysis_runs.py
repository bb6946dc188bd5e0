"""Tiny trained and untrained policies for the tests, made once per test session.

``trained_referencing()`` trains with the flags of tests/test_train_end_to_end.py (its
uninterrupted run; test_seed_batch's single run of seed 3); ``export_set(root)`` builds
a runs directory as the notebook expects (one export per method: the trained referencing
agent, and freshly initialised baseline and intervention policies of the same shapes).

Both live in the session's shared directory (``$GESJAX_TEST_SHARED_DIR``, set by conftest.py
before pytest-xdist starts its workers): whichever worker asks first makes them, under a file
lock, and every other worker waits for it and reads the same files. Users read them (or copy
them) and never write into them.
"""

import atexit
import fcntl
import functools
import json
import os
import shutil
import tempfile
from pathlib import Path

import jax

from gesjax import train
from gesjax.runs.export import export_params
from gesjax.runs.policies import export_run
from gesjax.experiment import config_from_dict, policy_config
from gesjax.nn.policy import make_policy
from test_train_end_to_end import TINY

if os.environ.get("GESJAX_TEST_SHARED_DIR"):
    _ROOT = Path(os.environ["GESJAX_TEST_SHARED_DIR"])
else:  # imported outside the test session: this process alone
    _ROOT = Path(tempfile.mkdtemp(prefix="gesjax_analysis_tests_"))
    atexit.register(shutil.rmtree, _ROOT, ignore_errors=True)


def _made_once(name: str, make) -> Path:
    """``_ROOT / name``, made by ``make(path)`` once per session: the first process to ask
    makes it while holding a lock; the others wait for the lock and find it done."""
    path, done = _ROOT / name, _ROOT / f".{name}.done"
    with open(_ROOT / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(path, ignore_errors=True)  # what a failed attempt left
            make(path)
            done.touch()
    return path


@functools.cache
def trained_referencing() -> Path:
    """A run directory of a tiny referencing run (128 steps, 32x32, GRU 32, seed 3)."""
    return _made_once("referencing_run", lambda run_dir: _train(TINY + ["--run-dir", str(run_dir)]))


def _train(argv):
    assert train.main(argv) == 0


def untrained_export(config: dict, method: str, out: Path, seed: int = 0) -> Path:
    """An export of freshly initialised parameters of ``config``'s shapes for ``method``."""
    config = {**config, "method": method}
    policy = make_policy(policy_config(config_from_dict(config)))
    export_params(config, jax.jit(policy.init)(jax.random.PRNGKey(seed)), out)
    return out


@functools.cache
def export_set() -> Path:
    """A runs directory with referencing/ (trained), baseline/ and intervention/ (untrained)."""
    run_dir = trained_referencing()

    def make(root):
        export_run(run_dir, root / "referencing")
        config = json.loads((run_dir / "config.json").read_text())
        untrained_export(config, "baseline", root / "baseline", seed=1)
        untrained_export(config, "intervention", root / "intervention", seed=2)

    return _made_once("exports", make)
