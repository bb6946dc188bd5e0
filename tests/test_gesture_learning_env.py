"""The learning check of issue #5 on the real environment: in one small room holding two
instances of the target category, mirror-symmetric left and right of the agent's start, the
referencing agent (shown the real synthesized pointing gesture) must beat the baseline (zero
gestures) by at least 20 points of success at the first Stop on fresh evaluation episodes.

Everything is real: GesThorEnv with MJX physics and ray-cast images, the env's own success
test, the Ges-THOR policy (tiny sizes) and the PPO trainer fed through experiment.env_fns.
Only the episode distribution is narrowed: every episode starts at the room centre facing
north (the two instances one turn to the left and one to the right), with the human standing
ahead of the agent facing it; the target instance, the persona and the gesture's randomness
vary. With ``MAX_STEPS`` steps a wrong first choice cannot be corrected, so without the
gesture the first Stop succeeds at most half of the time. One compiled trainer trains both
agents: its env holds both methods (``EnvConfig.batch_methods``) and each agent's envs start
under its own; each agent is then evaluated under its own method.
"""

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gesjax.evaluation import EpisodeEvaluator
from gesjax.experiment import env_fns
from gesjax.nn import PolicyConfig, make_policy
from gesjax.ppo import PPOConfig, RunBatch, fit, make_trainer
from gesjax.ppo.batch import split_states, stack_states
from gesjax.scenes import load_scenes
from gesjax.scenes.tiny import TWIN_SCENE_NAME, write_twin_scene
from gesjax.sim import METHODS, EnvConfig, GesThorEnv, physics
from gesjax.sim.episodes import Episode, geodesic_at

pytestmark = pytest.mark.slow  # trains until the gesture is learned

RES = 32
MAX_STEPS = 3
START_XY = (0.0, 0.0)
START_HEADING = 6                    # 90°: facing north; each instance is one turn away
HUMAN_XY = (0.0, 1.25)
HUMAN_YAW = -np.pi / 2               # facing the agent (south)
EVAL_EPISODES = 128
# The temporal gesture encoder (conv1d over the 100 frames): it trains this check in about
# half the CPU time of the flatten one. The flatten encoder (Linear 9500 -> 32) learns the task
# too, at about twice the CPU time.
POLICY_CFG = PolicyConfig(cnn_channels=(4, 8), cnn_kernels=(8, 3), cnn_strides=(4, 2), cnn_pool=2,
                          image_dim=8, target_dim=4, gesture_encoder="temporal",
                          temporal_channels=(16, 16), gesture_dim=32, pose_dim=8, gru_size=32)
# gamma 0.6: a wrong Stop is truncated at MAX_STEPS and bootstrapped with V(final_obs); a
# short horizon keeps that bootstrap from making a wrong choice look almost as good as a
# right one while the critic cannot yet read the gesture. A constant learning rate: with the
# linear decay over 45 updates the referencing agent had only reached ~0.75 (vs ~0.95).
# 35 updates are enough for the referencing agent to pass the bounds below with room; 45
# cost 30% more CPU time.
NUM_ENVS = 32
NUM_UPDATES = 35
PPO_CFG = PPOConfig(num_envs=NUM_ENVS, num_steps=8, total_steps=NUM_UPDATES * NUM_ENVS * 8,
                    num_updates_per_chunk=5, num_minibatches=2, lr=1e-3, anneal_lr=False,
                    clip_eps=0.2, gamma=0.6, ent_coef=0.02, final_value_capacity=NUM_ENVS)


class TwinRoomEnv(GesThorEnv):
    """GesThorEnv whose episodes (fresh ones at resets and auto-resets alike) all start at the
    room centre facing north, the human ahead facing the agent; the target instance, the
    persona and the gesture key are random."""

    def sample_episode(self, key) -> Episode:
        k_inst, k_pers, k_gest = jax.random.split(key, 3)
        instance = jax.random.randint(k_inst, (), 0, 2)
        start = jnp.asarray(START_XY, jnp.float32)
        return Episode(
            scene=jnp.int32(0), instance=instance,
            category=self.tables.target_category[0, instance],
            start_xy=start, start_heading=jnp.int32(START_HEADING),
            shortest_path=geodesic_at(self.tables, 0, instance, start),
            human_xy=jnp.asarray(HUMAN_XY, jnp.float32), human_yaw=jnp.float32(HUMAN_YAW),
            persona=jax.random.randint(k_pers, (), 0, self.num_personas),
            gesture_key=jax.random.bits(k_gest, (2,), jnp.uint32),
            gesture_id=jnp.int32(0))


def make_env(scenes, method: str, num_envs: int, batch_methods=None) -> TwinRoomEnv:
    return TwinRoomEnv(EnvConfig(room_type="living_room", method=method, resolution=RES,
                                 max_steps=MAX_STEPS, num_envs=num_envs, batch_methods=batch_methods,
                                 final_obs_capacity=num_envs), scenes=scenes)


AGENTS = ("referencing", "baseline")


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    out = write_twin_scene(tmp_path_factory.mktemp("twin_scene"))
    return load_scenes(None, names=[TWIN_SCENE_NAME], scenes_dir=out)


def build(scenes, policy_cfg):
    """(fns, policy, trainer, {agent: initial state}): one env of both methods; both agents
    start from the same parameters and episodes, each under its own method."""
    policy = make_policy(policy_cfg)
    fns = env_fns(make_env(scenes, "referencing", NUM_ENVS, batch_methods=AGENTS), policy)
    trainer = make_trainer(fns, policy, PPO_CFG, donate=False)
    starts = {m: trainer.init(jax.random.PRNGKey(0), {"method": METHODS.index(m)}) for m in AGENTS}
    return fns, policy, trainer, starts


@pytest.fixture(scope="module")
def setup(scenes):
    return build(scenes, POLICY_CFG)


def test_twin_room_layout_and_bad_arguments(scenes):
    from gesjax.scenes.tiny import twin_room

    pos = np.asarray(scenes.target_pos[0])
    np.testing.assert_allclose(pos[0, :2] * [-1, 1], pos[1, :2], atol=1e-6)   # mirror images
    assert pos[0, 0] < 0 < pos[1, 0] and scenes.target_category[0, 0] == scenes.target_category[0, 1]
    with pytest.raises(ValueError, match="unknown category"):
        twin_room(category="Sofa2")
    with pytest.raises(ValueError, match="multiple of 0.25"):
        twin_room(size=(3.7, 3.75))
    with pytest.raises(ValueError, match="outside"):
        twin_room(offset=(3.0, 0.0))


def test_twin_room_is_ambiguous_without_the_gesture(scenes):
    """From the start each instance is one turn away on its own side, never both in view at
    once, and the wrong side first leaves no time to reach the other within MAX_STEPS."""
    env = make_env(scenes, "referencing", 1)
    start = env.start_state(env.sample_episode(jax.random.PRNGKey(0)))
    heads = jnp.arange(physics.NUM_HEADINGS)
    ok = jax.jit(jax.vmap(jax.vmap(lambda inst, h: env.would_succeed(start._replace(
        heading=h, episode=start.episode._replace(instance=inst))), (None, 0)), (0, None)))(
        jnp.arange(2), heads)
    ok = np.asarray(ok)
    assert not (ok[0] & ok[1]).any()
    assert not ok[:, START_HEADING].any()
    assert ok[0, START_HEADING + 1] and ok[1, START_HEADING - 1]
    nearest = [min(abs(h - START_HEADING) for h in np.nonzero(ok[i])[0]) for i in range(2)]
    assert nearest == [1, 1]
    # A wrong first choice (1 turn + Stop), then 2 turns back + Stop, overruns the limit.
    assert 1 + 1 + 2 + 1 > MAX_STEPS >= 1 + 1


@pytest.mark.slow
def test_the_baseline_agent_sees_zero_gestures_in_the_same_episodes(setup):
    fns, _, _, starts = setup
    expand = jax.jit(fns.expand_obs)
    shown = np.asarray(expand(starts["referencing"].runner.obs)["gesture"])
    hidden = np.asarray(expand(starts["baseline"].runner.obs)["gesture"])
    assert np.abs(shown).max() > 0.5 and np.all(hidden == 0)
    same = lambda a, b: np.array_equal(np.asarray(a), np.asarray(b))
    episodes = [starts[m].runner.env_state.episode for m in AGENTS]
    assert all(jax.tree.leaves(jax.tree.map(same, *episodes)))


def sr1_evaluator(scenes, policy, seed: int):
    """``evaluate(params, method) -> SR at the first Stop`` on fresh episodes, each agent under
    its own method (one compiled evaluator: its env holds both methods)."""
    env = make_env(scenes, "referencing", 1, batch_methods=AGENTS)
    keys = jax.random.split(jax.random.PRNGKey(10_000 + seed), EVAL_EPISODES)
    episodes = jax.vmap(env.sample_episode)(keys)
    assert 0.3 < float(episodes.instance.mean()) < 0.7
    evaluator = EpisodeEvaluator(env, policy, episodes, seed=seed, batch_size=EVAL_EPISODES)
    return lambda params, method: float(evaluator(params, method)["success_1"].mean())


def trained_sr1(scenes, setup) -> dict:
    """{agent: eval SR@1} after training each agent of ``setup`` (see ``build``) from its start."""
    _, policy, trainer, starts = setup
    t0 = time.perf_counter()
    batch = RunBatch(trainer, [0])
    compile_s = batch.compile(stack_states([starts["referencing"]]))
    evaluate_sr1 = sr1_evaluator(scenes, policy, seed=0)
    result = {}
    for method, ts in starts.items():
        t = time.perf_counter()
        state, history = fit(batch, stack_states([ts]))
        history = [rows[0] for rows in history]
        result[method] = evaluate_sr1(split_states(state)[0].params, method)
        print(f"{method}: {time.perf_counter() - t:.0f}s, training SR@1 per chunk",
              [round(h["charts/success_1"], 2) for h in history], f"eval SR@1 {result[method]:.3f}")
    print(f"compile {compile_s:.0f}s, total {time.perf_counter() - t0:.0f}s; SR@1 referencing "
          f"{result['referencing']:.3f} baseline {result['baseline']:.3f}")
    return result


def assert_gesture_learned(result):
    assert result["referencing"] >= result["baseline"] + 0.20, result
    assert result["baseline"] <= 0.65, result   # without the gesture: a coin at best


@pytest.mark.slow
def test_referencing_beats_baseline_by_20_points_in_the_twin_room(scenes, setup):
    assert_gesture_learned(trained_sr1(scenes, setup))


@pytest.mark.slow
def test_one_rgbd_cnn_learns_the_gesture_as_well(scenes):
    """``image_encoder="rgbd"`` (one CNN over the stacked RGB-D channels) passes the same check
    (seed 0): the CPU suite's only check that this encoder learns what a gesture means."""
    assert_gesture_learned(trained_sr1(scenes, build(scenes, dataclasses.replace(
        POLICY_CFG, image_encoder="rgbd"))))
