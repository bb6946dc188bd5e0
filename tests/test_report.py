"""Paper-layout tables: arithmetic on hand-made episodes and bad input."""

import numpy as np
import pytest

from gesjax.report import STOP_LIMITS, summarize, table1, table2, to_csv, to_markdown

ROOMS = ("kitchen", "living_room", "bedroom", "bathroom")


def _episodes():
    # kitchen: 4 episodes; living room: 2. Columns: first 1, 2, 3, unlimited stops.
    room = np.array([0, 0, 0, 0, 1, 1])
    success = np.array([
        [1, 1, 1, 1],   # success on the first stop
        [0, 1, 1, 1],   # a miss, then success on the second stop
        [0, 0, 0, 1],   # success only after the fourth stop
        [0, 0, 0, 0],   # never
        [1, 1, 1, 1],
        [0, 0, 0, 0],
    ], dtype=bool)
    spl = success * np.array([[0.5], [0.25], [1.0], [0.0], [1.0], [0.0]])
    return room, success, spl


def test_summary_per_room_and_average_of_rooms():
    s = summarize(*_episodes(), ROOMS)
    assert s["kitchen"]["1"]["SR"] == pytest.approx(25.0)
    assert s["kitchen"]["2"]["SR"] == pytest.approx(50.0)
    assert s["kitchen"]["inf"]["SR"] == pytest.approx(75.0)
    assert s["kitchen"]["1"]["SPL"] == pytest.approx(100 * 0.5 / 4)
    assert s["kitchen"]["inf"]["SPL"] == pytest.approx(100 * 1.75 / 4)
    assert s["living_room"]["1"]["SR"] == pytest.approx(50.0)
    # The average is over rooms (as the paper), not over episodes.
    assert s["average"]["1"]["SR"] == pytest.approx((25.0 + 50.0) / 2)
    assert "bedroom" not in s


def test_success_is_monotone_in_allowed_stops():
    s = summarize(*_episodes(), ROOMS)
    srs = [s["kitchen"][lim]["SR"] for lim in STOP_LIMITS]
    assert srs == sorted(srs)


def test_tables_layout():
    s = summarize(*_episodes(), ROOMS)
    t1 = table1({"train": s, "val": s, "test": s})
    assert t1[0] == ["Room", "train SR", "train SPL", "val SR", "val SPL", "test SR", "test SPL"]
    assert t1[1][:3] == ["Kitchen", "25.0", "12.5"]
    assert t1[-1][0] == "Average"
    t2 = table2(s)
    assert t2[0][1:3] == ["SR@1", "SPL@1"] and t2[0][-2:] == ["SR@inf", "SPL@inf"]
    md = to_markdown(t2)
    assert md.splitlines()[1].startswith("|---|") and "Living room" in md
    assert to_csv(t2).splitlines()[0].startswith("Room,SR@1")


def test_bad_input_is_named():
    room, success, spl = _episodes()
    with pytest.raises(ValueError, match="empty split"):
        summarize(room[:0], success[:0], spl[:0], ROOMS)
    with pytest.raises(ValueError, match=r"\[N, 4\]"):
        summarize(room, success[:, :2], spl[:, :2], ROOMS)
    bad = spl.copy()
    bad[3, 0] = 0.5  # SPL without success
    with pytest.raises(ValueError, match="SPL > 0 without success"):
        summarize(room, success, bad, ROOMS)


def test_seed_aggregation_and_paper_comparison():
    from gesjax.report import aggregate_seeds, mean_pm, paper_comparison_table

    room, success, spl = _episodes()
    a = summarize(room, success, spl, ROOMS)
    b = summarize(room, np.ones_like(success), spl, ROOMS)  # every episode succeeds
    agg = aggregate_seeds([a, b])
    mean, std = agg["kitchen"]["1"]["SR"]
    assert mean == pytest.approx((25.0 + 100.0) / 2)
    assert std == pytest.approx(np.std([25.0, 100.0], ddof=1))
    assert agg["kitchen"]["1"]["seeds"] == 2
    rows = paper_comparison_table({"referencing": agg})
    kitchen = next(r for r in rows if r[:2] == ["referencing", "Kitchen"])
    assert kitchen[2] == "62.5 ± 53.0" and kitchen[4] == "19.2"
    average = next(r for r in rows if r[1].startswith("Average"))
    assert average[1] == "Average (Kitchen, Living room only)" and average[4:6] == ["–", "–"]
    four_rooms = {r: agg["kitchen"] for r in ROOMS} | {"average": agg["average"]}
    average = next(r for r in paper_comparison_table({"referencing": four_rooms}) if r[1] == "Average")
    assert average[4:6] == ["14.3", "8.8"]  # the paper's Table 2 average, over all four rooms
    # One seed: its value alone. Fewer rooms than the paper's four: no paper average beside it.
    one_room = {k: v for k, v in aggregate_seeds([a]).items() if k in ("kitchen", "average")}
    rows = paper_comparison_table({"referencing": one_room})
    assert next(r for r in rows if r[1] == "Kitchen")[2] == "25.0"
    average = next(r for r in rows if r[1].startswith("Average"))
    assert average[1] == "Average (Kitchen only)" and average[4:] == ["–", "–", "1"]
    # Beyond 1 stop the paper quoted here has no numbers: no paper columns beside SR@inf.
    rows = paper_comparison_table({"referencing": agg}, "inf")
    assert rows[0] == ["Method", "Room", "SR@inf", "SPL@inf", "seeds"] and {len(r) for r in rows} == {5}
    assert next(r for r in rows if r[1] == "Kitchen")[2:] == [mean_pm(agg["kitchen"]["inf"], "SR"),
                                                             mean_pm(agg["kitchen"]["inf"], "SPL"), "2"]
    with pytest.raises(ValueError, match="no runs"):
        aggregate_seeds([])


def test_runs_of_different_rooms_aggregate_per_room_and_average_per_seed():
    """One run per room type and seed (as the reproduction trains them): each room is averaged
    over its own seeds, and the average over rooms only over the seeds trained in every room."""
    from gesjax.report import aggregate_seeds

    def one_room(room, sr):
        success = np.zeros((4, len(STOP_LIMITS)), bool)
        success[: int(sr * 4)] = True
        return summarize(np.full(4, ROOMS.index(room)), success, success * 0.5, ROOMS)

    runs = [(1, one_room("kitchen", 0.25)), (2, one_room("kitchen", 0.75)), (1, one_room("living_room", 0.5))]
    agg = aggregate_seeds([s for _, s in runs], [seed for seed, _ in runs])
    assert list(agg) == ["kitchen", "living_room", "average"]
    assert agg["kitchen"]["1"]["SR"] == pytest.approx((50.0, np.std([25.0, 75.0], ddof=1)))
    assert agg["kitchen"]["1"]["seeds"] == 2
    assert agg["living_room"]["1"]["SR"] == (50.0, 0.0) and agg["living_room"]["1"]["seeds"] == 1
    # Seed 1 alone has both rooms: (25 + 50) / 2, not a mean of the three runs as seeds.
    assert agg["average"]["1"]["SR"] == (37.5, 0.0) and agg["average"]["1"]["seeds"] == 1
    assert agg["average"]["1"]["SPL"] == (18.75, 0.0)
    # No seed trained in both rooms: no average; the same room twice for one seed is refused.
    assert "average" not in aggregate_seeds([runs[1][1], runs[2][1]], [2, 1])
    with pytest.raises(ValueError, match="two results for room 'kitchen' of seed 1"):
        aggregate_seeds([runs[0][1], runs[1][1]], [1, 1])
