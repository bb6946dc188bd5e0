"""Data parallel over 4 (forced host) CPU devices gives the same training as one device: on
CartPole, and on an env whose episode inputs the update encodes once per episode (the gathers,
while loops and custom gradient of ``encoded_sequence`` over sharded envs)."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.slow  # a four-device mesh compiles each trainer twice

SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {tests!r})
    import jax, numpy as np
    from jax.sharding import Mesh
    from gesjax.ppo import PPOConfig, RunBatch, fit, make_trainer

    assert jax.device_count() == 4, jax.devices()
    cfg = PPOConfig(num_envs=8, num_steps=32, total_steps=8 * 32 * 8, num_updates_per_chunk=2, num_minibatches=2,
                    lr=1e-3, clip_eps=0.2)
    if {case!r} == "cartpole":
        from cartpole import make_env
        from cartpole import make_mlp_policy
        env, policy = make_env(cfg.num_envs), make_mlp_policy(4, 2, hidden=(16,), gru_size=16, head_hidden=16)
    else:
        import test_ppo_episode_encoding as case
        env, policy = case.env_fns(num_envs=cfg.num_envs), case.policy()
    out = {{}}
    for name, mesh in (("single", None), ("sharded", Mesh(np.asarray(jax.devices()), ("envs",)))):
        batch = RunBatch(make_trainer(env, policy, cfg, mesh=mesh), [0])
        ts = batch.init()
        if mesh is not None:
            shards = ts.runner.hidden.addressable_shards
            out["hidden_shards"] = [list(s.data.shape) for s in shards]
            out["params_devices"] = len(ts.params["gru"]["w_h"].sharding.device_set)
        ts, history = fit(batch, ts, num_chunks=2)
        if mesh is not None:
            out["hidden_devices_after"] = len(ts.runner.hidden.sharding.device_set)
        out[name] = {{"metrics": [{{k: v for k, v in rows[0].items() if k != "charts/SPS"}} for rows in history],
                     "params": [np.asarray(x).ravel().tolist() for x in jax.tree.leaves(jax.device_get(ts.params))]}}
    print("RESULT" + json.dumps(out))
""")


@pytest.mark.parametrize("case,hidden", [("cartpole", 16), ("episode_encoding", 8)])
def test_four_devices_match_one_device(case, hidden):
    tests_dir = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    env["PYTHONPATH"] = os.pathsep.join([os.path.dirname(tests_dir), env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-c", SCRIPT.format(tests=tests_dir, case=case)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(l for l in proc.stdout.splitlines() if l.startswith("RESULT"))
    out = json.loads(line[len("RESULT"):])
    assert out["hidden_shards"] == [[1, 2, hidden]] * 4  # a batch of one run, its envs split over the 4 devices
    assert out["params_devices"] == 4 and out["hidden_devices_after"] == 4
    single, sharded = out["single"], out["sharded"]
    assert len(single["metrics"]) == len(sharded["metrics"]) == 2
    for a, b in zip(single["metrics"], sharded["metrics"]):
        assert a.keys() == b.keys()
        for k in a:
            assert abs(a[k] - b[k]) <= 1e-4 * (1 + abs(a[k])), (k, a[k], b[k])
    worst = max(max(abs(x - y) for x, y in zip(p, q)) for p, q in zip(single["params"], sharded["params"]))
    moved = max(max(abs(x) for x in p) for p in single["params"])
    assert worst < 1e-4 and moved > 0.1
