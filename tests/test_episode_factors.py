"""Episode factors (gesjax.analysis.episode_factors): the facts of the saved episodes, checked
against independent computations, and the stratified gains on hand-made records with known
outcomes."""

import math

import numpy as np
import pytest

from gesjax import episode_records
from gesjax.analysis import episode_factors
from gesjax.evaluation import first_per_scene
from gesjax.scenes import load_scenes
from gesjax.sim.eval_sets import load_eval_set, path_for


@pytest.mark.parametrize("room", ["living_room", "bathroom"])
def test_factors_of_the_saved_test_episodes(room):
    f = episode_factors.episode_factors("test", room, 250)
    scenes = load_scenes("test", room)
    ep = first_per_scene(load_eval_set(path_for("test"), scenes), 250)
    assert len(f["scene"]) == 1250 and set(f["scene"]) == set(scenes.names)
    np.testing.assert_array_equal(f["shortest_path"], np.asarray(ep.shortest_path))
    # Independently: count instances by category per scene, and the bearing by atan2.
    cats, valid, pos = (np.asarray(a) for a in (scenes.target_category, scenes.target_valid, scenes.target_pos))
    for i in range(0, 1250, 7):
        s, k = int(ep.scene[i]), int(ep.instance[i])
        same = sum(1 for j in range(cats.shape[1]) if valid[s, j] and cats[s, j] == cats[s, k])
        assert f["distractor"][i] == (same >= 2)
        dx, dy = pos[s, k, :2] - np.asarray(ep.start_xy[i])
        gap = (math.degrees(math.atan2(dy, dx)) - 15 * int(ep.start_heading[i]) + 180) % 360 - 180
        if abs(abs(gap) - 90) > 1e-3:
            assert f["starts_away"][i] == (abs(gap) > 90), (i, gap)
    # Both values of both factors occur, in plausible shares.
    assert 0.3 < f["starts_away"].mean() < 0.7 and 0.05 < f["distractor"].mean() < 0.9
    # Fewer episodes per scene: the first ones of each scene, as the evaluator takes them.
    few = episode_factors.episode_factors("test", room, 3)
    assert len(few["scene"]) == 15
    np.testing.assert_array_equal(few["starts_away"], f["starts_away"][np.isin(np.arange(1250) % 250, [0, 1, 2])])


def _records(success_1, scene, shortest):
    n = len(success_1)
    success = np.zeros((n, 4), np.uint8)
    success[:, 0] = success_1
    return {"split": np.array(["val"] * 2 + ["test"] * n), "scene": np.concatenate([["a", "a"], scene]),
            "success": np.concatenate([np.ones((2, 4), np.uint8), success]),
            "spl": np.zeros((n + 2, 4), np.float16), "shortest_path": np.concatenate([[9.0, 9.0], shortest]),
            "path_length": np.zeros(n + 2, np.float32), "final_geodesic": np.zeros(n + 2, np.float32),
            "collisions": np.zeros(n + 2, np.int16), "stops": np.zeros(n + 2, np.int16),
            "steps": np.zeros(n + 2, np.int16)}


def test_stratified_gains_on_known_outcomes():
    # Eight test episodes: the first four start away, episodes 0, 1, 4, 5 have a distractor.
    scene = np.array(["s1"] * 4 + ["s2"] * 4)
    shortest = np.arange(8, dtype=np.float32)
    factors = {"scene": scene, "shortest_path": shortest,
               "starts_away": np.array([1, 1, 1, 1, 0, 0, 0, 0], bool),
               "distractor": np.array([1, 1, 0, 0, 1, 1, 0, 0], bool)}
    base = [0, 0, 0, 0, 1, 0, 1, 0]
    records = {("baseline", 1): _records(base, scene, shortest),
               ("baseline", 2): _records([0, 0, 0, 0, 1, 1, 1, 1], scene, shortest),
               # seed 1: succeeds in every away episode; seed 2 exists for this method only
               ("intervention", 1): _records([1, 1, 1, 1, 1, 0, 1, 0], scene, shortest),
               ("intervention", 3): _records([1] * 8, scene, shortest)}
    rows = {r["stratum"]: r for r in episode_factors.stratified_gains(records, factors, "test")}
    assert list(rows) == ["all", "distractor: yes", "distractor: no", "starts_away: yes", "starts_away: no"]
    assert rows["all"]["episodes"] == 8 and rows["starts_away: yes"]["share"] == 0.5
    assert rows["all"]["baseline_SR@1"] == pytest.approx((25 + 50) / 2)       # mean over both seeds
    assert rows["starts_away: no"]["baseline_SR@1"] == pytest.approx((50 + 100) / 2)
    gain = {k: r["gains"]["intervention"] for k, r in rows.items()}
    assert all(g["seeds"] == [1] for g in gain.values())                      # seeds both have
    assert gain["starts_away: yes"]["mean"] == pytest.approx(100.0)
    assert gain["starts_away: no"]["mean"] == pytest.approx(0.0)
    assert gain["all"]["mean"] == pytest.approx(50.0) and gain["all"]["episodes"] == 8
    assert gain["distractor: yes"]["mean"] == pytest.approx(50.0) and gain["distractor: yes"]["episodes"] == 4
    lo, hi = gain["all"]["ci95"]
    assert 0 < lo < 50 < hi <= 100
    md = "\n".join(episode_factors.gains_markdown("Bathroom", "test", list(rows.values())))
    assert "| starts_away: yes | 4 | 50% | 0.0 | +100.0 (+100.0, +100.0) |" in md
    assert "Seeds: intervention 1." in md


def test_records_of_other_episodes_are_refused():
    scene = np.array(["s1", "s1", "s2"])
    factors = {"scene": scene, "shortest_path": np.array([1.0, 2.0, 3.0], np.float32),
               "starts_away": np.ones(3, bool), "distractor": np.zeros(3, bool)}
    good = _records([0, 1, 0], scene, factors["shortest_path"])
    episode_factors.check_aligned(factors, good, "test")
    for bad in (_records([0, 1, 0], scene, np.array([1.0, 2.5, 3.0])),      # other episodes
                _records([0, 1], scene[:2], factors["shortest_path"][:2]),   # fewer per scene
                _records([0, 1, 0], np.array(["s1", "s2", "s2"]), factors["shortest_path"])):
        with pytest.raises(ValueError, match="not the saved set's"):
            episode_factors.stratified_gains({("baseline", 1): good, ("referencing", 1): bad}, factors, "test")
    with pytest.raises(ValueError, match="no baseline records"):
        episode_factors.stratified_gains({("referencing", 1): good}, factors, "test")
    assert episode_records.of_split(episode_factors.select(good, "test", [True, False, True]),
                                    "test")["success"][:, 0].tolist() == [0, 0]
