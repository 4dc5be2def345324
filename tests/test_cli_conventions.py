"""The conventions every hypergoal command follows (hypergoal/cli_util.py): --json is exactly one JSON document on
stdout on success and on failure; --help lists the exit codes and explains every option; --log-level everywhere;
drops and sequence gaps logged as they happen; recorded videos are VP9 (they play in a web browser)."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import logging
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from hypergoal.cli_util import EXIT_CODES
from hypergoal.commands import COMMANDS as CONSOLE_COMMANDS
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.drivers.zenoh_arm import ZenohArm
from hypergoal.video import write_video
from hypergoal.wire import DropCounter

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "pick_place" / "goal.png"
#: every command's module: the console commands of hypergoal/commands.py, and python -m hypergoal.evaluation.rollout
COMMANDS = sorted({c.target.split(":")[0].removeprefix("hypergoal.") for c in CONSOLE_COMMANDS.values()}
                  | {"evaluation.rollout"})


def _json_tool(stdout: str) -> dict:
    """``stdout`` through ``python -m json.tool`` (which refuses anything but one JSON document), parsed."""
    tool = subprocess.run([sys.executable, "-m", "json.tool"], input=stdout, capture_output=True, text=True)
    assert tool.returncode == 0, (stdout, tool.stderr)
    return json.loads(tool.stdout)


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=180)


def test_run_json_is_one_document_on_success(tmp_path):
    proc = _run("--goal", GOAL, "--max-steps", 5, "--fast", "--json")
    assert proc.returncode == 3, proc.stderr
    document = _json_tool(proc.stdout)
    assert document["result"] == "timeout" and document["steps"] == 5 and document["exit_code"] == 3
    assert "after 5 steps" in proc.stderr  # the human summary moved to stderr


@pytest.mark.parametrize("args,code,phrase", [
    (["--goal", "missing.png"], 1, "no goal image"),
    (["--goal", GOAL, "--bundle", "no/such/bundle"], 1, "bundle"),
    (["--goal", GOAL, "--max-steps", "0"], 2, "--max-steps"),
    ([], 2, "--goal"),
    (["--goal", GOAL, "--robot-speed", "3"], 2, "unrecognized arguments"),
])
def test_run_json_is_one_document_on_failure(tmp_path, args, code, phrase):
    proc = _run(*args, "--json")
    assert proc.returncode == code, proc.stderr
    document = _json_tool(proc.stdout)
    assert document == {"result": "error", "exit_code": code, "error": document["error"]}
    assert phrase in document["error"]
    assert proc.stderr.strip() == f"error: {document['error']}"  # the same sentence for people, and no traceback



def test_native_log_lines_never_reach_the_json_document():
    """Zenoh's Rust logger writes to file descriptor 1, not through sys.stdout; under --json its lines (here at debug
    level, from a real Zenoh session opened inside the command) must land on stderr, stdout stays one document."""
    script = (
        "import zenoh\n"
        "from hypergoal.cli_util import run_cli, print_summary\n"
        "def main(argv):\n"
        "    zenoh.init_log_from_env_or('debug')\n"
        "    config = zenoh.Config()\n"
        "    config.insert_json5('scouting/multicast/enabled', 'false')\n"
        "    config.insert_json5('listen/endpoints', '[\"tcp/127.0.0.1:0\"]')\n"
        "    zenoh.open(config).close()\n"
        "    print_summary(['opened and closed'], {'result': 'ok', 'exit_code': 0}, True)\n"
        "    return 0\n"
        "raise SystemExit(run_cli(main, ['--json']))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert _json_tool(proc.stdout) == {"result": "ok", "exit_code": 0}
    assert "zenoh" in proc.stderr and "DEBUG" in proc.stderr  # the native lines went to stderr, not lost

def _parser_of(module: str, argv: list[str]) -> argparse.ArgumentParser:
    """The parser a command's main() builds, caught as it prints its help."""
    caught = []
    original = argparse.ArgumentParser.print_help

    def catch(self, file=None):
        caught.append(self)
        original(self, io.StringIO())

    mod = importlib.import_module(f"hypergoal.{module}")
    argparse.ArgumentParser.print_help = catch
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            mod.main([*argv, "--help"])
    finally:
        argparse.ArgumentParser.print_help = original
    return caught[-1]


def _subcommands(p: argparse.ArgumentParser) -> list[str]:
    return [name for a in p._actions if isinstance(a, argparse._SubParsersAction) for name in a.choices]


@pytest.mark.parametrize("module", COMMANDS)
def test_every_help_lists_the_exit_codes_and_explains_every_option(module):
    top = _parser_of(module, [])
    parsers = [top] + [_parser_of(module, [name]) for name in _subcommands(top)]
    for p in parsers:
        help_text = p.format_help()
        assert "exit codes:" in help_text, p.prog
        epilog = help_text.split("exit codes:", 1)[1]
        listed = [int(line.split()[0]) for line in epilog.splitlines() if line[:6].strip().isdigit()]
        assert listed[:3] == [0, 1, 2] and set(listed) <= set(EXIT_CODES), (p.prog, listed)
        options = [a for a in p._actions if not isinstance(a, argparse._HelpAction)]
        unexplained = [a.option_strings or a.dest for a in options if not a.help or a.help == argparse.SUPPRESS]
        assert not unexplained, (p.prog, unexplained)
        dests = {a.dest for a in top._actions} | {a.dest for a in options}
        assert "log_level" in dests, p.prog


def test_drops_are_logged_as_they_happen(caplog):
    drops = DropCounter()
    with caplog.at_level(logging.DEBUG, logger="hypergoal.wire"):
        for _ in range(12):
            drops.count("bad_magic")
    records = [r for r in caplog.records if r.name == "hypergoal.wire"]
    assert len(records) == 12 and "bad_magic (12 so far)" in records[-1].getMessage()
    assert [r.levelno for r in records] == [logging.WARNING] * 10 + [logging.DEBUG] * 2


def test_joint_state_sequence_gaps_are_counted_and_logged(caplog):
    """The Zenoh driver's state handler, fed sequence numbers as the arm's publisher would number them."""
    arm = ZenohArm(load_arm_config("zenoh"))  # not connected: only its receive path is used
    with caplog.at_level(logging.WARNING, logger="hypergoal.drivers"):
        for seq in (1, 2, 3, 7, 8, 8, 9, (1 << 32) - 1, 0, 1):  # 4-6 missing, 8 twice, a restart, a wrap
            arm._on_state(np.zeros(7), 0.0, seq, 0, 0)
    assert arm.state_seq_gaps == 3 and arm.states_missed == 3
    messages = [r.getMessage() for r in caplog.records if r.name == "hypergoal.drivers"]
    assert len(messages) == 3
    assert "jumped from 3 to 7" in messages[0] and "went back from 8 to 8" in messages[1]
    assert "went back from 9 to 4294967295" in messages[2]  # then 2**32 - 1 -> 0 -> 1 is no gap: the wrap


def test_videos_are_vp9_and_read_back(tmp_path):
    frames = [np.full((32, 48, 3), (k * 20, 255 - k * 20, 90), np.uint8) for k in range(12)]
    path = tmp_path / "v.mp4"
    write_video(path, frames, 20.0, (48, 32))
    assert b"vp09" in path.read_bytes()  # the MP4 sample entry of VP9 (ISO BMFF binding), which browsers play
    video = cv2.VideoCapture(str(path))
    read = []
    while True:
        ok, frame = video.read()
        if not ok:
            break
        read.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    assert len(read) == 12
    assert np.abs(read[5].astype(int) - frames[5]).mean() < 6  # lossy, but the same picture
