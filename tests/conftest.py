"""Shared pytest setup: CPU by default; tests marked ``gpu`` run only where JAX sees a GPU;
one fresh persistent compilation cache per test session, so tests that build the same
trainer or evaluator compile it once."""

import os
import tempfile

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
os.environ.setdefault("GESJAX_CACHE_DIR", tempfile.mkdtemp(prefix="gesjax-test-jax-cache-"))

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
