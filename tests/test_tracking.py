"""``gesjax.tracking``: TensorBoard event files with CleanRL's metric names, read back."""

import struct

import numpy as np
import pytest

from gesjax.errors import UserError
from gesjax.tracking import TENSORBOARD_DIR, make_tracker, scalars

#: Two chunk-end rows as gesjax.train logs them (keys of a committed metrics.jsonl).
ROWS = [{"step": 512, "update": 1, "env_steps": 512, "charts/episodic_return": -0.25,
         "charts/SPS": 1200.0, "losses/value_loss": 0.5, "losses/entropy": np.float32(1.375),
         "params_finite": True, "note": "x"},
        {"step": 1024, "update": 2, "env_steps": 1024, "charts/episodic_return": 0.125,
         "charts/SPS": 1300.0, "losses/value_loss": 0.25, "losses/entropy": np.float32(1.25),
         "params_finite": True, "note": "x"}]


def read_events(log_dir):
    """{tag: [(step, value), ...]} of every scalar in the TFRecord event files of log_dir."""
    from tensorboardX.proto.event_pb2 import Event

    found = {}
    for path in sorted(log_dir.glob("events.out.tfevents.*")):
        data = path.read_bytes()
        at = 0
        while at < len(data):
            (length,) = struct.unpack("<Q", data[at:at + 8])
            event = Event.FromString(data[at + 12:at + 12 + length])
            at += 12 + length + 4   # length, its CRC, the record, its CRC
            for value in event.summary.value:
                found.setdefault(value.tag, []).append((event.step, value.simple_value))
    return found


def test_scalars_keep_single_numbers_under_their_names():
    assert scalars(ROWS[0]) == {"update": 1.0, "env_steps": 512.0, "charts/episodic_return": -0.25,
                                "charts/SPS": 1200.0, "losses/value_loss": 0.5,
                                "losses/entropy": 1.375}


def test_tensorboard_events_carry_each_metric_at_its_step(tmp_path):
    pytest.importorskip("tensorboardX")
    tracker = make_tracker("tensorboard", tmp_path)
    for row in ROWS:
        tracker.log(row["step"], row)
    tracker.close()
    events = read_events(tmp_path / TENSORBOARD_DIR)
    assert set(events) == set(scalars(ROWS[0]))
    for name in events:
        assert events[name] == [(row["step"], pytest.approx(float(row[name]))) for row in ROWS]


def test_none_keeps_nothing_and_unknown_kinds_are_named(tmp_path):
    tracker = make_tracker("none", tmp_path)
    tracker.log(1, {"charts/SPS": 1.0})
    tracker.close()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(UserError, match="unknown tracker 'wandb'; expected one of none, tensorboard"):
        make_tracker("wandb", tmp_path)


def test_missing_extra_says_how_to_install_it(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_tensorboardx(name, *args, **kwargs):
        if name.startswith("tensorboardX"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_tensorboardx)
    with pytest.raises(UserError, match=r'pip install "gesjax\[track\]"'):
        make_tracker("tensorboard", tmp_path)
