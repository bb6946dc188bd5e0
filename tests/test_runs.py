"""Run directories: names, atomic config, metrics logs that survive a resume."""

import json

import pytest

import numpy as np

from gesjax.files import write_json_atomic, write_npz_atomic
from gesjax.runs import MetricsLog, format_duration, read_config, run_name


def test_run_name_is_cleanrl_style():
    name = run_name("kitchen", "referencing+intervention", 3, when=0)
    room, method, seed, stamp = name.split("__")
    assert (room, method, seed) == ("kitchen", "referencing-intervention", "3")
    assert len(stamp) == len("19700101-000000")


def test_config_roundtrip_and_errors(tmp_path):
    write_json_atomic(tmp_path / "config.json", {"lr": 3e-4, "method": "baseline"})
    assert read_config(tmp_path) == {"lr": 3e-4, "method": "baseline"}
    assert not list(tmp_path.glob(".*tmp*"))
    with pytest.raises(FileNotFoundError, match="not a gesjax run directory"):
        read_config(tmp_path / "missing")
    (tmp_path / "config.json").write_text("{broken")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_config(tmp_path)


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "episodes.npz"
    write_npz_atomic(path, {"success": np.array([1, 0, 1], np.uint8)})
    with pytest.raises(TypeError):
        write_json_atomic(tmp_path / "config.json", {"bad": object()})
    class FailsMidWrite:  # the second array fails after the first is in the temporary file
        def __array__(self, *args, **kwargs):
            raise RuntimeError("disk full")
    with pytest.raises(RuntimeError, match="disk full"):
        write_npz_atomic(path, {"success": np.array([1, 0], np.uint8), "bad": FailsMidWrite()})
    with np.load(path) as z:
        assert z.files == ["success"] and z["success"].tolist() == [1, 0, 1]
    assert not (tmp_path / "config.json").exists() and not list(tmp_path.glob(".*tmp*"))


def test_metrics_log_truncates_rows_past_a_checkpoint(tmp_path):
    log = MetricsLog(tmp_path)
    for step in (100, 200, 300):
        log.append({"step": step, "charts/SPS": float(step)})
    log.truncate_after(200)
    log = MetricsLog(tmp_path)  # as a resumed process sees it
    log.append({"step": 300, "charts/SPS": 301.0})
    rows = log.rows()
    assert [r["step"] for r in rows] == [100, 200, 300]
    assert rows[-1]["charts/SPS"] == 301.0
    csv_lines = (tmp_path / "metrics.csv").read_text().splitlines()
    assert csv_lines[0].split(",") == ["step", "charts/SPS"]
    assert len(csv_lines) == 4
    assert json.loads((tmp_path / "metrics.jsonl").read_text().splitlines()[0])["step"] == 100


def test_format_duration():
    assert format_duration(12.2) == "12s"
    assert format_duration(187) == "3m07s"
    assert format_duration(3720) == "1h02m"
    assert format_duration(float("inf")) == "?"
