"""Methods and gesture kinds come from one registry: a new method is added from one file.

This module registers a ``pointing-noisy`` kind (the pointing gesture plus noise drawn once
per episode from its gesture key) and a method that shows it, then trains and evaluates that
method through the commands, as a user adding a method would.
"""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax import evaluate, train
from gesjax.gestures import reference
from gesjax.sim import METHODS, PAPER_METHODS, EnvConfig, GesThorEnv, GestureKind, Method, methods
from gesjax.sim import register_kind, register_method

NOISY = "pointing-noisy"
TINY = ["--room-type", "kitchen", "--method", NOISY, "--total-steps", "128",
        "--num-envs", "4", "--num-steps", "16", "--num-minibatches", "2",
        "--updates-per-chunk", "1", "--resolution", "32", "--gru-size", "32",
        "--eval-episodes-per-scene", "0", "--checkpoint-every", "1", "--seed", "3"]


def noisy_pointing(key, persona, spec):
    """The episode's pointing gesture plus Gaussian noise (std 0.05) fixed for the episode."""
    noise = 0.05 * jax.random.normal(jax.random.fold_in(jax.random.wrap_key_data(key), 7),
                                     (100, 95))
    return jnp.clip(reference(key, persona, spec["target"]) + noise, -1.0, 1.0)


@pytest.fixture(scope="module")
def noisy():
    """The kind and method registered for this module's tests (removed afterwards, so that
    other tests in the same process see the built-in registry)."""
    kind = register_kind(GestureKind(NOISY, noisy_pointing, clips="pointing"))
    mid = register_method(Method(NOISY, facing=NOISY, away=NOISY))
    yield kind, mid
    methods.unregister(NOISY)      # the method first: the kind is shown by it until then
    methods.unregister(NOISY)


def test_builtin_ids_and_kinds_are_those_of_the_records():
    paper = ("baseline", "referencing", "intervention", "referencing+intervention")
    assert tuple(METHODS) == paper + ("referencing-visual", "intervention-visual")
    assert tuple(PAPER_METHODS) == paper
    assert [methods.method_id(m) for m in METHODS] == [0, 1, 2, 3, 4, 5]
    assert (methods.POINTING, methods.REJECTIVE) == (1, 2)
    assert methods.kinds_shown([0, 1, 2, 3]) == (1, 2)
    away = jnp.array([True, False])
    assert [np.asarray(methods.gesture_kind(i, away)).tolist() for i in range(6)] == \
        [[0, 0], [1, 1], [2, 0], [2, 1], [1, 1], [2, 0]]


def test_unknown_methods_and_kinds_are_errors_never_fallbacks():
    with pytest.raises(ValueError, match="unknown method id 9"):
        methods.gesture_kind(9, True)
    with pytest.raises(ValueError, match="unknown method id 6"):
        methods.kinds_shown([0, 6])
    with pytest.raises(ValueError, match="unknown gesture kind id 5"):
        methods.kind_of(5)
    with pytest.raises(ValueError, match="unknown gesture kind 'waving'"):
        register_method(Method("waver", facing="waving", away=None))
    with pytest.raises(ValueError, match="already registered"):
        register_method(Method("baseline", facing=None, away=None))
    with pytest.raises(ValueError, match="unknown method"):
        EnvConfig(method="waver")
    with pytest.raises(ValueError, match="can be removed"):
        methods.unregister("referencing")


def test_a_registered_method_shows_its_kind(noisy):
    kind, mid = noisy
    assert (kind, mid) == (3, 6)
    assert METHODS[-1] == NOISY and NOISY not in PAPER_METHODS
    env = GesThorEnv(EnvConfig(room_type="kitchen", method=NOISY, resolution=32))
    assert env.kinds_shown == (kind,)
    obs, _ = jax.jit(env.reset)(jax.random.PRNGKey(0))
    spec = obs["gesture_spec"]
    assert int(spec["kind"]) == kind and float(spec["visible"]) == 1.0
    shown = np.asarray(jax.jit(env.gesture)(spec))
    persona = jax.tree.map(lambda x: x[spec["persona"]], env.personas)
    plain = np.asarray(reference(spec["key"], persona, spec["target"]))
    assert 0.01 < np.abs(shown - plain).mean() < 0.1


@pytest.mark.slow
def test_a_registered_method_trains_and_evaluates(noisy, tmp_path):
    """``--method`` takes the registered method in-process; its run evaluates by name."""
    run = tmp_path / "run"
    assert train.main(TINY + ["--run-dir", str(run)]) == 0
    assert json.loads((run / "config.json").read_text())["method"] == NOISY
    out = tmp_path / "eval"
    assert evaluate.main(["--run-dir", str(run), "--out", str(out), "--split", "val",
                          "--episodes-per-scene", "1", "--batch-size", "5"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["method"] == NOISY
    assert results["splits"]["val"]["episodes"] == 5
