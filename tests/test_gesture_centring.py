"""Centred gestures (``PolicyConfig.centre_gestures``, ``--centre-gestures``): the flatten
encoder's units die under Adam on raw gestures and live on centred ones.

Every gesture shares one mean pose (about 90% of its L1 mass) and varies by ~0.1 per value
across episodes. Adam moves each of the 9,500 input weights of a unit by about the learning
rate per step, so along that shared direction one step shifts the unit's pre-activation by up
to lr x 3,200 ≈ 1, more than its spread across gestures: units fall below zero for every
gesture and stop learning. Centring removes the shared part from the input and gives the
response to "a gesture is shown" its own vector.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.analysis.embedding import pointing_gestures, unit_activity
from gesjax.nn.layers import dense, dense_init
from gesjax.nn.policy import PolicyConfig, _gesture, _init_gesture
from gesjax.ppo.adam import adam_init, adam_update

pytestmark = pytest.mark.slow  # trains and compiles real policies

SMALL = dict(gesture_dim=64)


@pytest.fixture(scope="module")
def gestures():
    g, bearing, _ = pointing_gestures("train", keys_per_persona=1)
    return jnp.asarray(g), np.deg2rad(bearing)


def test_centred_encoder_is_the_raw_layer_on_the_centred_gesture_and_leaves_absent_ones(gestures):
    g = gestures[0][:8]
    mean = g.mean(axis=0)
    raw_cfg, cfg = PolicyConfig(**SMALL), PolicyConfig(centre_gestures=True, **SMALL)
    params = _init_gesture(jax.random.PRNGKey(0), cfg, mean)
    params["shown"] = jnp.linspace(-1.0, 1.0, 64)
    raw = {"out": params["out"]}
    both = jnp.concatenate([g, jnp.zeros_like(g[:2])])
    out = np.asarray(_gesture(params, cfg, both))
    w, b = np.asarray(params["out"]["w"]), np.asarray(params["out"]["b"])
    expected = np.maximum(np.asarray(g - mean).reshape(8, -1) @ w + b + np.asarray(params["shown"]), 0)
    np.testing.assert_allclose(out[:8], expected, rtol=1e-4, atol=1e-4)
    # An absent gesture (all zeros) is what the raw encoder makes of it: relu(bias).
    np.testing.assert_allclose(out[8:], np.asarray(_gesture(raw, raw_cfg, both[8:])), atol=1e-6)
    with pytest.raises(ValueError, match=r"gesture_mean must be \[100, 95\]"):
        _init_gesture(jax.random.PRNGKey(0), cfg, jnp.zeros((95, 100)))


def test_the_mean_gets_no_gradient_so_adam_never_moves_it(gestures):
    g = gestures[0][:16]
    cfg = PolicyConfig(centre_gestures=True, **SMALL)
    params = _init_gesture(jax.random.PRNGKey(1), cfg, g.mean(axis=0))
    loss = lambda p: jnp.mean(_gesture(p, cfg, g) ** 2) + jnp.mean(_gesture(p, cfg, g[:4] * 0.5))
    grads = jax.grad(loss)(params)
    assert float(jnp.abs(grads["mean"]).max()) == 0.0
    assert float(jnp.abs(grads["shown"]).max()) > 0.0
    new, _, _ = adam_update(grads, adam_init(params), params, lambda count: 3e-4)
    np.testing.assert_array_equal(np.asarray(new["mean"]), np.asarray(params["mean"]))
    assert not np.array_equal(np.asarray(new["out"]["w"]), np.asarray(params["out"]["w"]))


def fit_bearing(g, bearing, centre: bool, steps: int):
    """Adam (lr 3e-4, the paper's) on the Ges-THOR flatten encoder (9500 -> 512, ReLU) and a
    linear readout of (cos, sin) of the pointed bearing; (units alive at the start, at the end,
    final mean squared error)."""
    cfg = PolicyConfig(centre_gestures=centre)
    k_enc, k_head = jax.random.split(jax.random.PRNGKey(0))
    params = {"enc": _init_gesture(k_enc, cfg, g.mean(axis=0) if centre else None),
              "head": dense_init(k_head, cfg.gesture_dim, 2)}
    y = jnp.asarray(np.stack([np.cos(bearing), np.sin(bearing)], -1), jnp.float32)
    loss = lambda p, g, y: jnp.mean((dense(p["head"], _gesture(p["enc"], cfg, g), jnp.float32) - y) ** 2)

    @jax.jit
    def step(p, opt, g, y):
        value, grads = jax.value_and_grad(loss)(p, g, y)
        p, opt, _ = adam_update(grads, opt, p, lambda count: 3e-4)
        return p, opt, value

    alive = lambda p: unit_activity(np.asarray(_gesture(p["enc"], cfg, g)))["active_units"]
    start, opt = alive(params), adam_init(params)
    for _ in range(steps):
        params, opt, _ = step(params, opt, g, y)
    return start, alive(params), float(loss(params, g, y))


def test_adam_kills_most_units_on_raw_gestures_and_none_on_centred_ones(gestures):
    g, bearing = gestures
    raw_start, raw_end, raw_loss = fit_bearing(g, bearing, centre=False, steps=40)
    start, end, loss = fit_bearing(g, bearing, centre=True, steps=40)
    print(f"raw: {raw_start} -> {raw_end} units alive, mse {raw_loss:.4f}; "
          f"centred: {start} -> {end}, mse {loss:.4f}")
    assert raw_end < 0.5 * raw_start          # most of the raw encoder dies within 40 steps
    assert end >= 0.9 * start                 # the centred one keeps its units
    assert loss < 0.5 * raw_loss              # and reads the bearing better


def test_the_env_mean_gesture_is_the_shared_pose_of_the_gestures_it_shows():
    from gesjax.sim import EnvConfig, GesThorEnv

    env = GesThorEnv(EnvConfig(room_type="kitchen", method="referencing", resolution=32, num_envs=64))
    mean = np.asarray(env.mean_shown_gesture(jax.random.PRNGKey(0), count=128))
    again = np.asarray(env.mean_shown_gesture(jax.random.PRNGKey(0), count=128))
    other = np.asarray(env.mean_shown_gesture(jax.random.PRNGKey(1), count=128))
    assert mean.shape == (100, 95) and np.array_equal(mean, again)
    assert np.abs(mean - other).mean() < 0.2 * np.abs(mean).mean()      # a property, not a draw
    obs, _ = jax.jit(env.batch_reset)(jax.random.PRNGKey(2))           # jitted: one compile, not
    g = np.asarray(jax.jit(env.expand_obs)(obs)["gesture"])             # one per op; every env points
    assert np.abs(g.mean(axis=0)).sum() > 0.8 * np.abs(g).sum(axis=(1, 2)).mean()   # mostly shared
    assert np.abs((g - mean).mean(axis=0)).sum() < 0.2 * np.abs(g.mean(axis=0)).sum()
    baseline = GesThorEnv(EnvConfig(room_type="kitchen", method="baseline", resolution=32, num_envs=4))
    assert not np.asarray(baseline.mean_shown_gesture(jax.random.PRNGKey(0))).any()
    with pytest.raises(ValueError, match="count must be >= 1"):
        env.mean_shown_gesture(jax.random.PRNGKey(0), count=0)


def test_a_centred_run_trains_with_the_env_mean_and_names_it_in_its_record(tmp_path):
    from gesjax.experiment import TrainConfig, build_trainer, config_from_dict, resolve_defaults, run_config_record

    cfg = resolve_defaults(TrainConfig(room_type="kitchen", method="referencing", num_envs=4, num_steps=4,
                              total_steps=8, resolution=32, gru_size=8, centre_gestures=True,
                              run_dir=str(tmp_path / "run")))
    env, policy, trainer = build_trainer(cfg)
    params = jax.jit(policy.init)(jax.random.PRNGKey(0))
    np.testing.assert_array_equal(np.asarray(params["encoder"]["gesture"]["mean"]),
                                  np.asarray(env.mean_shown_gesture(jax.random.PRNGKey(0))))
    assert run_config_record(cfg)["centre_gestures"] is True
    # Runs from before the flag (no key) load as raw-gesture runs, and their records still match.
    plain = config_from_dict({k: v for k, v in vars(cfg).items() if k != "centre_gestures"})
    assert plain.centre_gestures is False and "centre_gestures" not in run_config_record(plain)
