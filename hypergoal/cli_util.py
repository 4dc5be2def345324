"""Shared command-line plumbing: errors become one sentence on stderr and a documented exit code."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from hypergoal.errors import HypergoalError

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_EXPERT_FAILED = 3  # hypergoal-sim demo: the scripted expert did not finish its task


def run_cli(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run ``main``; a :class:`HypergoalError` prints ``error: <sentence>`` and exits with its code."""
    try:
        return main(argv)
    except HypergoalError as err:
        print(f"error: {err}", file=sys.stderr)
        return err.exit_code


def positive_int(text: str) -> int:
    """argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def print_summary(lines: list[str], summary: dict[str, Any], as_json: bool) -> None:
    """Print the short human summary, and with ``--json`` one JSON object as the last line."""
    for line in lines:
        print(line)
    if as_json:
        print(json.dumps(summary, sort_keys=True))
