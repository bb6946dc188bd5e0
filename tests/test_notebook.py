"""notebooks/analysis.ipynb runs headless end to end (nbclient, kernel python3) on tiny
exported checkpoints and writes its figures; without checkpoints it says where to put them."""

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

import jax
from analysis_runs import export_set
from gesjax import REPO_ROOT

NOTEBOOK = REPO_ROOT / "notebooks" / "analysis.ipynb"
FIGURES = ("stop_limits", "trajectories", "gesture_response_intervention", "frames", "embedding", "probe")


def _execute(tmp_path, monkeypatch, **env):
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    cache = jax.config.jax_compilation_cache_dir  # share compiled programs with this process
    if cache:
        monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", cache)
        monkeypatch.setenv("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, kernel_name="python3", timeout=900,
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    return nb


def _outputs(nb):
    return [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]


@pytest.mark.slow
def test_notebook_runs_end_to_end_and_draws_every_figure(tmp_path, monkeypatch):
    # referencing (trained), baseline and intervention (untrained); the episodes and batching of
    # test_analysis's evidence run, so the compiled referencing and baseline runs are shared
    runs = export_set()
    figures = tmp_path / "figures"
    nb = _execute(tmp_path, monkeypatch, GESJAX_NOTEBOOK_RUNS=str(runs), GESJAX_NOTEBOOK_EPISODES="2",
                  GESJAX_NOTEBOOK_OUT=str(figures), GESJAX_NOTEBOOK_SPLIT="test")
    outputs = _outputs(nb)
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= len(FIGURES)
    for name in FIGURES:
        assert (figures / f"{name}.png").stat().st_size > 5_000, name
    text = "".join(o.get("text", "") + str(o.get("data", {}).get("text/markdown", "")) for o in outputs)
    assert "referencing-intervention" in text          # reported missing, its sections skipped
    assert "10 test episodes" in text
    assert "P(rotate | rejective gesture visible)" in text
    assert "| referencing | side | 1 |" in text         # the probe table


def test_notebook_says_where_checkpoints_go_when_there_are_none(tmp_path, monkeypatch):
    with pytest.raises(CellExecutionError, match="No runs directory at .*GESJAX_NOTEBOOK_RUNS"):
        _execute(tmp_path, monkeypatch, GESJAX_NOTEBOOK_RUNS=str(tmp_path / "nowhere"),
                 GESJAX_NOTEBOOK_OUT=str(tmp_path / "figures"))
