"""The one way `segame`'s detector subcommands tell an input they refuse: one line on stderr, exit status 2.
Imports nothing heavy: `segame --help` loads the subcommands' parsers, which name this module."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

EXIT_BAD_INPUT = 2  # the `segame` CLI's code for an input it refuses


def reporting(run: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """run(args), with a ValueError or OSError (a file, field or argument refused) told in one line (exit 2)."""
    try:
        return run(args)
    except (ValueError, OSError) as exc:
        print(f"segame: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
