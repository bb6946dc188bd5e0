"""Sets of output files that appear complete or not at all.

``staged(target, flag)`` yields a fresh temporary directory beside ``target``; a command
writes every file of its output there, and only when all of them are written are they moved
into ``target`` (the whole directory in one rename when ``target`` does not exist yet, else
file by file with ``os.replace``, each atomic). A failure on the way leaves ``target``
exactly as it was, and no directory behind where there was none.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from gesjax.errors import OutputError
from gesjax.files import check_writable

#: How a staging directory is named (it is hidden, and removed on success or failure).
STAGING_PREFIX = ".staging-"


def existing_ancestor(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists():
        path = path.parent
    return path


def check_target(target: Path | str, flag: str) -> Path:
    """``target`` as a Path, or an OutputError naming ``flag`` when it cannot become (or be
    written as) a directory: a file in the way, no permission."""
    target = Path(target)
    base = existing_ancestor(target)
    if not base.is_dir():
        raise OutputError(f"{flag} {target}: {base} is a file, not a directory")
    check_writable(base, flag, None if base == Path(os.path.abspath(target)) else target)
    return target


def publish(staging: Path, target: Path) -> None:
    """Move every file under ``staging`` to the same place under ``target``."""
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        os.rename(staging, target)
        return
    for path in sorted(p for p in staging.rglob("*") if p.is_file()):
        dest = target / path.relative_to(staging)
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, dest)


@contextlib.contextmanager
def staged(target: Path | str, flag: str) -> Iterator[Path]:
    """A fresh directory to write ``target``'s files into, published into ``target`` when the
    block ends without an exception and removed either way. It lies inside ``target`` when
    that exists (a rename never leaves its file system), else in its nearest existing ancestor."""
    target = check_target(target, flag)
    staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=existing_ancestor(target)))
    try:
        yield staging
        publish(staging, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def refuse_foreign(target: Path | str, allowed: set[str], what: str, flag: str) -> None:
    """An OutputError naming ``flag`` when ``target`` holds a file (relative path) outside
    ``allowed``: a command rewrites only its own kind of output, never, say, a training run."""
    target = Path(target)
    if not target.is_dir():
        return
    foreign = sorted(str(p.relative_to(target)) for p in target.rglob("*")
                     if p.is_file() and str(p.relative_to(target)) not in allowed
                     and not p.relative_to(target).parts[0].startswith(STAGING_PREFIX))
    if foreign:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise OutputError(f"{flag} {target}: holds {foreign[0]}{more}, which {what} never writes; "
                          "give an empty or new directory")
