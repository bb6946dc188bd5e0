"""Shared pytest setup: CPU by default (one XLA thread per xdist worker when the workers
fill the cores); tests marked ``gpu`` run only where JAX sees a GPU;
one fresh persistent compilation cache per test session, so tests that build the same
trainer or evaluator compile it once; one session directory for what tests/analysis_runs.py
makes once for every worker (this module runs in pytest-xdist's controller before it starts
the workers, which inherit both variables)."""

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
# pytest-xdist workers that fill the cores (the CI: -n 2 on 2 cores) run XLA's CPU kernels on
# one thread each: two workers each spreading their ops over both cores ran the suite slower
# (benchmarks/results/cpu/test_suite.md).
_EIGEN_FLAG = "--xla_cpu_multi_thread_eigen"
_CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
if (int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) >= _CORES
        and _EIGEN_FLAG not in os.environ.get("XLA_FLAGS", "")):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_EIGEN_FLAG}=false".strip()
os.environ.setdefault("GESJAX_CACHE_DIR", tempfile.mkdtemp(prefix="gesjax-test-jax-cache-"))
if not os.environ.get("GESJAX_TEST_SHARED_DIR"):
    os.environ["GESJAX_TEST_SHARED_DIR"] = tempfile.mkdtemp(prefix="gesjax-test-shared-")
    atexit.register(shutil.rmtree, os.environ["GESJAX_TEST_SHARED_DIR"], ignore_errors=True)

import jax  # noqa: E402
import pytest  # noqa: E402

from gesjax.experiment import enable_compilation_cache  # noqa: E402

enable_compilation_cache()


#: Committed data no test may change: hashed when the session starts and checked at its end.
_GUARDED = ("scenes_mjcf", "episodes")
_guarded_at_start: dict = {}


def _guarded_hashes() -> dict:
    import hashlib
    from gesjax import REPO_ROOT
    return {str(p.relative_to(REPO_ROOT)): hashlib.sha256(p.read_bytes()).hexdigest()
            for d in _GUARDED for p in sorted((REPO_ROOT / d).rglob("*")) if p.is_file()}


def pytest_sessionstart(session):
    if not hasattr(session.config, "workerinput"):      # the controller (or a plain run)
        _guarded_at_start.update(_guarded_hashes())


def pytest_sessionfinish(session, exitstatus):
    if hasattr(session.config, "workerinput") or not _guarded_at_start:
        return
    now = _guarded_hashes()
    changed = sorted(k for k in set(now) | set(_guarded_at_start)
                     if now.get(k) != _guarded_at_start.get(k))
    if changed:
        print(f"\nerror: the tests changed committed data: {', '.join(changed[:5])}")
        session.exitstatus = 1


def _has_gpu() -> bool:
    try:
        return any(d.platform == "gpu" for d in jax.devices())
    except RuntimeError:
        return False


#: The slowest test files (minutes each on the CI's 2 cores), handed out first: pytest-xdist's
#: ``--dist loadfile`` gives files to workers in collection order, and one of these left for
#: last would run alone while the other worker idles.
LONGEST_FIRST = ("test_seed_batch.py", "test_articulated_env.py", "test_gesture_learning_env.py",
                 "test_reproduce_script.py", "test_fault_resume.py", "test_large_batch_run.py",
                 "test_method_registry.py", "test_notebook.py")


def _file_rank(item) -> int:
    name = item.path.name
    return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)


def pytest_collection_modifyitems(config, items):
    items.sort(key=_file_rank)      # stable: every other file keeps its order
    if _has_gpu():
        return
    skip_gpu = pytest.mark.skip(reason="needs a GPU (run on the device machine)")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip_gpu)
