"""Pure pieces of the env: metrics on hand-made step sequences, the bearing test behind the
intervention method, the human's frame, and config validation."""

import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.sim import EnvConfig, human, methods, metrics


def _run(steps, shortest=1.0):
    """steps: (displacement, collided, stopped, succeeded, geodesic now) per step."""
    stats = metrics.start(shortest)
    for disp, hit, stop, win, geo in steps:
        stats = metrics.update(stats, disp, hit, stop, win, geo)
    return {k: float(v) for k, v in metrics.summary(stats).items()}


def test_spl_counts_every_segment_including_the_first_move():
    m = _run([(0.25, False, False, False, 0.75), (0.25, False, False, False, 0.5),
              (0.0, False, False, False, 0.5), (0.25, False, False, False, 0.25),
              (0.25, False, False, False, 0.0), (0.0, False, True, True, 0.0)], shortest=0.8)
    assert m["path_length"] == pytest.approx(1.0)
    assert m["spl"] == pytest.approx(0.8 / 1.0)
    assert m["success"] == m["success_1"] == m["success_2"] == m["success_3"] == 1.0
    assert m["steps"] == 6 and m["stops"] == 1 and m["collisions"] == 0
    assert m["final_geodesic"] == 0.0 and m["shortest_path"] == pytest.approx(0.8)


def test_success_within_k_stops():
    fail = (0.0, False, True, False, 0.0)
    walk = (0.25, True, False, False, 0.0)
    win = (0.0, False, True, True, 0.0)
    m = _run([fail, walk, fail, win], shortest=0.25)
    assert (m["success_1"], m["success_2"], m["success_3"], m["success"]) == (0, 0, 1, 1)
    assert m["spl_1"] == m["spl_2"] == 0.0 and m["spl_3"] == m["spl"] == pytest.approx(1.0)
    assert m["collisions"] == 1 and m["stops"] == 3
    m = _run([fail] * 4 + [win], shortest=0.0)
    assert m["success_3"] == 0.0 and m["success"] == 1.0 and m["spl"] == 1.0
    m = _run([walk, fail], shortest=2.0)
    assert m["success"] == 0.0 and m["spl"] == 0.0 and m["path_length"] == 0.25


def test_spl_uses_the_longer_of_path_and_shortest_path():
    assert float(metrics.spl(True, 2.0, 1.5)) == pytest.approx(1.0)
    assert float(metrics.spl(True, 1.0, 4.0)) == pytest.approx(0.25)
    assert float(metrics.spl(False, 1.0, 1.0)) == 0.0


def test_heading_away_uses_the_bearing_from_agent_to_target():
    agent = jnp.array([1.0, 1.0])
    target = jnp.array([1.0, 3.0])                     # due +y (bearing 90°)
    for deg, away in [(90, False), (0, False), (175, False), (181, True), (270, True),
                      (-10, True), (10, False)]:
        assert bool(methods.heading_away(agent, jnp.deg2rad(deg), target)) == away, deg
    # The reversed bearing (target to agent) would answer the opposite: guard against it.
    assert not bool(methods.heading_away(agent, jnp.deg2rad(90.0), target))


def test_methods_pick_the_gesture_kind():
    away = jnp.array([True, False])
    np.testing.assert_array_equal(methods.gesture_kind(methods.BASELINE, away), [0, 0])
    np.testing.assert_array_equal(methods.gesture_kind(methods.REFERENCING, away), [1, 1])
    np.testing.assert_array_equal(methods.gesture_kind(methods.INTERVENTION, away), [2, 0])
    np.testing.assert_array_equal(methods.gesture_kind(methods.REFERENCING_INTERVENTION, away),
                                  [2, 1])


def test_human_frame_and_pose_in_agent_frame():
    p = human.to_human_frame(jnp.array([2.0, 3.0, 0.8]), jnp.array([2.0, 1.0]), jnp.pi / 2)
    np.testing.assert_allclose(p, [2.0, 0.0, 0.8], atol=1e-6)     # straight ahead of it
    pose = human.pose_in_agent_frame(jnp.array([0.0, 2.0]), 0.0, jnp.array([0.0, 0.0]),
                                     jnp.pi / 2)
    np.testing.assert_allclose(pose, [2.0, 0.0, 0.0, -1.0], atol=1e-6)


def test_human_spots_keep_open_space():
    nav = np.zeros((1, 9, 9), bool)
    nav[0, 1:8, 1:8] = True
    mask = human.human_mask(nav, nav)
    assert mask[0, 3:6, 3:6].all() and mask.sum() == 9
    corridor = np.zeros((1, 3, 9), bool)
    corridor[0, 1] = True
    np.testing.assert_array_equal(human.human_mask(corridor, corridor), corridor)  # fallback


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="pointing"), "unknown method"),
    (dict(room_type="garage"), "unknown room type"),
    (dict(split="dev"), "unknown split"),
    (dict(resolution=16), "resolution"),
    (dict(resolution=300), "resolution"),
    (dict(num_envs=0), "num_envs"),
    (dict(max_steps=0), "max_steps"),
    (dict(persona_split="x"), "persona split"),
    (dict(physics_timestep=-1.0), "physics_timestep"),
    (dict(stop_capacity=-1), "stop_capacity"),
    (dict(cull_fraction=1.5), "cull_fraction"),
])
def test_bad_configs_are_refused_clearly(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig(**kwargs)


def test_config_types_and_defaults():
    with pytest.raises(TypeError, match="resolution"):
        EnvConfig(resolution=64.0)
    cfg = EnvConfig()
    assert (cfg.resolution, cfg.max_steps, cfg.method) == (64, 100, "referencing")
    assert cfg.personas_from == "train" and EnvConfig(split="val").personas_from == "val"
