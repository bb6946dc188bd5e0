"""Tiny trained and untrained policies for the analysis tests, made once per test process.

``trained_referencing()`` trains with the flags of tests/test_train_end_to_end.py (the same
compiled training program, so JAX's persistent cache serves both); ``export_set(root)`` builds
a runs directory as the notebook expects (one export per method: the trained referencing
agent, and freshly initialised baseline and intervention policies of the same shapes).
"""

import atexit
import functools
import json
import shutil
import tempfile
from pathlib import Path

import jax

from gesjax import train
from gesjax.analysis.export import export_params, export_run
from gesjax.experiment import config_from_dict, policy_config
from gesjax.nn.policy import make_policy
from test_train_end_to_end import TINY

_ROOT = Path(tempfile.mkdtemp(prefix="gesjax_analysis_tests_"))
atexit.register(shutil.rmtree, _ROOT, ignore_errors=True)


@functools.cache
def trained_referencing() -> Path:
    """A run directory of a tiny referencing run (128 steps, 32x32, GRU 32)."""
    run_dir = _ROOT / "referencing_run"
    assert train.main(TINY + ["--run-dir", str(run_dir)]) == 0
    return run_dir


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
    root = _ROOT / "exports"
    export_run(run_dir, root / "referencing")
    config = json.loads((run_dir / "config.json").read_text())
    untrained_export(config, "baseline", root / "baseline", seed=1)
    untrained_export(config, "intervention", root / "intervention", seed=2)
    return root
