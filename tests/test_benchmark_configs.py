"""The benchmarks' default rows measure what ``python -m gesjax.train`` runs with the same flags."""

import dataclasses
import sys
from pathlib import Path

import pytest

from gesjax.experiment import parse_train_args, resolve_defaults

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import train_throughput  # noqa: E402


@pytest.mark.parametrize("flags", [
    dict(num_envs=1024, num_steps=128, image_encoder="separate", compute_dtype="float32"),
    dict(num_envs=4096, num_steps=32, image_encoder="rgbd", compute_dtype="bfloat16"),
])
def test_train_throughput_rows_are_the_train_commands_config(flags):
    """Every field of the benchmark's TrainConfig equals the train command's for the same flags
    (flipping, centred gestures, physics, ray kernel and CNN implementation included)."""
    bench = train_throughput.train_config(
        flags["num_envs"], 64, flags["num_steps"], 2, "referencing", "kitchen", 512,
        flags["compute_dtype"], 4, "auto", flags["image_encoder"], "auto")
    argv = ["--num-envs", str(flags["num_envs"]), "--num-steps", str(flags["num_steps"]),
            "--resolution", "64", "--updates-per-chunk", "2", "--gru-size", "512",
            "--total-steps", "10000000", "--compute-dtype", flags["compute_dtype"],
            "--image-encoder", flags["image_encoder"]]
    train = resolve_defaults(parse_train_args(argv))
    assert dataclasses.asdict(bench) == dataclasses.asdict(train)
    assert bench.flip and bench.centre_gestures and bench.physics == "planar"
