"""Ges-THOR format: the real sample, the importer CLI, bank files, and clear errors on bad input."""

import json
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from gesjax import GESTURES_DIR, REPO_ROOT
from gesjax.gestures import GestureFormatError, load_bank
from gesjax.gestures import gesthor_io as io
from gesjax.gestures import skeleton as S
from gesjax.errors import run
from gesjax.gestures.__main__ import main

cli = partial(run, main)  # as python -m gesjax.gestures runs it

# The raw recording lives in shared/ beside the checkout (CI lays a copy there too).
SAMPLE_DIR = next((d for d in (REPO_ROOT.parent / "shared" / "data" / "gesthor_sample",
                               Path("/work/shared/data/gesthor_sample")) if d.exists()),
                  REPO_ROOT.parent / "shared" / "data" / "gesthor_sample")
STEM = "2021-05-04_13-22-28_mocap"


@pytest.fixture(scope="module")
def sample_bank():
    """The committed import of the real recording (the raw files may be absent in a clean clone)."""
    return load_bank(GESTURES_DIR / "gesthor_sample.npz")


def test_sample_reads_with_pose_and_target(sample_bank):
    assert sample_bank.clips.shape == (1, 100, 95) and sample_bank.clips.dtype == np.float32
    assert np.abs(sample_bank.clips).max() <= 1.0
    # humanPos (-0.00123, 0, 0.18197) x10 and humanRot 0.5 x360 in Unity -> gesjax world.
    np.testing.assert_allclose(sample_bank.human_pos[0], [1.8197, 0.01229, 0.0], atol=1e-4)
    assert abs(abs(sample_bank.human_heading[0]) - np.pi) < 1e-5
    np.testing.assert_allclose(sample_bank.target_pos[0], [-2.5792, -0.3713, 1.6447], atol=1e-4)
    # targetToHuman x10 is (0.384, 1.645, -4.399) in Unity: 4.4 m ahead, 0.38 m to the left.
    np.testing.assert_allclose(sample_bank.target_in_human[0], [4.3989, 0.3836, 1.6447], atol=1e-4)


def test_sample_stroke_points_to_the_target_side(sample_bank):
    """The sample's right arm peaks at frame 43 (largest displacement from the first frame).
    Forward kinematics of that frame gives a shoulder -> fingertip direction at bearing
    +22.3 deg, elevation -16.5 deg; the target (targetToHuman) seen from that shoulder is at
    bearing +7.3 deg, elevation +3.2 deg: both left of straight ahead, 24.6 deg apart. (The
    forearm alone points at +40.4 deg bearing, 33.0 deg from the target: the volunteer
    pointed with the elbow bent ~80 deg.)"""
    clip = sample_bank.clips[0]
    moved = [np.abs(clip[:, b:b + 9] - clip[0, b:b + 9]).sum(1) for b in (37, 46)]
    side = int(np.argmax([m.max() for m in moved]))
    frame = int(np.argmax(moved[side]))
    assert (side, frame) == (1, 43)
    direction = np.asarray(S.pointing_direction(clip[frame], side))
    shoulder = np.asarray(S.forward_kinematics(clip[frame]).shoulder[side])
    to_target = sample_bank.target_in_human[0] - shoulder
    to_target /= np.linalg.norm(to_target)
    angle = np.degrees(np.arccos(np.clip(direction @ to_target, -1, 1)))
    assert np.sign(direction[1]) == np.sign(sample_bank.target_in_human[0, 1])
    assert angle < 45.0, angle
    assert 20.0 < angle < 30.0      # 24.6 deg with the skeleton's conventions


@pytest.mark.skipif(not SAMPLE_DIR.exists(), reason="raw Ges-THOR sample not present")
def test_import_cli_matches_committed_bank(tmp_path, sample_bank):
    out = tmp_path / "sample.npz"
    assert cli(["import-gesthor", str(SAMPLE_DIR), "--out", str(out)]) == 0
    bank = load_bank(out)
    np.testing.assert_array_equal(bank.clips, sample_bank.clips)
    np.testing.assert_array_equal(bank.target_in_human, sample_bank.target_in_human)
    assert bank.source.tolist() == [f"{STEM}.csv"]
    assert bank.gesture_id.tolist() == [-1] and bank.persona.tolist() == [-1]


def _write_episode(directory: Path, rows, record=None):
    header = ";".join(str(i) for i in range(95))
    body = "\n".join(";".join(str(v) for v in row) for row in rows)
    (directory / "ep.csv").write_text(header + "\n" + body + "\n")
    record = record if record is not None else {
        "humanPos": {"x": 0.1, "y": 0.0, "z": 0.2}, "humanRot": 0.25,
        "targetPos": {"x": 0.3, "y": 0.1, "z": 0.2}}
    (directory / "ep.json").write_text(json.dumps(record))
    return directory / "ep.csv", directory / "ep.json"


GOOD_ROWS = [[0.0] * 95 for _ in range(100)]


def test_good_synthetic_episode_geometry(tmp_path):
    _write_episode(tmp_path, GOOD_ROWS)
    bank = io.import_gesthor(tmp_path)
    # Unity yaw 90 deg (clockwise) faces Unity +x = gesjax -Y: heading -pi/2.
    assert abs(bank.human_heading[0] + np.pi / 2) < 1e-6
    # Target 2 m along Unity +x from the human = straight ahead, 1 m up.
    np.testing.assert_allclose(bank.target_in_human[0], [2.0, 0.0, 1.0], atol=1e-5)


@pytest.mark.parametrize("mutate, message", [
    (lambda rows: rows[4].pop(), "line 6 (frame 4): 94 values, expected 95"),
    (lambda rows: rows[7].__setitem__(12, "nan"), "line 9 (frame 7): column 12"),
    (lambda rows: rows[2].__setitem__(3, 1.25), "line 4 (frame 2): column 3 = 1.25 outside [-1, 1]"),
    (lambda rows: rows[9].__setitem__(0, "abc"), "line 11 (frame 9): not a number"),
    (lambda rows: rows.pop(), "99 data rows, expected 100"),
])
def test_bad_csv_names_file_and_row(tmp_path, mutate, message):
    rows = [list(r) for r in GOOD_ROWS]
    mutate(rows)
    csv_path, _ = _write_episode(tmp_path, rows)
    with pytest.raises(GestureFormatError) as err:
        io.import_gesthor(tmp_path)
    assert str(csv_path) in str(err.value) and message in str(err.value)


def test_bad_header_is_reported(tmp_path):
    csv_path, _ = _write_episode(tmp_path, GOOD_ROWS)
    text = csv_path.read_text().replace("0;1;2;", "0,1,2;", 1)
    csv_path.write_text(text)
    with pytest.raises(GestureFormatError, match="line 1: header"):
        io.read_motion_csv(csv_path)


@pytest.mark.parametrize("drop, field", [("humanRot", "humanRot"), ("targetPos", "targetPos.x"),
                                         ("humanPos.z", "humanPos.z")])
def test_missing_json_field_is_named(tmp_path, drop, field):
    record = {"humanPos": {"x": 0.1, "y": 0.0, "z": 0.2}, "humanRot": 0.25,
              "targetPos": {"x": 0.3, "y": 0.1, "z": 0.2}}
    if "." in drop:
        outer, inner = drop.split(".")
        del record[outer][inner]
    else:
        del record[drop]
    _, json_path = _write_episode(tmp_path, GOOD_ROWS, record)
    with pytest.raises(GestureFormatError) as err:
        io.import_gesthor(tmp_path)
    assert str(json_path) in str(err.value) and f"missing field {field!r}" in str(err.value)


def test_missing_json_file_and_empty_directory(tmp_path):
    with pytest.raises(GestureFormatError, match="no motion CSV"):
        io.import_gesthor(tmp_path)
    csv_path, json_path = _write_episode(tmp_path, GOOD_ROWS)
    json_path.unlink()
    with pytest.raises(GestureFormatError, match="no episode JSON ep.json"):
        io.import_gesthor(tmp_path)


def test_load_bank_rejects_missing_and_malformed_fields(tmp_path, sample_bank):
    fields = sample_bank._asdict()
    del fields["target_in_human"]
    np.savez(tmp_path / "a.npz", **fields)
    with pytest.raises(GestureFormatError, match=r"a.npz: missing field\(s\) \['target_in_human'\]"):
        load_bank(tmp_path / "a.npz")
    fields = sample_bank._asdict()
    fields["clips"] = np.full((1, 100, 95), 1.5, np.float32)
    np.savez(tmp_path / "b.npz", **fields)
    with pytest.raises(GestureFormatError, match="b.npz: field 'clips', clip 0 .* outside"):
        load_bank(tmp_path / "b.npz")
    fields = sample_bank._asdict()
    fields["human_pos"] = np.zeros((2, 3), np.float32)
    np.savez(tmp_path / "c.npz", **fields)
    with pytest.raises(GestureFormatError, match="field 'human_pos' has shape"):
        load_bank(tmp_path / "c.npz")
    (tmp_path / "d.npz").write_text("not an archive")
    with pytest.raises(GestureFormatError, match="d.npz: not a gesture bank npz"):
        load_bank(tmp_path / "d.npz")
    np.save(tmp_path / "e.npy", sample_bank.clips)
    with pytest.raises(GestureFormatError, match="e.npy: a single .npy array"):
        load_bank(tmp_path / "e.npy")


def test_show_renders_png(tmp_path):
    out = tmp_path / "sample.png"
    assert cli(["show", "bank", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000


def test_cli_names_bad_input_instead_of_a_traceback(tmp_path, capsys):
    rows = GOOD_ROWS[:49]
    _write_episode(tmp_path, rows)
    assert cli(["import-gesthor", str(tmp_path), "--out", str(tmp_path / "bank.npz")]) == 2
    assert "ep.csv: 49 data rows, expected 100" in capsys.readouterr().err
    assert not (tmp_path / "bank.npz").exists()
    out = str(tmp_path / "g.png")
    # JAX clamps an index out of range, so without a check these would draw the last one.
    for argv, message in ((["bank", "--index", "1"], "--index 1: out of range"),
                          (["reference", "--persona", "16"], "--persona 16: out of range, the train split has 16"),
                          (["intervention", "--gesture", "10"], "--gesture 10: out of range"),
                          (["intervention", "--gesture", "-1"], "--gesture -1: out of range"),
                          # A NaN target gives a gesture of NaN muscles, drawn as blank curves.
                          (["reference", "--target", "nan", "0", "1"], "--target nan 0.0 1.0: must be finite")):
        assert cli(["show"] + argv + ["--out", out]) == 2
        assert message in capsys.readouterr().err
    assert not Path(out).exists()


def test_trailing_semicolons_are_tolerated_but_extra_values_are_not(tmp_path):
    csv_path, _ = _write_episode(tmp_path, GOOD_ROWS)
    lines = csv_path.read_text().splitlines()
    csv_path.write_text("\r\n".join(line + ";" for line in lines) + "\r\n")
    assert io.read_motion_csv(csv_path).shape == (100, 95)
    lines[3] = lines[3] + ";0.5"
    csv_path.write_text("\n".join(lines) + "\n")
    with pytest.raises(GestureFormatError, match=r"line 4 \(frame 2\): 96 values, expected 95"):
        io.read_motion_csv(csv_path)
