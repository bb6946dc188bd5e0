"""Shared pytest setup: CPU by default; tests marked ``gpu`` run only where JAX sees a GPU;
one fresh persistent compilation cache per test session, so tests that build the same
trainer or evaluator compile it once; one session directory for what tests/analysis_runs.py
makes once for every worker (this module runs in pytest-xdist's controller before it starts
the workers, which inherit both variables)."""

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
os.environ.setdefault("GESJAX_CACHE_DIR", tempfile.mkdtemp(prefix="gesjax-test-jax-cache-"))
if not os.environ.get("GESJAX_TEST_SHARED_DIR"):
    os.environ["GESJAX_TEST_SHARED_DIR"] = tempfile.mkdtemp(prefix="gesjax-test-shared-")
    atexit.register(shutil.rmtree, os.environ["GESJAX_TEST_SHARED_DIR"], ignore_errors=True)

import jax  # noqa: E402
import pytest  # noqa: E402

from gesjax.experiment import enable_compilation_cache  # noqa: E402

enable_compilation_cache()


def _has_gpu() -> bool:
    try:
        return any(d.platform == "gpu" for d in jax.devices())
    except RuntimeError:
        return False


def pytest_collection_modifyitems(config, items):
    if _has_gpu():
        return
    skip_gpu = pytest.mark.skip(reason="needs a GPU (run on the device machine)")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip_gpu)
