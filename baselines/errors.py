"""Problems with a user's input, reported as one line without a traceback."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

__all__ = ["UserError", "run_command"]


class UserError(Exception):
    """A bad flag value, unknown name, unusable run directory or corrupt file, explained in its message."""


def run_command(command: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Run a CLI command, reporting a :class:`UserError` as ``error: ...`` on stderr (exit code 2) and an
    interrupt as exit code 130, without tracebacks."""
    try:
        return command(args)
    except UserError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
