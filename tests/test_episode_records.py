"""Per-episode records (episodes.npz): built from an evaluator's metrics, read back, summarised
per scene, and paired between runs on the same episodes. Hand-made episodes with known
outcomes."""

import numpy as np
import pytest

from gesjax import episode_records
from gesjax.report import per_scene_table, to_markdown

SCENES = ("kitchen_21", "kitchen_22", "kitchen_26")


def metrics(success_1, success, spl_1, scene):
    """Evaluator-style per-episode metrics (float32, as gesjax.sim.metrics.summary)."""
    n = len(scene)
    f = lambda x: np.asarray(x, np.float32)
    out = {"success": f(success), "spl": f(success) * 0.5, "scene": np.asarray(scene)}
    for k in (1, 2, 3):
        out[f"success_{k}"] = f(success_1) if k == 1 else f(success)
        out[f"spl_{k}"] = f(spl_1) if k == 1 else f(success) * 0.5
    out.update(shortest_path=f(np.full(n, 3.25)), path_length=f(np.full(n, 4.5)),
               final_geodesic=f(np.zeros(n)), collisions=f(np.arange(n)), stops=f(np.ones(n)),
               steps=f(np.full(n, 37)))
    return out


def sample_records():
    val = metrics([1, 0, 0, 1], [1, 1, 0, 1], [0.8, 0, 0, 0.5], [0, 0, 1, 1])
    test = metrics([0, 1], [1, 1], [0, 0.25], [2, 2])
    return episode_records.from_metrics({"val": val, "test": test}, SCENES)


def test_records_round_trip_and_per_scene_numbers(tmp_path):
    records = sample_records()
    assert records["split"].tolist() == ["val"] * 4 + ["test"] * 2
    assert records["scene"].tolist() == ["kitchen_21"] * 2 + ["kitchen_22"] * 2 + ["kitchen_26"] * 2
    assert records["success"].dtype == np.uint8 and records["success"].shape == (6, 4)
    assert records["success"][:, 0].tolist() == [1, 0, 0, 1, 0, 1]      # within 1 stop
    assert records["success"][:, 3].tolist() == [1, 1, 0, 1, 1, 1]      # unlimited
    assert records["collisions"].tolist() == [0, 1, 2, 3, 0, 1] and records["steps"][0] == 37
    path = tmp_path / episode_records.FILE_NAME
    episode_records.write(path, records)
    back = episode_records.read(path)
    for k in episode_records.KEYS:
        np.testing.assert_array_equal(back[k], records[k])
    scenes = episode_records.per_scene(back, "val")
    assert list(scenes) == ["kitchen_21", "kitchen_22"]
    assert scenes["kitchen_21"]["1"] == {"SR": 50.0, "SPL": pytest.approx(40.0, abs=0.05), "episodes": 2}
    assert scenes["kitchen_22"]["inf"]["SR"] == 50.0 and scenes["kitchen_22"]["1"]["SR"] == 50.0
    assert episode_records.per_scene(back, "test")["kitchen_26"]["1"]["SR"] == 50.0
    with pytest.raises(ValueError, match="no episodes of split 'train'"):
        episode_records.per_scene(back, "train")


def test_a_file_without_the_arrays_is_refused_by_name(tmp_path):
    bad = tmp_path / "episodes.npz"
    np.savez(bad, success=np.zeros((3, 4), np.uint8))
    with pytest.raises(ValueError, match=r"episodes.npz: not an episode record file \(missing split"):
        episode_records.read(bad)


def test_paired_difference_is_the_mean_over_seeds_of_each_seeds_difference():
    base = sample_records()
    better = {k: v.copy() for k, v in base.items()}
    better["success"][2, 0] = 1          # one more val episode won within one stop (of 4)
    same = episode_records.paired([base], [base], "val")
    assert same["SR@1"]["mean"] == 0.0 and same["SR@1"]["ci95"] == [0.0, 0.0]
    paired = episode_records.paired([better, base], [base, base], "val")   # two seeds
    assert paired["seeds"] == 2 and paired["SR@1"]["episodes"] == 4
    assert paired["SR@1"]["mean"] == pytest.approx(100 * 0.5 / 4)       # +25 in one seed of two
    assert paired["SR@inf"]["mean"] == 0.0
    lo, hi = paired["SR@1"]["ci95"]
    assert lo <= paired["SR@1"]["mean"] <= hi and hi > 0


def test_paired_refuses_runs_on_other_episodes_or_unmatched_seeds():
    base = sample_records()
    moved = {k: v.copy() for k, v in base.items()}
    moved["scene"][0] = "kitchen_22"
    with pytest.raises(ValueError, match="different val episodes"):
        episode_records.paired([moved], [base], "val")
    with pytest.raises(ValueError, match="one reference per run"):
        episode_records.paired([base, base], [base], "val")


def test_per_scene_table_shows_mean_and_spread_over_seeds_and_gaps():
    seeds = [episode_records.per_scene(sample_records(), "val")]
    other = {k: v.copy() for k, v in sample_records().items()}
    other["success"][:2, 0] = 1          # kitchen_21 won twice within one stop
    seeds.append(episode_records.per_scene(other, "val"))
    text = to_markdown(per_scene_table({"baseline": seeds, "referencing": seeds[:1]}))
    assert "| kitchen_21 | 75.0 ± 35.4 | 50.0 | 2 |" in text
    assert "| kitchen_22 | 50.0 ± 0.0 | 50.0 | 2 |" in text
    only_one = per_scene_table({"baseline": seeds, "intervention": [{"kitchen_99": seeds[0]["kitchen_21"]}]})
    assert ["kitchen_99", "–", "50.0", "2"] in only_one
