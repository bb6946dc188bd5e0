"""``mujoco.mjx``, imported without the two lines it prints when its optional Warp backend is
absent ("Failed to import warp: ...", "Failed to import mujoco_warp: ..."). gesjax never uses
that backend (its ``warp-lang`` wheel does not fit the GPU machine's carry limit), so on every
command those lines only read like an error. Anything else the import prints still reaches
stdout. Import ``mjx`` from here: ``from gesjax.mjx_import import mjx``."""

import contextlib
import io
import sys

WARP_ABSENT_PREFIXES = ("Failed to import warp:", "Failed to import mujoco_warp:")


def without_warp_notices(text: str) -> str:
    """``text`` less its lines that say the optional Warp backend could not be imported."""
    return "".join(line for line in text.splitlines(keepends=True)
                   if not line.startswith(WARP_ABSENT_PREFIXES))


def _import_mjx():
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            from mujoco import mjx
    finally:
        sys.stdout.write(without_warp_notices(captured.getvalue()))
    return mjx


mjx = _import_mjx()
