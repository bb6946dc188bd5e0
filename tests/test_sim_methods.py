"""Each method regenerates exactly the gesture its spec names, and synthesizes nothing else."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.gestures import intervention, load_personas, persona_at, reference
from gesjax.scenes import load_scenes
from gesjax.sim import METHODS, EnvConfig, GesThorEnv, methods


@pytest.fixture(scope="module")
def shared():
    return load_scenes(None, names=["kitchen_21", "bathroom_22"]), load_personas("val")


def _spec(kind, persona=2):
    return {"kind": jnp.int32(kind), "visible": jnp.float32(kind != methods.NO_GESTURE),
            "persona": jnp.int32(persona), "key": jnp.asarray([7, 11], jnp.uint32),
            "target": jnp.asarray([2.0, -1.0, 0.9], jnp.float32), "gesture_id": jnp.int32(4)}


@pytest.mark.parametrize("method, kinds", [
    ("baseline", ()), ("referencing", (methods.POINTING,)),
    ("intervention", (methods.REJECTIVE,)),
    ("referencing+intervention", (methods.POINTING, methods.REJECTIVE))])
def test_gesture_matches_the_synthesizer_of_its_kind(shared, method, kinds):
    scenes, personas = shared
    env = GesThorEnv(EnvConfig(split="val", method=method, resolution=32), scenes=scenes,
                     personas=personas)
    assert methods.kinds_shown(env.method_id) == kinds
    p = persona_at(personas, 2)
    key = jnp.asarray([7, 11], jnp.uint32)
    expected = {methods.POINTING: reference(key, p, jnp.asarray([2.0, -1.0, 0.9])),
                methods.REJECTIVE: intervention(key, p, jnp.int32(4))}
    gesture = jax.jit(env.gesture)  # one compiled program for every spec (not one per op)
    for kind in kinds:
        got = gesture(_spec(kind))
        np.testing.assert_array_equal(got, expected[kind])
        assert float(jnp.abs(got).max()) > 0.1
    none = gesture(_spec(methods.NO_GESTURE))
    assert none.shape == (100, 95) and float(jnp.abs(none).max()) == 0.0
    if not kinds:  # baseline shows zeros whatever the spec says
        assert float(jnp.abs(gesture(_spec(methods.POINTING))).max()) == 0.0


def test_a_recorded_bank_stands_in_for_synthesis(shared):
    from gesjax import GESTURES_DIR
    from gesjax.gestures import load_bank

    scenes, personas = shared
    sample = str(GESTURES_DIR / "gesthor_sample.npz")
    env = GesThorEnv(EnvConfig(split="val", method="referencing", resolution=32,
                               gesture_bank=sample), scenes=scenes, personas=personas)
    # The one real recording is shown whatever the episode's geometry.
    np.testing.assert_array_equal(env.gesture(_spec(methods.POINTING)), load_bank(sample).clips[0])

    bank_path = str(GESTURES_DIR / "intervention_bank.npz")
    bank = load_bank(bank_path)
    env = GesThorEnv(EnvConfig(split="val", method="intervention", resolution=32,
                               gesture_bank=bank_path), scenes=scenes, personas=personas)
    shown = np.asarray(jax.jit(env.gesture)(_spec(methods.REJECTIVE)))
    matches = [i for i in range(len(bank.clips)) if np.array_equal(shown, bank.clips[i])]
    assert matches and all(bank.gesture_id[i] == 4 for i in matches)

    with pytest.raises(ValueError, match="no referencing clip"):
        GesThorEnv(EnvConfig(split="val", method="referencing", gesture_bank=bank_path),
                   scenes=scenes, personas=personas)
    with pytest.raises(ValueError, match="no clip for intervention id"):
        GesThorEnv(EnvConfig(split="val", method="intervention", gesture_bank=sample),
                   scenes=scenes, personas=personas)
    with pytest.raises(ValueError, match="gesture_bank: no such file"):
        EnvConfig(gesture_bank="missing.npz")


def test_recorded_pointing_picks_the_closest_direction():
    from gesjax.sim.recorded import RecordedGestures, recorded_pointing

    clips = jnp.stack([jnp.full((100, 95), v, jnp.float32) for v in (0.1, 0.2, 0.3)])
    dirs = jnp.asarray([[1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])
    rec = RecordedGestures(clips, dirs, clips[:1], jnp.zeros((10, 1), jnp.int32),
                           jnp.ones((10,), jnp.int32))
    key = jnp.asarray([1, 2], jnp.uint32)
    assert float(recorded_pointing(rec, key, jnp.asarray([0.2, 3.0, 1.0]))[0, 0]) == pytest.approx(0.2)
    assert float(recorded_pointing(rec, key, jnp.asarray([0.2, -3.0, 1.0]))[0, 0]) == pytest.approx(0.3)
    assert float(recorded_pointing(rec, key, jnp.asarray([5.0, 0.1, 0.0]))[0, 0]) == pytest.approx(0.1)


def test_an_env_of_several_methods_shows_each_env_its_own(shared):
    """batch_methods: each env keeps the method it was reset with (also across auto-reset),
    and its gesture spec and gesture equal those of an env of that method alone."""
    scenes, personas = shared
    names = ("baseline", "referencing", "intervention")
    mixed = GesThorEnv(EnvConfig(split="val", method="baseline", resolution=32, batch_methods=names),
                       scenes=scenes, personas=personas)
    assert methods.kinds_shown(mixed.cfg.batch_method_ids) == (methods.POINTING, methods.REJECTIVE)
    episode = mixed.sample_episode(jax.random.PRNGKey(3))
    # Poses facing towards and away from the target, so intervention shows and hides.
    poses = [(episode.start_xy, h) for h in range(0, 24, 3)]
    seen_kinds = set()
    for name in names:
        alone = GesThorEnv(EnvConfig(split="val", method=name, resolution=32), scenes=scenes,
                           personas=personas)
        for xy, heading in poses:
            start = mixed.start_state(episode, name)._replace(heading=jnp.int32(heading))
            assert int(start.method) == METHODS.index(name)
            got = mixed.compact_obs(start)["gesture_spec"]
            want = alone.compact_obs(alone.start_state(episode)._replace(heading=jnp.int32(heading)))["gesture_spec"]
            for k in want:
                np.testing.assert_array_equal(got[k], want[k], err_msg=f"{name} {k}")
            np.testing.assert_array_equal(mixed.gesture(got), alone.gesture(want))
            seen_kinds.add(int(got["kind"]))
    assert seen_kinds == {methods.NO_GESTURE, methods.POINTING, methods.REJECTIVE}
    # The method survives an auto-reset (the fresh episode keeps the finished one's method).
    state = mixed.start_state(episode, "intervention")
    fresh = mixed.fresh(jax.random.PRNGKey(9), state)
    assert int(fresh.method) == methods.INTERVENTION
    assert not np.array_equal(fresh.episode.gesture_key, state.episode.gesture_key)  # a new episode
    with pytest.raises(ValueError, match="'referencing\\+intervention' is not among this env's methods"):
        mixed.start_state(episode, "referencing+intervention")
    with pytest.raises(ValueError, match="batch_methods .* must include method 'referencing'"):
        EnvConfig(method="referencing", batch_methods=("baseline",))
    with pytest.raises(ValueError, match=r"unknown method\(s\) \['waving'\]"):
        EnvConfig(method="baseline", batch_methods=("baseline", "waving"))
