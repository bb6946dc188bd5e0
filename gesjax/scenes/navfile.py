"""A scene's navigation sidecar: ``NAVIGATION_DIR/NAME.npz`` beside the scene files, written by
``python -m gesjax.scenes build`` so that loading never runs the success test's rays again.

A sidecar holds the ``nav.NavResult`` arrays and the SHA-256 of the MJCF text it was computed
from; the loader uses it only when that hash and ``NAV_VERSION`` match, and otherwise
computes the navigation itself (``sight.navigation``).
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np

from . import nav

NAVIGATION_DIR = "navigation"
NAV_VERSION = 2
_FIELDS = ("origin", "navigable", "success", "geodesic", "start", "main", "reachable")


def sidecar_path(scenes_dir, name: str) -> Path:
    return Path(scenes_dir) / NAVIGATION_DIR / f"{name}.npz"


def digest(xml_text: str | bytes) -> str:
    data = xml_text.encode() if isinstance(xml_text, str) else xml_text
    return hashlib.sha256(data).hexdigest()


def sidecar_bytes(res: nav.NavResult, xml_text: str | bytes) -> bytes:
    """The sidecar file's bytes (deterministic: the same result gives the same bytes)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, version=np.int32(NAV_VERSION), xml_sha256=np.asarray(digest(xml_text)),
                        **{f: np.asarray(getattr(res, f)) for f in _FIELDS})
    return buf.getvalue()


def write_sidecar(path: Path, res: nav.NavResult, xml_text: str | bytes) -> None:
    """Write a sidecar atomically (a temporary file beside it, then renamed)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(sidecar_bytes(res, xml_text))
    tmp.replace(path)


def read_sidecar(path: Path, xml_text: str | bytes) -> nav.NavResult | None:
    """The sidecar's NavResult, or None when it is missing, stale or unreadable."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if int(data["version"]) != NAV_VERSION or str(data["xml_sha256"]) != digest(xml_text):
                return None
            return nav.NavResult(**{f: data[f] for f in _FIELDS})
    except (OSError, ValueError, KeyError):
        return None
