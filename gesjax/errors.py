"""User errors: bad input that a command reports in one line, with exit status 2.

Code raises ``UserError`` (or a subclass) where the input is wrong: a flag, a file, a
directory. ``run(main, argv)`` is every command's entry point: it turns a user error into one
line ``error: ...`` on stderr and exit status 2; any other exception keeps its traceback, so
a bug is never dressed up as bad input.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Sequence

#: The exit status of a command stopped by bad input (argparse's own usage status).
EXIT_USER_ERROR = 2


class UserError(Exception):
    """Bad input, named in a one-line message: the flag or file, and the problem."""


class ResumeError(UserError):
    """A run cannot be resumed as asked (a flag it cannot change, a bad config.json)."""


class OutputError(UserError):
    """An output path cannot be written, or holds something a command must not replace."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are UserErrors: one line, not a usage block."""

    def error(self, message):
        raise UserError(f"{self.prog}: {message} (see --help)")


def expected_errors() -> tuple[type[BaseException], ...]:
    """What a command reports as bad input: UserError and SceneError (a scene file that does
    not load; imported here, late, since the scenes stage sits above this module)."""
    from gesjax.scenes.loader import SceneError
    return UserError, SceneError


def one_line(message: str) -> str:
    """``message`` on one line: its lines joined by '; '."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())


def report(message: str) -> int:
    """Print ``error: message`` (one line) on stderr; the exit status of a user error."""
    print(f"error: {one_line(message)}", file=sys.stderr, flush=True)
    return EXIT_USER_ERROR


def run(main: Callable[[Sequence[str] | None], object], argv: Sequence[str] | None = None) -> int:
    """``main(argv)``'s exit status (0 unless it returns an int), a user error (or a
    ``SystemExit`` carrying a message) reported in one line as status 2."""
    try:
        status = main(argv)
        return status if isinstance(status, int) else 0
    except SystemExit as e:
        if isinstance(e.code, str):
            return report(e.code)
        raise
    except expected_errors() as e:
        return report(str(e))
