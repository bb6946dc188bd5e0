"""Reading the original Ges-THOR recordings (motion CSV + episode JSON) and gesture banks (npz).

Ges-THOR saved each episode as ``<stem>.csv`` (';'-separated, a header ``0;1;...;94`` and 100
rows of 95 Unity muscle values in [-1, 1], 3 decimals) and ``<stem>.json`` (Unity world
coordinates: x right, y up, z forward, left-handed; ``humanPos`` and ``targetPos`` divided by
10, ``humanRot`` the human's yaw divided by 360, clockwise seen from above, 0 facing +z).

gesjax's world frame is right-handed, z up: ``(X, Y, Z) = (z, -x, y)`` of Unity's metres, so a
Unity yaw ``psi`` (clockwise) is a gesjax heading of ``-psi`` (counter-clockwise from +X).
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from gesjax.errors import UserError
from gesjax.files import write_npz_atomic
from gesjax.gestures.muscles import NUM_FRAMES, NUM_MUSCLES

POSITION_SCALE = 10.0     # the recorder divided positions by 10
ROTATION_SCALE = 360.0    # and the yaw by 360
REQUIRED_JSON_FIELDS = ("humanPos.x", "humanPos.y", "humanPos.z", "humanRot",
                        "targetPos.x", "targetPos.y", "targetPos.z")
BANK_FIELDS = ("clips", "human_pos", "human_heading", "target_pos", "target_in_human",
               "gesture_id", "persona", "source")


class GestureFormatError(ValueError, UserError):
    """A recording or bank that does not follow the format; the message names file, row, field."""


def _cells(line: str) -> list[str]:
    """The ';'-separated cells of one line (a single trailing ';' is tolerated)."""
    line = line.strip()
    return (line[:-1] if line.endswith(";") else line).split(";")


def read_motion_csv(path) -> np.ndarray:
    """One motion CSV -> float32[100, 95]; checks header, widths, NaN and the [-1, 1] range."""
    path = Path(path)
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    if not lines:
        raise GestureFormatError(f"{path}: empty file")
    header = _cells(lines[0])
    if header != [str(i) for i in range(NUM_MUSCLES)]:
        raise GestureFormatError(f"{path}: line 1: header must be 0;1;...;94 "
                                 f"({len(header)} columns found)")
    rows = lines[1:]
    if len(rows) != NUM_FRAMES:
        raise GestureFormatError(f"{path}: {len(rows)} data rows, expected {NUM_FRAMES}")
    out = np.empty((NUM_FRAMES, NUM_MUSCLES), np.float32)
    for r, line in enumerate(rows):
        cells = _cells(line)
        where = f"{path}: line {r + 2} (frame {r})"
        if len(cells) != NUM_MUSCLES:
            raise GestureFormatError(f"{where}: {len(cells)} values, expected {NUM_MUSCLES}")
        try:
            values = np.array([float(c) for c in cells], np.float64)
        except ValueError as err:
            raise GestureFormatError(f"{where}: not a number ({err})") from None
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise GestureFormatError(f"{where}: column {bad[0]} is {cells[bad[0]]!r} (not finite)")
        bad = np.flatnonzero(np.abs(values) > 1.0)
        if bad.size:
            raise GestureFormatError(f"{where}: column {bad[0]} = {values[bad[0]]} outside [-1, 1]")
        out[r] = values
    return out


def _field(record: dict, dotted: str, path: Path) -> float:
    node = record
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise GestureFormatError(f"{path}: missing field {dotted!r}")
        node = node[part]
    try:
        value = float(node)
    except (TypeError, ValueError):
        raise GestureFormatError(f"{path}: field {dotted!r} is {node!r}, not a number") from None
    if not math.isfinite(value):
        raise GestureFormatError(f"{path}: field {dotted!r} is {node!r}, not finite")
    return value


class EpisodeGeometry(NamedTuple):
    """One episode's geometry in gesjax's world frame (metres, radians)."""
    human_pos: np.ndarray        # float32[3], floor under the pelvis
    human_heading: float         # counter-clockwise from +X
    target_pos: np.ndarray       # float32[3]
    target_in_human: np.ndarray  # float32[3]: x forward, y left, z up
    meta: dict                   # the JSON's other fields (scene, target type, instruction)


def unity_to_world(x, y, z) -> np.ndarray:
    """Unity metres (x right, y up, z forward) -> gesjax world (X forward, Y left, Z up)."""
    return np.array([z, -x, y], np.float64)


def read_episode_json(path) -> EpisodeGeometry:
    """One episode JSON -> geometry, undoing the recorder's /10 and /360 scalings."""
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise GestureFormatError(f"{path}: invalid JSON ({err})") from None
    v = {name: _field(record, name, path) for name in REQUIRED_JSON_FIELDS}
    k = POSITION_SCALE
    human = unity_to_world(k * v["humanPos.x"], k * v["humanPos.y"], k * v["humanPos.z"])
    target = unity_to_world(k * v["targetPos.x"], k * v["targetPos.y"], k * v["targetPos.z"])
    heading = -2.0 * math.pi * v["humanRot"]
    heading = math.atan2(math.sin(heading), math.cos(heading))
    d = target - human
    c, s = math.cos(heading), math.sin(heading)
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
    meta = {key: val for key, val in record.items()
            if key not in ("humanPos", "targetPos", "humanRot") and not isinstance(val, dict)}
    return EpisodeGeometry(human.astype(np.float32), float(heading), target.astype(np.float32),
                           local.astype(np.float32), meta)


class GestureBank(NamedTuple):
    """Recorded (or pre-synthesized) gestures and the episode geometry of each clip.

    Arrays are numpy; N clips. Geometry is NaN where a clip has none (intervention clips).
    """
    clips: np.ndarray            # float32[N, 100, 95] in [-1, 1]
    human_pos: np.ndarray        # float32[N, 3] world, floor under the pelvis
    human_heading: np.ndarray    # float32[N] radians, counter-clockwise from +X
    target_pos: np.ndarray       # float32[N, 3] world
    target_in_human: np.ndarray  # float32[N, 3] x forward, y left, z up
    gesture_id: np.ndarray       # int32[N]: -1 referencing, 0..9 intervention id
    persona: np.ndarray          # int32[N]: persona index, -1 a real volunteer
    source: np.ndarray           # str[N]: where the clip came from


def import_gesthor(directory) -> GestureBank:
    """Every ``*.csv`` with a matching ``*.json`` in ``directory`` (sorted) -> a GestureBank."""
    directory = Path(directory)
    csvs = sorted(directory.glob("*.csv"))
    if not csvs:
        raise GestureFormatError(f"{directory}: no motion CSV files found")
    clips, geo, sources = [], [], []
    for csv_path in csvs:
        json_path = csv_path.with_suffix(".json")
        if not json_path.exists():
            raise GestureFormatError(f"{csv_path}: no episode JSON {json_path.name} next to it")
        clips.append(read_motion_csv(csv_path))
        geo.append(read_episode_json(json_path))
        sources.append(csv_path.name)
    n = len(clips)
    return GestureBank(
        clips=np.stack(clips),
        human_pos=np.stack([g.human_pos for g in geo]),
        human_heading=np.array([g.human_heading for g in geo], np.float32),
        target_pos=np.stack([g.target_pos for g in geo]),
        target_in_human=np.stack([g.target_in_human for g in geo]),
        gesture_id=np.full(n, -1, np.int32),
        persona=np.full(n, -1, np.int32),
        source=np.array(sources))


def save_bank(bank: GestureBank, path) -> None:
    """Write a bank as a compressed npz with the fields of :class:`GestureBank`, atomically
    (``.npz`` appended to a path without it, as numpy does)."""
    validate_bank(bank, str(path))
    path = Path(path) if str(path).endswith(".npz") else Path(f"{path}.npz")
    write_npz_atomic(path, bank._asdict())


def validate_bank(bank: GestureBank, name: str) -> None:
    """Check shapes, dtypes and value ranges; raise GestureFormatError naming the field/clip."""
    n = bank.clips.shape[0] if bank.clips.ndim == 3 else -1
    if bank.clips.shape[1:] != (NUM_FRAMES, NUM_MUSCLES) or n < 0:
        raise GestureFormatError(f"{name}: field 'clips' has shape {bank.clips.shape}, "
                                 f"expected [N, {NUM_FRAMES}, {NUM_MUSCLES}]")
    expect = {"human_pos": (n, 3), "human_heading": (n,), "target_pos": (n, 3),
              "target_in_human": (n, 3), "gesture_id": (n,), "persona": (n,), "source": (n,)}
    for field, shape in expect.items():
        got = np.shape(getattr(bank, field))
        if got != shape:
            raise GestureFormatError(f"{name}: field {field!r} has shape {got}, expected {shape}")
    finite = np.isfinite(bank.clips).all(axis=(1, 2))
    inside = (np.abs(np.where(np.isfinite(bank.clips), bank.clips, 0.0)) <= 1.0).all(axis=(1, 2))
    for what, ok in (("non-finite values", finite), ("values outside [-1, 1]", inside)):
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise GestureFormatError(f"{name}: field 'clips', clip {i} ({bank.source[i]}) has {what}")


def load_bank(path) -> GestureBank:
    """Load a gesture bank npz (schema: gesture_npz/README.md) so the environment can show
    recorded clips instead of synthesized ones.

    Returns a :class:`GestureBank` of numpy arrays: ``clips`` float32[N, 100, 95] and, per
    clip, the episode geometry it was recorded in (``human_pos``, ``human_heading``,
    ``target_pos`` in the world frame, ``target_in_human`` in the human's frame), plus
    ``gesture_id`` (-1 referencing, else the intervention id), ``persona`` and ``source``.
    Raises GestureFormatError naming the file and the missing or malformed field.
    """
    path = Path(path)
    if not path.exists():
        raise GestureFormatError(f"{path}: no such gesture bank")
    try:
        bank = _read_bank(path)
    except GestureFormatError:
        raise
    # A truncated or damaged file fails in the zip reader or in decompressing a member.
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise GestureFormatError(f"{path}: not a gesture bank npz ({type(e).__name__}: {e})") from None
    validate_bank(bank, str(path))
    return bank


def _read_bank(path: Path) -> GestureBank:
    data = np.load(path, allow_pickle=False)
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise GestureFormatError(f"{path}: a single .npy array, not a gesture bank npz")
    with data:
        missing = [f for f in BANK_FIELDS if f not in data.files]
        if missing:
            raise GestureFormatError(f"{path}: missing field(s) {missing}")
        return GestureBank(
            clips=data["clips"].astype(np.float32),
            human_pos=data["human_pos"].astype(np.float32),
            human_heading=data["human_heading"].astype(np.float32),
            target_pos=data["target_pos"].astype(np.float32),
            target_in_human=data["target_in_human"].astype(np.float32),
            gesture_id=data["gesture_id"].astype(np.int32),
            persona=data["persona"].astype(np.int32),
            source=data["source"].astype(str))
