"""benchmarks/plot_results.py draws its figures from the committed results: both card types'
figures are written, and the H200 one plots the training numbers its JSON files hold."""

import importlib.util
import json
import shutil

import pytest

from gesjax import REPO_ROOT

plt = pytest.importorskip("matplotlib.pyplot")


def test_figures_are_drawn_from_the_committed_results(tmp_path):
    spec = importlib.util.spec_from_file_location("plot_results", REPO_ROOT / "benchmarks" / "plot_results.py")
    plot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plot)
    shutil.copytree(REPO_ROOT / "benchmarks" / "results", tmp_path / "results")
    plot.RESULTS = tmp_path / "results"          # never overwrite the committed figures
    for png in plot.main():
        assert png.parent.parent == tmp_path / "results" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plt.close("all")
    plot.plot_h200()
    lines = {line.get_label(): line for line in plt.gca().get_lines()}
    rows = [r for name in ("train_throughput_image_encoder_2048", "train_throughput_rgbd_4096")
            for r in json.loads((plot.RESULTS / "h200" / f"{name}.json").read_text())["rows"]
            if r["image_encoder"] == "rgbd"]
    rgbd = lines["PPO training, 64x64, one RGB-D CNN, XLA caster"]
    assert list(rgbd.get_xdata()) == [2048, 4096]
    assert list(rgbd.get_ydata()) == [r["sps_median"] for r in sorted(rows, key=lambda r: r["num_envs"])]
    plt.close("all")
