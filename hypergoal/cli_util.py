"""Shared command-line plumbing, the same for every hypergoal command.

- Exit codes: one table (:data:`EXIT_CODES`), rendered into each command's ``--help`` by :func:`make_parser`.
- Errors: a :class:`HypergoalError` (or an argparse usage error) prints ``error: <sentence>`` on stderr and exits
  with its code, no traceback.
- ``--json``: stdout carries exactly one JSON document, on success and on failure; everything a command prints
  while it runs goes to stderr. :func:`run_cli` writes that document, from :func:`print_summary` or the error.
- ``--log-level``: the level of the ``logging`` records the command and its libraries write to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
import textwrap
from collections.abc import Callable, Iterator
from typing import Any

from hypergoal.errors import HypergoalError, UsageError

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_TIMEOUT = 3  # hypergoal-run: no goal within the step limit
EXIT_EXPERT_FAILED = 3  # hypergoal-sim demo: the scripted expert did not finish its task
EXIT_SAFETY_STOP = 4  # a safety stop or a fault of the arm or its link

#: what each exit code means, for every command; a command lists the codes it can return (and may say what
#: success or code 3 means for it) in its --help
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success",
    EXIT_ERROR: "bad input or setup error: one sentence on stderr says what was wrong and what to do; nothing "
                "moved and nothing was half-written",
    EXIT_USAGE: "usage error: a missing, unknown or invalid option",
    3: "the task was not done in time",
    EXIT_SAFETY_STOP: "safety stop or fault: e-stop, no fresh observations, or the arm or its link failed; the "
                      "arm holds position",
    EXIT_INTERRUPTED: "stopped with Ctrl-C (the arm holds position; finished results are kept)",
}

LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")
LOG_FORMAT = "%(asctime)s %(name)s %(levelname)s: %(message)s"

_pending_document: list[dict] | None = None  # set by run_cli while a --json command runs


class Parser(argparse.ArgumentParser):
    """argparse with usage errors raised as :class:`UsageError` (exit 2, and a JSON document under --json)."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help).")


def exit_epilog(codes: tuple[int, ...], meanings: dict[int, str] | None = None) -> str:
    """The ``Exit codes:`` block of a --help: ``codes`` from :data:`EXIT_CODES`, ``meanings`` overriding some."""
    meanings = {**EXIT_CODES, **(meanings or {})}
    return "exit codes:\n" + "\n".join(textwrap.fill(meanings[code], 79, initial_indent=f"  {code:<4d} ",
                                                      subsequent_indent=" " * 7) for code in codes)


def make_parser(prog: str, description: str, *, codes: tuple[int, ...] = (EXIT_OK, EXIT_ERROR, EXIT_USAGE),
                meanings: dict[int, str] | None = None, log_level: str = "WARNING",
                json_option: bool = True) -> Parser:
    """A command's parser with the exit-code epilog, ``--log-level`` and (``json_option``) ``--json``."""
    p = Parser(prog=prog, description=description, epilog=exit_epilog(codes, meanings),
               formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_options(p, log_level=log_level, json_option=json_option)
    return p


def add_common_options(p: argparse.ArgumentParser, *, log_level: str = "WARNING", json_option: bool = True) -> None:
    """``--log-level`` and ``--json`` on ``p`` (a parser or a subcommand's parser)."""
    p.add_argument("--log-level", choices=LOG_LEVELS, default=log_level, type=str.upper,
                   help=f"log records of this level and above go to stderr (default {log_level})")
    if json_option:
        p.add_argument("--json", action="store_true",
                       help="print exactly one JSON document on stdout (the summary, or the error with its exit "
                            "code); human text goes to stderr")


def parse_args(p: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """Parse ``argv`` and set up ``logging`` on stderr at ``--log-level``."""
    args = p.parse_args(argv)
    logging.basicConfig(level=getattr(args, "log_level", "WARNING"), format=LOG_FORMAT, stream=sys.stderr,
                        force=True)
    return args


def run_cli(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run ``main``; a :class:`HypergoalError` prints ``error: <sentence>`` and exits with its code.

    With ``--json`` in ``argv``, whatever ``main`` prints goes to stderr and stdout gets one JSON document: the
    summary :func:`print_summary` was given, or ``{"result": "error", "error": ..., "exit_code": ...}``."""
    global _pending_document
    as_json = "--json" in (sys.argv[1:] if argv is None else argv)
    stdout, error = sys.stdout, None
    _pending_document = [] if as_json else None
    try:
        with _everything_to_stderr() if as_json else contextlib.nullcontext():
            try:
                code = main(argv)
            except HypergoalError as err:
                print(f"error: {err}", file=sys.stderr)
                code, error = err.exit_code, str(err)
            except KeyboardInterrupt:
                print("interrupted.", file=sys.stderr)
                code, error = EXIT_INTERRUPTED, "interrupted"
            except SystemExit as exit_:  # --help
                code = exit_.code if isinstance(exit_.code, int) else EXIT_ERROR
        if as_json:
            if error is not None or not _pending_document:
                document = {"result": "ok" if code == EXIT_OK else "error", "error": error, "exit_code": code}
            else:
                document = _pending_document[-1]
            print(json.dumps(document, sort_keys=True, default=_jsonable), file=stdout)
        return code
    finally:
        _pending_document = None


@contextlib.contextmanager
def _everything_to_stderr() -> Iterator[None]:
    """Send to stderr what is printed to stdout, by Python and by native code alike (Zenoh's own log lines are
    written to file descriptor 1 by its Rust logger), while a ``--json`` command runs; fd 1 is restored after, for
    the JSON document. Where sys.stdout is not the process's fd 1 (captured in process), only Python's prints move."""
    try:
        native = sys.stdout.fileno() == 1 and sys.stderr.fileno() == 2
    except (AttributeError, OSError, ValueError):
        native = False
    saved = None
    if native:
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        if saved is not None:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved, 1)
            os.close(saved)


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return value.tolist()
    return str(value)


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
    """The command's result: ``lines`` for people, ``summary`` as the JSON document with ``--json`` (then the
    lines go to stderr)."""
    for line in lines:
        print(line, file=sys.stderr if as_json else sys.stdout)
    if not as_json:
        return
    if _pending_document is not None:
        _pending_document.append(summary)
    else:  # called outside run_cli
        print(json.dumps(summary, sort_keys=True, default=_jsonable))
