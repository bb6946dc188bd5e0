"""The Ges-THOR policy: shapes over resolutions, both gesture encoders, bf16, sequence == steps."""

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.nn import PolicyConfig, init_policy, initial_hidden, make_policy
from gesjax.nn import policy as policy_mod

SMALL = PolicyConfig(cnn_channels=(4, 8), cnn_kernels=(8, 3), cnn_strides=(4, 2), cnn_pool=2, image_dim=16,
                     target_dim=8, gesture_dim=16, temporal_channels=(8, 8), pose_dim=8, gru_size=16)


TEMPORAL = dataclasses.replace(SMALL, gesture_encoder="temporal")


@pytest.fixture(scope="module")
def params():
    return {"flatten": init_policy(jax.random.PRNGKey(0), SMALL), "temporal": init_policy(jax.random.PRNGKey(0), TEMPORAL)}


@jax.jit
def _step_jit(params, h, obs, reset):
    return policy_mod.apply_step(params, SMALL, h, obs, reset)


@partial(jax.jit, static_argnums=(1, 2))
def _obs(key, lead, res):
    ks = jax.random.split(key, 6)
    return {
        "rgb": jax.random.uniform(ks[0], lead + (res, res, 3)),
        "depth": jax.random.uniform(ks[1], lead + (res, res, 1)),
        "target": jax.random.randint(ks[2], lead, 0, 38),
        "gesture": jax.random.uniform(ks[3], lead + (100, 95), minval=-1, maxval=1),
        "human_pose": jax.random.normal(ks[4], lead + (4,)),
        "collision": (jax.random.uniform(ks[5], lead) < 0.2).astype(jnp.float32),
    }


@pytest.mark.parametrize("encoder,res", [("flatten", 16), ("temporal", 40)])
def test_step_shapes_for_resolutions_and_gesture_encoders(encoder, res, params):
    cfg = dataclasses.replace(SMALL, gesture_encoder=encoder)
    step = jax.jit(lambda p, h, o, r: policy_mod.apply_step(p, cfg, h, o, r))
    h, logits, value = step(params[encoder], initial_hidden(3, cfg), _obs(jax.random.PRNGKey(1), (3,), res), jnp.ones(3, bool))
    assert h.shape == (3, 16) and logits.shape == (3, 4) and value.shape == (3,)
    assert np.all(np.isfinite(np.asarray(logits))) and float(jnp.abs(h).sum()) > 0


def test_default_config_has_the_papers_sizes():
    cfg = PolicyConfig()
    params = jax.eval_shape(lambda: init_policy(jax.random.PRNGKey(0), cfg))
    assert params["encoder"]["gesture"]["out"]["w"].shape == (9500, 512)
    assert params["encoder"]["target"]["table"].shape == (38, 32)
    assert params["gru"]["w_h"].shape == (512, 3 * 512)
    assert params["actor"][-1]["w"].shape == (512, 4) and params["critic"][-1]["w"].shape == (512, 1)
    assert cfg.min_resolution == 32
    for res in (32, 224):
        out = jax.eval_shape(lambda p, o: policy_mod.apply_step(p, cfg, initial_hidden(2, cfg), o, jnp.ones(2, bool)),
                             params, _obs(jax.random.PRNGKey(0), (2,), res))
        assert out[1].shape == (2, 4)


def test_sequence_matches_step_by_step_with_resets_and_gesture_changes_output(params):
    pol = make_policy(TEMPORAL)
    params = params["temporal"]
    t, b = 5, 3
    obs = _obs(jax.random.PRNGKey(3), (t, b), 16)
    resets = jnp.array([[1, 1, 1], [0, 1, 0], [0, 0, 0], [1, 0, 0], [0, 0, 1]], bool)
    h0 = jax.random.normal(jax.random.PRNGKey(4), (b, 16))
    sequence = jax.jit(pol.apply_sequence)
    step = jax.jit(pol.apply_step)
    h_last, logits, values = sequence(params, h0, obs, resets)
    h = h0
    for i in range(t):
        h, lg, v = step(params, h, jax.tree.map(lambda x: x[i], obs), resets[i])
        np.testing.assert_allclose(logits[i], lg, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(values[i], v, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(h_last, h, rtol=1e-5, atol=1e-6)
    # A reset makes the output independent of the previous hidden state.
    _, _, v_other = sequence(params, 5 * h0, obs, resets)
    np.testing.assert_allclose(v_other, values, rtol=1e-5, atol=1e-6)
    _, _, v_noreset = sequence(params, 5 * h0, obs, jnp.zeros_like(resets))
    assert float(jnp.abs(v_noreset - values).max()) > 1e-4
    no_gesture = dict(obs, gesture=jnp.zeros_like(obs["gesture"]))
    _, _, v_nog = sequence(params, h0, no_gesture, resets)
    assert float(jnp.abs(v_nog - values).max()) > 1e-5


def test_bfloat16_policy_is_close_to_float32(params):
    cfg16 = dataclasses.replace(SMALL, compute_dtype="bfloat16")
    params = params["flatten"]
    obs = _obs(jax.random.PRNGKey(6), (4,), 16)
    h0 = initial_hidden(4, SMALL)
    h32, _, _ = _step_jit(params, h0, obs, jnp.ones(4, bool))
    h16, _, _ = jax.jit(lambda p, h, o, r: policy_mod.apply_step(p, cfg16, h, o, r))(params, h0, obs, jnp.ones(4, bool))
    assert h16.dtype == jnp.float32
    assert 0 < float(jnp.abs(h16 - h32).max()) < 0.05


def test_bad_inputs_name_the_problem(params):
    params = params["flatten"]
    obs = _obs(jax.random.PRNGKey(1), (2,), 16)
    run = lambda o: _step_jit(params, initial_hidden(2, SMALL), o, jnp.ones(2, bool))
    with pytest.raises(KeyError, match="gesture"):
        run({k: v for k, v in obs.items() if k != "gesture"})
    with pytest.raises(ValueError, match="'rgb'.*channels-last"):
        run(dict(obs, rgb=jnp.zeros((2, 3, 16, 16))))
    with pytest.raises(ValueError, match="needs at least 16x16"):
        run(dict(obs, depth=jnp.zeros((2, 8, 8, 1))))
    with pytest.raises(ValueError, match=r"'gesture' must be \[N, 100, 95\]"):
        run(dict(obs, gesture=jnp.zeros((2, 95, 100))))
    with pytest.raises(ValueError, match="gesture_encoder"):
        PolicyConfig(gesture_encoder="lstm")


def test_features_are_the_branches_in_order_then_collision(params):
    """The encoder's features are each branch's features (encode_branch, as the learning-phase
    benchmark times them) concatenated in BRANCHES order, with the collision flag last; a
    change of one input moves only its own branch's slice."""
    enc = params["flatten"]["encoder"]
    obs = _obs(jax.random.PRNGKey(2), (3,), 16)
    parts = [policy_mod.encode_branch(enc, SMALL, obs, name) for name in policy_mod.BRANCHES]
    widths = [p.shape[1] for p in parts]
    assert widths == [SMALL.image_dim, SMALL.image_dim, SMALL.target_dim, SMALL.gesture_dim, SMALL.pose_dim]
    features = policy_mod._encode(enc, SMALL, obs)
    assert features.shape == (3, SMALL.feature_dim)
    np.testing.assert_array_equal(features, jnp.concatenate(parts + [obs["collision"][:, None]], axis=-1))
    moved = policy_mod._encode(enc, SMALL, dict(obs, human_pose=obs["human_pose"] + 1.0))
    changed = np.flatnonzero(np.any(np.asarray(moved != features), axis=0))
    start = sum(widths[:4])
    assert changed.size and changed.min() >= start and changed.max() < start + SMALL.pose_dim
    with pytest.raises(ValueError, match="unknown encoder branch 'lidar'"):
        policy_mod.encode_branch(enc, SMALL, obs, "lidar")


@pytest.mark.parametrize("encoder", ["flatten", "temporal"])
def test_a_gesture_encoded_apart_stands_in_for_the_gesture(encoder, params):
    """obs["encoded"]["gesture"] = policy.encode_input(gesture rows) gives the features of the
    gesture itself (how the learner encodes each episode's gesture once), zeros included."""
    cfg = dataclasses.replace(SMALL, gesture_encoder=encoder, centre_gestures=True)
    policy = make_policy(cfg, gesture_mean=jnp.full((100, 95), 0.1))
    enc = policy.init(jax.random.PRNGKey(4))["encoder"]
    enc["gesture"]["shown"] = jnp.linspace(-1.0, 1.0, cfg.gesture_dim)   # as if trained
    obs = _obs(jax.random.PRNGKey(3), (3,), 16)
    obs["gesture"] = obs["gesture"].at[1].set(0.0)                        # none shown
    want = policy.encode(enc, obs)
    rest = {k: v for k, v in obs.items() if k != "gesture"}
    got = policy.encode(enc, dict(rest, encoded={"gesture": policy.encode_input(enc, "gesture", obs["gesture"])}))
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    zero = policy.encode_input(enc, "gesture", jnp.zeros((1, 100, 95)))
    np.testing.assert_allclose(zero[0], policy.encode_input(enc, "gesture", obs["gesture"])[1], rtol=1e-6)
    with pytest.raises(ValueError, match="'human_pose' cannot be encoded apart"):
        policy.encode_input(enc, "human_pose", obs["human_pose"])


def test_rgbd_encoder_is_one_cnn_over_stacked_channels_with_the_same_feature_width():
    """image_encoder="rgbd": one CNN over the 4 stacked channels in place of the RGB and depth
    CNNs; the features keep their width (so the GRU is unchanged), the image slice reacts to
    both RGB and depth, and past the input layer it has one set of conv weights instead of two."""
    cfg = dataclasses.replace(SMALL, image_encoder="rgbd")
    params = init_policy(jax.random.PRNGKey(0), cfg)
    enc = params["encoder"]
    assert "rgb" not in enc and "depth" not in enc
    assert enc["rgbd"]["convs"][0]["w"].shape[-2:] == (4, SMALL.cnn_channels[0])
    assert enc["rgbd"]["out"]["w"].shape[1] == 2 * SMALL.image_dim
    obs = _obs(jax.random.PRNGKey(2), (3,), 16)
    features = policy_mod._encode(enc, cfg, obs)
    assert features.shape == (3, SMALL.feature_dim) == (3, cfg.feature_dim)
    image = slice(0, 2 * SMALL.image_dim)
    for key in ("rgb", "depth"):
        moved = policy_mod._encode(enc, cfg, dict(obs, **{key: 1.0 - obs[key]}))
        changed = np.flatnonzero(np.any(np.asarray(moved != features), axis=0))
        assert changed.size and changed.max() < image.stop, key
    direct = policy_mod._cnn(enc["rgbd"], cfg, jnp.concatenate([obs["rgb"], obs["depth"]], -1), "x", 4)
    np.testing.assert_array_equal(features[:, image], direct)
    separate = init_policy(jax.random.PRNGKey(0), SMALL)["encoder"]
    for later in range(1, len(SMALL.cnn_channels)):  # past the input layer: half the conv weights
        assert 2 * enc["rgbd"]["convs"][later]["w"].size == (separate["rgb"]["convs"][later]["w"].size
                                                              + separate["depth"]["convs"][later]["w"].size)
    h, logits, value = jax.jit(lambda p, h, o, r: policy_mod.apply_step(p, cfg, h, o, r))(
        params, initial_hidden(3, cfg), obs, jnp.ones(3, bool))
    assert logits.shape == (3, 4) and np.all(np.isfinite(np.asarray(logits)))
    with pytest.raises(ValueError, match="'depth' must be \\[N, H, W, 1\\]"):
        policy_mod._encode(enc, cfg, dict(obs, depth=obs["rgb"]))
    with pytest.raises(ValueError, match="image_encoder"):
        PolicyConfig(image_encoder="resnet")
