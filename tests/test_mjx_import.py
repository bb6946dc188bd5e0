"""gesjax imports MJX without the notices it prints about its absent optional Warp backend,
and lets anything else the import prints through."""

import os
import subprocess
import sys

from gesjax import REPO_ROOT
from gesjax.mjx_import import without_warp_notices


def test_only_the_warp_notices_are_dropped():
    text = ("Failed to import warp: No module named 'warp'\n"
            "MuJoCo says something else\n"
            "Failed to import mujoco_warp: No module named 'warp'\n"
            "  Failed to import warp: (indented, so not the notice)\n")
    assert without_warp_notices(text) == ("MuJoCo says something else\n"
                                          "  Failed to import warp: (indented, so not the notice)\n")
    assert without_warp_notices("") == ""


def test_a_gesjax_command_prints_no_warp_notice():
    """A fresh process that imports the env (as every command does) and then MJX itself
    prints only its own line."""
    code = "import gesjax.sim; from mujoco import mjx; print('ready', mjx.__name__)"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "ready mujoco.mjx\n"
