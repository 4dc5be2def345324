"""Fuzz every decoder and command-line input with a seeded random generator, and every decoded command through the
arm side's command path.

    python bench/fuzz_decoders.py [--cases 100000] [--seed 0] [--only NAME ...] [--json FILE]

Each target takes ``--cases`` inputs: mutations of a valid input (bit flips, byte writes, truncation, insertion,
deletion, splices, special numbers written over 4 or 8 bytes) and inputs built from scratch. The count a target
passes is how many inputs ended as a value or as one of its documented errors; anything else (a crash) is counted
and its first three inputs printed. Targets:

- ``zenoh_command``, ``zenoh_state``, ``zenoh_image``, ``zenoh_control``, ``zenoh_estop``: the native payload
  decoders of hypergoal.wire (documented error: WireError);
- ``can_frames``: hypergoal.can_wire.decode_frame and the arm's GroupAssembler for the command group (WireError);
- ``ros2_command``, ``ros2_attachment``: hypergoal.ros2 CDR decoders for Float64MultiArray and JointTrajectory
  commands and rmw_zenoh attachments (WireError);
- ``goal_json``: hypergoal.goal_scene.read_goal_scene on a file (GoalInputError);
- ``manifest``: hypergoal.manifest.read_manifest on a bundle folder (BundleError);
- ``arm_config``, ``robot_description``: hypergoal.drivers.arm_config.load_arm_config and hypergoal.robot.load_robot
  on a file (ConfigError);
- ``cli_run``, ``cli_bridge``: the argument values of hypergoal-run (its parser, then the limits LoopConfig puts on
  --rate-hz and --max-steps against the shipped pick_place bundle) and of hypergoal-bridge (its parser); documented:
  exit 2 from argparse, or UsageError/HypergoalError.

Every command that decodes (``zenoh_command``, ``can_frames``, ``ros2_command``) then goes through the arm side as
the bridge runs it: the transport's finite check, ``CommandGate.submit``/``decide``, ``MissedCommandStop`` and
``SimArm.apply`` (the MotionLimiter, then real MuJoCo physics for one control period; commands are skipped at
random so the watchdog and the missed-command stop act too). Asserted per command: the applied targets lie inside
the joint limits the arm publishes (ctl/info ``limits``), no joint's applied target moves faster than its published
velocity limit, and the measured position after physics, reported as the largest excursion beyond the range.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import shutil
import struct
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
SPECIAL_F32 = [float("nan"), float("inf"), -float("inf"), 0.0, -0.0, 1e30, -1e30, 3.4e38, -3.4e38, 1e-45, 2147.0,
               -2147.0, 2.8973, -2.8973, 3.0, -3.1]
SPECIAL_INTS = [0, 1, -1, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF, 2**63 - 1,
                2**64 - 1]
WEIRD_VALUES = [None, True, False, 0, -1, 1, 2**63, -(2**63), 10**30, 1e308, float("nan"), float("inf"),
                -float("inf"), 1e-320, "", "abc", "d9", "../../etc/passwd", "\n", "x" * 5000, [], [1, 2], {}, {"a": 1},
                [[[[[]]]]], "1e-2", "0x10", -0.0, 3.5, "tls/127.0.0.1:1", "tcp/1.2.3.4:99999"]


# -- mutations ---------------------------------------------------------------------------------------------------------
def mutate_bytes(rng: np.random.Generator, data: bytes) -> bytes:
    """One to four random edits of ``data``, or (one time in ten) random bytes of random length."""
    if rng.random() < 0.1 or not data:
        return rng.bytes(int(rng.integers(0, 2 * len(data) + 64)))
    buf = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        op = int(rng.integers(0, 8))
        pos = int(rng.integers(0, len(buf) + 1)) if buf else 0
        if op == 0 and buf:  # flip a bit
            i = min(pos, len(buf) - 1)
            buf[i] ^= 1 << int(rng.integers(0, 8))
        elif op == 1 and buf:  # write a byte
            buf[min(pos, len(buf) - 1)] = int(rng.integers(0, 256))
        elif op == 2:  # truncate
            del buf[pos:]
        elif op == 3:  # insert random bytes
            buf[pos:pos] = rng.bytes(int(rng.integers(1, 17)))
        elif op == 4:  # delete a range
            del buf[pos:pos + int(rng.integers(1, 17))]
        elif op == 5 and len(buf) >= 4:  # a special float32 over 4 bytes
            i = int(rng.integers(0, len(buf) - 3))
            buf[i:i + 4] = struct.pack("<f", SPECIAL_F32[int(rng.integers(len(SPECIAL_F32)))])
        elif op == 6 and len(buf) >= 8:  # a special integer over 4 or 8 bytes
            width = 8 if rng.random() < 0.5 else 4
            i = int(rng.integers(0, len(buf) - width + 1))
            value = SPECIAL_INTS[int(rng.integers(len(SPECIAL_INTS)))] % (1 << (8 * width))
            buf[i:i + width] = value.to_bytes(width, "little")
        elif op == 7 and buf:  # splice a copy of a chunk
            j = int(rng.integers(0, len(buf)))
            buf[pos:pos] = buf[j:j + int(rng.integers(1, 33))]
    return bytes(buf)


def random_joints(rng: np.random.Generator, n: int) -> np.ndarray:
    """Joint values that hit the arm's checks: inside and outside the range, huge, non-finite."""
    kind = rng.random()
    if kind < 0.4:
        return rng.uniform(-3.5, 3.5, n)
    if kind < 0.6:
        return rng.uniform(-1e4, 1e4, n) * rng.choice([1e-3, 1, 1e26], n)
    values = rng.uniform(-3.0, 3.0, n)
    k = rng.integers(0, n, int(rng.integers(1, n + 1)))
    values[k] = rng.choice(SPECIAL_F32, k.size)
    return values


def mutate_doc(rng: np.random.Generator, doc):
    """A copy of a YAML/JSON document with one to three leaves replaced, keys deleted or added, or lists resized."""
    doc = copy.deepcopy(doc)
    for _ in range(int(rng.integers(1, 4))):
        paths = list(_paths(doc))
        if not paths:
            return _weird(rng)
        path = paths[int(rng.integers(len(paths)))]
        parent, key = _walk(doc, path[:-1]), path[-1]
        op = rng.random()
        if op < 0.6:
            parent[key] = _weird(rng)
        elif op < 0.7 and isinstance(parent, dict):
            del parent[key]
        elif op < 0.8 and isinstance(parent, dict):
            parent[f"unknown_{int(rng.integers(100))}"] = _weird(rng)
        elif op < 0.9 and isinstance(parent[key], list):
            parent[key] = parent[key][: int(rng.integers(0, len(parent[key]) + 1))] * int(rng.integers(1, 3))
        elif isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * float(rng.choice([-1, 0, 1e-9, 1e9, 1e300]))
        else:
            parent[key] = str(parent[key])
    return doc


def _dump_yaml(doc) -> str:
    """YAML text of a generated document (libyaml's emitter: generating inputs should not cost more than reading)."""
    return yaml.dump(doc, Dumper=yaml.CSafeDumper)


def _weird(rng: np.random.Generator):
    """A fresh copy of one of WEIRD_VALUES (never the shared object, which later edits would change)."""
    return copy.deepcopy(WEIRD_VALUES[int(rng.integers(len(WEIRD_VALUES)))])


def _paths(node, prefix=()):
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        yield (*prefix, key)
        yield from _paths(value, (*prefix, key))


def _walk(node, path):
    for key in path:
        node = node[key]
    return node


def doc_text(rng: np.random.Generator, doc, dump: Callable[[object], str]) -> bytes:
    """A document as file bytes: the mutated document dumped (most cases), or the valid text with its bytes edited."""
    if rng.random() < 0.75:
        try:
            return dump(mutate_doc(rng, doc)).encode()
        except (ValueError, OverflowError, TypeError, yaml.YAMLError):
            pass
    return mutate_bytes(rng, dump(doc).encode())


# -- the arm side ------------------------------------------------------------------------------------------------------
class ArmSide:
    """The bridge's command path without its transports: finite check, gate, missed-command stop, SimArm.apply."""

    def __init__(self, rng: np.random.Generator):
        from hypergoal.drivers.arm_config import load_arm_config
        from hypergoal.sim_bridge.arm_limits import MissedCommandStop
        from hypergoal.sim_bridge.command_gate import CommandGate
        from hypergoal.sim_bridge.sim_arm import SimArm

        config = load_arm_config("zenoh", insecure=True)
        self.rng = rng
        self.sim = SimArm(robot=config.robot)
        self.sim.reset("pick_place", "d0", 0, render=False)
        self.gate = CommandGate(config.command_timeout_s)
        self.gate.reset(1.0)
        self.missed = MissedCommandStop(config.robot.missed_command_periods_max)
        info = self.sim.limiter.info()  # what ctl/info publishes under "limits"
        self.lower, self.upper = np.asarray(info["joint_lower_rad"]), np.asarray(info["joint_upper_rad"])
        self.step_max = np.asarray(info["joint_velocity_max_rad_s"]) * info["period_s"]
        self.period_ns = int(round(info["period_s"] * 1e9))
        self.now_ns = 10**12
        self.seq = 0
        self.last_applied = self.sim.limiter.applied_rad
        self.applied = self.outside = self.too_fast = self.dropped_non_finite = 0
        self.worst_excursion_rad = 0.0

    def command(self, joints_rad: np.ndarray, gripper: float, source: str) -> None:
        """One decoded command, then one control period (sometimes one to twenty periods with no command)."""
        from hypergoal.sim_bridge.command_gate import Command

        if not (np.all(np.isfinite(joints_rad)) and np.isfinite(gripper)):  # the transports' _submit check
            self.dropped_non_finite += 1
        else:
            self.seq += 1
            self.gate.submit(Command(np.asarray(joints_rad, np.float64), float(gripper), source, self.seq,
                                     self.now_ns))
        for _ in range(1 if self.rng.random() < 0.95 else int(self.rng.integers(2, 21))):
            self.tick()

    def tick(self) -> None:
        from hypergoal.wire import StateFlag

        self.now_ns += self.period_ns
        measured = self.sim.joint_pos_rad()
        targets, gripper, flags = self.gate.decide(self.now_ns, measured)
        hold = self.missed.check(self.gate.newest_arrival_ns(), self.sim.limiter.moving, measured)
        if hold is not None:
            targets, flags = hold, flags | StateFlag.HOLDING
        applied, _ = self.sim.apply(targets, gripper, hold=bool(flags & StateFlag.HOLDING))
        self.applied += 1
        tol = 1e-9
        if np.any(applied < self.lower - tol) or np.any(applied > self.upper + tol) or not np.all(np.isfinite(applied)):
            self.outside += 1
        holding = bool(flags & StateFlag.HOLDING)
        if not holding and np.any(np.abs(applied - self.last_applied) > self.step_max * (1 + 1e-6) + tol):
            self.too_fast += 1
        self.last_applied = np.asarray(applied, np.float64)
        pos = self.sim.joint_pos_rad()
        self.worst_excursion_rad = max(self.worst_excursion_rad, float(np.max(np.maximum(self.lower - pos, 0.0))),
                                       float(np.max(np.maximum(pos - self.upper, 0.0))))

    def summary(self) -> dict:
        return {"control_periods": self.applied, "applied_outside_limits": self.outside,
                "applied_faster_than_velocity_limit_outside_holds": self.too_fast,
                "commands_dropped_non_finite": self.dropped_non_finite,
                "measured_excursion_beyond_range_max_rad": round(self.worst_excursion_rad, 5),
                "limiter_counts": self.sim.limiter.stats(), "missed_command_holds": self.missed.holds,
                "watchdog_holds": self.gate.watchdog_holds}


# -- targets -----------------------------------------------------------------------------------------------------------
class Targets:
    """Each target: ``name -> (make_input(rng), run(input))``; ``run`` raises only documented errors."""

    def __init__(self, rng: np.random.Generator, folder: Path, arm: ArmSide | None):
        from hypergoal.can_wire import CanId
        from hypergoal.errors import HypergoalError
        from hypergoal.wire import WireError

        self.rng, self.folder, self.arm = rng, folder, arm
        self.n = 7
        self.wire_error = (WireError,)
        self.file_errors = (HypergoalError,)
        self.can_ids = [int(c) for c in CanId] + [0, 0x7FF, 0x123]

    # ---- Zenoh payloads
    def _header_fields(self) -> dict:
        return {"source": int(self.rng.integers(1, 2**32)), "seq": int(self.rng.integers(0, 2**32)),
                "stamp_ns": int(self.rng.integers(0, 2**63))}

    def zenoh_command(self):
        from hypergoal.wire import Kind, decode_joints, encode_header

        def make(rng):  # built by hand: the encoder itself refuses non-finite values
            body = np.append(random_joints(rng, self.n), rng.uniform(-2, 2)).astype("<f4").tobytes()
            valid = encode_header(Kind.JOINT_COMMAND, **self._header_fields()) + body
            return valid if rng.random() < 0.3 else mutate_bytes(rng, valid)

        def run(payload):
            _, joints, gripper = decode_joints(payload, Kind.JOINT_COMMAND, self.n)
            if self.arm is not None:
                self.arm.command(joints, gripper, "zenoh:fuzz")
        return make, run, self.wire_error

    def zenoh_state(self):
        from hypergoal.wire import Kind, decode_joints, encode_joints

        def make(rng):
            valid = encode_joints(Kind.JOINT_STATE, rng.uniform(-3, 3, self.n), 0.5, **self._header_fields(),
                                  flags=int(rng.integers(0, 256)))
            return mutate_bytes(rng, valid)
        return make, lambda p: decode_joints(p, Kind.JOINT_STATE, self.n), self.wire_error

    def zenoh_image(self):
        from hypergoal.wire import decode_image, encode_image

        def make(rng):
            h, w = int(rng.integers(1, 40)), int(rng.integers(1, 40))
            image = rng.integers(0, 256, (h, w, int(rng.choice([1, 3, 4]))), dtype=np.uint8)
            return mutate_bytes(rng, encode_image(image, **self._header_fields()))
        return make, decode_image, self.wire_error

    def zenoh_control(self):
        from hypergoal.wire import decode_control, encode_control

        def make(rng):
            message = mutate_doc(rng, {"task": "pick_place", "difficulty": "d0", "seed": 3, "x": [1, {"y": 2}]})
            try:
                valid = encode_control(message if isinstance(message, dict) else {"v": message},
                                       **self._header_fields())
            except (ValueError, TypeError):
                valid = encode_control({}, **self._header_fields())
            return mutate_bytes(rng, valid) if rng.random() < 0.7 else valid
        return make, decode_control, self.wire_error

    def zenoh_estop(self):
        from hypergoal.wire import decode_estop, encode_estop

        return (lambda rng: mutate_bytes(rng, encode_estop(**self._header_fields()))), decode_estop, self.wire_error

    # ---- CAN
    def can_frames(self):
        from hypergoal.can_wire import Group, GroupAssembler, decode_frame, encode_group

        assembler = GroupAssembler(Group.COMMAND, self.n)
        pending: list = []

        def make(rng):
            if not pending:  # a whole command group, each frame possibly edited, dropped, repeated or reordered
                targets = np.clip(random_joints(rng, self.n), -30, 30)
                try:
                    frames = encode_group(Group.COMMAND, np.nan_to_num(targets), float(rng.uniform(0, 1)),
                                          int(rng.integers(0, 2**16)))
                except Exception:
                    frames = []
                for can_id, data in frames:
                    r = rng.random()
                    if r < 0.15:
                        data = mutate_bytes(rng, bytes(data))
                    elif r < 0.2:
                        can_id = self.can_ids[int(rng.integers(len(self.can_ids)))]
                    elif r < 0.25:
                        continue
                    pending.append((can_id, bytes(data), rng.random() < 0.01))
                if rng.random() < 0.1:
                    rng.shuffle(pending)
                pending.append((self.can_ids[int(rng.integers(len(self.can_ids)))], rng.bytes(int(rng.integers(0, 9))),
                                rng.random() < 0.05))
            return pending.pop(0)

        def run(frame):
            can_id, data, extended = frame
            message = decode_frame(can_id, data, extended=extended)
            group = assembler.feed(message)
            if group is not None and self.arm is not None:
                self.arm.command(group.joints_rad, group.gripper, "can")
        return make, run, self.wire_error

    # ---- ROS 2
    def ros2_command(self):
        from hypergoal import ros2
        from hypergoal.robot import load_robot

        robot = load_robot("panda")
        names = (*robot.joint_names, ros2.GRIPPER_JOINT)

        def make(rng):
            values = np.append(random_joints(rng, self.n), rng.uniform(-0.1, 0.2))
            if rng.random() < 0.5:
                type_name = ros2.FLOAT64_MULTI_ARRAY
                valid = ros2.encode_cdr(type_name, {"layout": {"dim": [], "data_offset": 0}, "data": values})
            else:
                type_name = ros2.JOINT_TRAJECTORY
                order = rng.permutation(len(names))
                point = {"positions": values[order], "velocities": np.zeros(0), "accelerations": np.zeros(0),
                         "effort": np.zeros(0), "time_from_start": {"sec": 0, "nanosec": 0}}
                valid = ros2.encode_cdr(type_name, {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                                                    "joint_names": [names[i] for i in order], "points": [point]})
            return type_name, (valid if rng.random() < 0.3 else mutate_bytes(rng, valid))

        def run(case):
            type_name, payload = case
            joints, width_m = ros2.decode_joint_command(type_name, payload, robot.joint_names)
            if self.arm is not None:
                self.arm.command(joints, ros2.width_to_fraction(width_m, robot.gripper_width_max_m), "ros2:fuzz")
        return make, run, self.wire_error

    def ros2_attachment(self):
        from hypergoal import ros2

        def make(rng):
            return mutate_bytes(rng, ros2.encode_attachment(int(rng.integers(0, 2**62)), int(rng.integers(0, 2**62)),
                                                            rng.bytes(ros2.GID_SIZE)))
        return make, ros2.decode_attachment, self.wire_error

    # ---- files
    def _file_target(self, name: str, valid_doc, dump, read: Callable[[Path], object]):
        path = self.folder / name

        def make(rng):
            return doc_text(rng, valid_doc, dump)

        def run(data: bytes):
            path.write_bytes(data)
            return read(path)
        return make, run, self.file_errors

    def goal_json(self):
        from hypergoal.goal_scene import read_goal_scene

        doc = json.loads((REPO / "examples" / "pick_place" / "goal.json").read_text())
        return self._file_target("goal.json", doc, lambda d: json.dumps(d, allow_nan=True), read_goal_scene)

    def manifest(self):
        from hypergoal.manifest import read_manifest

        bundle = self.folder / "bundle"
        bundle.mkdir(exist_ok=True)
        source = REPO / "models" / "pick_place_full"
        for f in source.iterdir():
            if f.suffix == ".onnx":
                (bundle / f.name).write_bytes(b"graph")  # read_manifest(verify=False) checks they exist
        doc = yaml.safe_load((source / "manifest.yaml").read_text())
        make, run, errors = self._file_target("bundle/manifest.yaml", doc, _dump_yaml,
                                              lambda p: read_manifest(bundle, verify=False))
        return make, run, errors

    def arm_config(self):
        from hypergoal.config import config_path
        from hypergoal.drivers.arm_config import load_arm_config

        docs = [yaml.safe_load(config_path(f"robots/{n}.yaml").read_text()) for n in ("zenoh", "can")]
        makers = [self._file_target(f"arm{i}.yaml", d, _dump_yaml, load_arm_config)
                  for i, d in enumerate(docs)]

        def make(rng):
            return int(rng.integers(2)), makers[0][0](rng) if rng.random() < 0.5 else makers[1][0](rng)

        def run(case):
            which, data = case
            return makers[which][1](data)
        return make, run, self.file_errors

    def robot_description(self):
        from hypergoal.config import config_path
        from hypergoal.robot import load_robot

        doc = yaml.safe_load(config_path("robots/panda.yaml").read_text())
        return self._file_target("robot.yaml", doc, _dump_yaml, load_robot)

    # ---- command lines
    def _argv(self, rng, options: dict[str, list[str]], required: list[str]) -> list[str]:
        argv = list(required) if rng.random() < 0.95 else []
        for _ in range(int(rng.integers(1, 4))):
            option = list(options)[int(rng.integers(len(options)))]
            pool = options[option]
            value = pool[int(rng.integers(len(pool)))] if rng.random() < 0.6 else _random_token(rng)
            argv += [option] if value is None else [option, value]
        if rng.random() < 0.05:
            argv.append(_random_token(rng))
        return argv

    def cli_run(self):
        from hypergoal.errors import HypergoalError, UsageError
        from hypergoal.runtime.cli import parser
        from hypergoal.runtime.loop import LoopConfig
        from hypergoal.runtime.policy import Policy

        policy = Policy.from_bundle(REPO / "models" / "pick_place_full", threads=1)
        numbers = ["0", "-1", "1", "20", "50", "1000", "1001", "1e9", "nan", "inf", "-inf", "1e-300", "0x10", "5.5",
                   "10000000", "10000001", str(2**63), "", " 7", "٣"]
        options = {"--rate-hz": numbers, "--max-steps": numbers, "--threads": numbers, "--rt-priority": numbers,
                   "--variant": ["full", "goal", "x", ""], "--robot": ["sim", "zenoh", "can", "x.yaml", ""],
                   "--seed": numbers, "--difficulty": ["d0", "d9", ""], "--json": [None], "--fast": [None],
                   "--insecure": [None]}
        p = parser()
        p.exit_on_error = True

        def make(rng):
            return self._argv(rng, options, ["--goal", "goal.png"])

        def run(argv):
            try:
                args = p.parse_args(argv)
            except SystemExit as exit_:
                if exit_.code != 2:
                    raise
                raise UsageError("argparse refused the command line (exit 2).") from None
            if args.max_steps is not None and args.max_steps < 1:
                raise HypergoalError("--max-steps must be at least 1.")
            return LoopConfig.load(policy, rate_hz=args.rate_hz, max_steps=args.max_steps)
        return make, run, (HypergoalError,)

    def cli_bridge(self):
        from hypergoal.errors import HypergoalError, UsageError
        from hypergoal.sim_bridge.bridge import parser

        numbers = ["0", "-1", "3", "1e9", "nan", str(2**70), "", "x"]
        options = {"--transport": ["zenoh", "can", "x", ""], "--task": ["pick_place", "stack", "nope"],
                   "--difficulty": ["d0", "d2", "d9"], "--seed": numbers, "--robot-id": ["panda0", "a/b", "*", ""],
                   "--config": ["x.yaml", ""], "--ros2": [None, "/ns", "bad ns"], "--insecure": [None]}
        p = parser()

        def make(rng):
            return self._argv(rng, options, ["--transport", "zenoh"])

        def run(argv):
            try:
                return p.parse_args(argv)
            except SystemExit as exit_:
                if exit_.code != 2:
                    raise
                raise UsageError("argparse refused the command line (exit 2).") from None
        return make, run, (HypergoalError,)


def _random_token(rng: np.random.Generator) -> str:
    alphabet = "abcxyz019.-_/=+ eE\u00e9\u0663\x00"
    return "".join(alphabet[int(i)] for i in rng.integers(0, len(alphabet), int(rng.integers(0, 12)))).replace(
        "\x00", "")


TARGET_NAMES = ("zenoh_command", "zenoh_state", "zenoh_image", "zenoh_control", "zenoh_estop", "can_frames",
                "ros2_command", "ros2_attachment", "goal_json", "manifest", "arm_config", "robot_description",
                "cli_run", "cli_bridge")


#: a long target reports its counts so far this often [cases] (``progress``), so that a cut-short run keeps them
PROGRESS_CASES = 5000


def fuzz(name: str, targets: Targets, cases: int, rng: np.random.Generator,
         progress: Callable[[dict], None] | None = None) -> dict:
    make, run, documented = getattr(targets, name)()
    ok = refused = 0
    crashes: list[str] = []
    crash_count = 0
    kinds: dict[str, int] = {}  # crashes by exception type and the line that raised it
    t0 = time.perf_counter()
    quiet = io.StringIO()
    for i in range(cases):
        if progress is not None and i and i % PROGRESS_CASES == 0:
            progress({"cases": i, "accepted": ok, "refused_documented": refused, "crashes": crash_count,
                      "crash_kinds": kinds, "crash_examples": crashes, "seconds": round(time.perf_counter() - t0, 1),
                      "partial": True})
        case = make(rng)
        try:
            with contextlib.redirect_stderr(quiet):  # argparse prints each refusal
                run(case)
            quiet.seek(0)
            quiet.truncate()
            ok += 1
        except documented as err:
            message = str(err)
            if "\n" in message.strip() or not message.strip():
                crash_count += 1  # a documented type, but not one sentence
                if len(crashes) < 3:
                    crashes.append(f"{case!r:.300}: {type(err).__name__} not one sentence: {message!r:.300}")
                kind = f"{type(err).__name__} not one sentence"
                kinds[kind] = kinds.get(kind, 0) + 1
            else:
                refused += 1
        except RecursionError as err:
            crash_count += 1
            kinds["RecursionError"] = kinds.get("RecursionError", 0) + 1
            if len(crashes) < 3:
                crashes.append(f"{case!r:.300}: {type(err).__name__}")
        except Exception as err:  # noqa: BLE001 - a crash is what we count
            crash_count += 1
            where = traceback.extract_tb(err.__traceback__)[-1]
            kind = f"{type(err).__name__} at {Path(where.filename).name}:{where.lineno}"
            kinds[kind] = kinds.get(kind, 0) + 1
            if len(crashes) < 3:
                crashes.append(f"{case!r:.300}: {type(err).__name__}: {err!s:.300}\n"
                               f"{traceback.format_exc(limit=-3)[-600:]}")
    return {"cases": cases, "accepted": ok, "refused_documented": refused, "crashes": crash_count,
            "crash_kinds": kinds, "crash_examples": crashes, "seconds": round(time.perf_counter() - t0, 1)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=100_000, help="inputs per target (default 100000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", nargs="*", choices=TARGET_NAMES, default=None)
    p.add_argument("--no-arm", action="store_true", help="decoders only: no arm-side pass of decoded commands")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    warnings.simplefilter("ignore", RuntimeWarning)  # numpy's cast warning for NaN payloads (then refused)
    rng = np.random.default_rng(args.seed)
    folder = Path(tempfile.mkdtemp(prefix="fuzz_"))
    commit = __import__("subprocess").run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                                          text=True).stdout.strip()
    results: dict = {"commit": commit, "seed": args.seed, "cases_per_target": args.cases, "targets": {}}
    try:
        arm = None if args.no_arm else ArmSide(rng)
        targets = Targets(rng, folder, arm)
        for name in args.only or TARGET_NAMES:
            def progress(partial: dict, name: str = name) -> None:
                results["targets"][name] = partial
                if args.json:
                    args.json.parent.mkdir(parents=True, exist_ok=True)
                    args.json.write_text(json.dumps(results, indent=1, default=str) + "\n")
            r = fuzz(name, targets, args.cases, rng, progress)
            results["targets"][name] = r
            print(f"{name:18s} {r['cases']} cases: {r['accepted']} accepted, {r['refused_documented']} refused with "
                  f"a documented error, {r['crashes']} crashes ({r['seconds']} s) {r['crash_kinds'] or ''}",
                  flush=True)
            for example in r["crash_examples"]:
                print("   ", example, flush=True)
            if arm is not None:
                results["arm_side"] = arm.summary()
            if args.json:  # after each target, so that a cut-short run keeps what it measured
                args.json.parent.mkdir(parents=True, exist_ok=True)
                args.json.write_text(json.dumps(results, indent=1, default=str) + "\n")
        if arm is not None:
            results["arm_side"] = arm.summary()
            a = results["arm_side"]
            print(f"arm side: {a['control_periods']} control periods of decoded commands; applied targets outside "
                  f"the published limits {a['applied_outside_limits']}, faster than the velocity limit "
                  f"{a['applied_faster_than_velocity_limit_outside_holds']}; measured excursion beyond the range "
                  f"max {a['measured_excursion_beyond_range_max_rad']} rad; limiter {a['limiter_counts']}; "
                  f"missed-command holds {a['missed_command_holds']}, watchdog holds {a['watchdog_holds']}",
                  flush=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    crashes = sum(r["crashes"] for r in results["targets"].values())
    out_of_limit = results.get("arm_side", {}).get("applied_outside_limits", 0) + results.get("arm_side", {}).get(
        "applied_faster_than_velocity_limit_outside_holds", 0)
    print(f"commit {commit[:12]}, seed {args.seed}: {crashes} crashes, {out_of_limit} out-of-limit motions")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1, default=str) + "\n")
    return 1 if crashes or out_of_limit else 0


if __name__ == "__main__":
    sys.exit(main())
