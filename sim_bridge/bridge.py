"""hypergoal-bridge: the simulated arm as a separate process, speaking docs/protocol.md like a real arm.

    hypergoal-bridge --transport zenoh|can [--robot-id ID] [--scene GOAL_JSON | --task T --difficulty D --seed S]
                     [--config YAML] [--ros2 [NAMESPACE]] [--insecure] [--camera-fault dark|overexposed|blur|frozen]

Each control tick (``control_hz`` of config/sim.yaml, in real time) it applies the newest command — or holds
position (command watchdog, disabled, e-stopped) — advances the simulator one control period, and publishes the
joint state and the camera frame. Joints travel over Zenoh or over CAN (a socketcand endpoint on loopback); the
camera, ``ctl/*`` and liveliness always over Zenoh. The endpoints, robot id and timeouts come from the arm config
(``config/robots/<transport>.yaml``), the same file the runtime reads. With ``--ros2`` the arm is also a ROS 2 node
(docs/ros2.md): joint state and camera on ROS 2 topics, joint commands from them through the same checks. The Zenoh
link is mutual TLS with access control (docs/security.md; ``hypergoal-keys init`` makes the certificates), plain TCP
only with ``--insecure``, which warns at every start. ``--camera-fault`` (a test aid) publishes a faulty camera
instead of the rendered one (:data:`CAMERA_FAULTS`). Exit codes: 0 stopped by SIGINT/SIGTERM, 1 bad setup, 4 the
simulator faulted.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable
import signal
import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

import hypergoal
from hypergoal.cli_util import EXIT_ERROR, EXIT_OK, EXIT_SAFETY_STOP, EXIT_USAGE, make_parser, parse_args, run_cli
from hypergoal.config import load_sim_config
from hypergoal.drivers.arm_config import ArmConfig, load_arm_config, require
from hypergoal.errors import ConfigError, HypergoalError, UsageError
from hypergoal.goal_scene import GoalInputError, read_goal_scene
from hypergoal.ros2 import Ros2Topics
from hypergoal.sim_bridge.arm_limits import MissedCommandStop
from hypergoal.sim_bridge.command_gate import CommandGate
from hypergoal.sim_bridge.tasks import DIFFICULTIES, TASKS, check_difficulty
from hypergoal.wire import PROTOCOL_VERSION, DropCounter, StateFlag, ZenohKeys

TRANSPORTS = ("zenoh", "can")


def _scaled(image: np.ndarray, gain: float) -> np.ndarray:
    return np.clip(image.astype(np.float32) * gain, 0, 255).astype(np.uint8)


#: --camera-fault: what each fault makes of the rendered frame (H, W, 3) uint8; ``frozen`` repeats the first frame
#: after the start or a ctl/reset, byte for byte, with new stamps
CAMERA_FAULTS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "dark": lambda image: _scaled(image, 0.3),
    "overexposed": lambda image: _scaled(image, 2.5),
    "blur": lambda image: cv2.GaussianBlur(image, (0, 0), 3.0),
    "frozen": lambda image: image,
}
#: a status line is logged at most this often [s], and only when a count changed
STATUS_PERIOD_S = 5.0
log = logging.getLogger("hypergoal.bridge")


class BridgeFault(HypergoalError):
    """The simulator failed while running (exit code 4)."""

    exit_code = 4


class Bridge:
    """SimArm + CommandGate + the transports, run at the control rate by :meth:`run`."""

    def __init__(self, config: ArmConfig, transport: str, scene: tuple[str, str, int],
                 ros2_namespace: str | None = None, camera_fault: str | None = None):
        from hypergoal.sim_bridge.sim_arm import SimArm

        self.camera_fault = camera_fault
        self._frozen_image: np.ndarray | None = None
        require(config, "zenoh", "camera", "command_timeout_s")
        if transport == "can":
            require(config, "can", "heartbeat_period_s")
        self.config, self.transport = config, transport
        self.sim_config = load_sim_config()
        self.sim = SimArm(sim_config=self.sim_config, robot=config.robot)
        self.scene = scene
        self.gate = CommandGate(config.command_timeout_s)
        self.missed = MissedCommandStop(config.robot.missed_command_periods_max)
        self.drops = DropCounter()
        self.ticks = self.overruns = 0
        self._reset(*scene)
        self.keys = ZenohKeys(config.robot_id)
        self.can = None
        if transport == "can":
            from hypergoal.sim_bridge.can_node import CanNode

            bus = config.can
            if bus.interface != "socketcand":
                raise ConfigError(f"the bridge serves a socketcand endpoint; set can.interface: socketcand in "
                                  f"{config.path} (got {bus.interface}).")
            if bus.max_connections is None:
                raise ConfigError(f"the bridge's socketcand endpoint needs can.max_connections in {config.path}; "
                                  f"see config/robots/can.yaml.")
            self.can = CanNode(bus.host, bus.port, bus.channel, config.robot.n_joints, self.gate,
                               config.heartbeat_period_s, self.drops, log.info, bus.max_connections).start()
        from hypergoal.sim_bridge.zenoh_node import ZenohNode

        try:
            self.ros2 = (None if ros2_namespace is None
                         else Ros2Topics.for_arm(ros2_namespace or config.robot_id, self.sim_config.camera.name))
            self.zenoh = ZenohNode(config.zenoh, self.keys, self.sim_config.camera.name, config.robot, self.gate,
                                   self.drops, log.info, joints=transport == "zenoh", ros2_topics=self.ros2)
        except HypergoalError:
            if self.can is not None:
                self.can.close()
            raise

    def _reset(self, task: str, difficulty: str, seed: int) -> dict[str, Any]:
        if task not in TASKS:
            raise ConfigError(f"unknown task {task!r}; tasks are: {', '.join(TASKS)}.")
        check_difficulty(difficulty)
        obs = self.sim.reset(task, difficulty, int(seed), render=False)
        self.gate.reset(obs.gripper)
        self.missed.reset()
        self._frozen_image = None
        self.scene = (task, difficulty, int(seed))
        return {"task": task, "difficulty": difficulty, "seed": int(seed)}

    # -- ctl/* ---------------------------------------------------------------------------------------------------------
    def info(self) -> dict[str, Any]:
        robot, cam = self.config.robot, self.sim_config.camera
        return {"protocol_version": PROTOCOL_VERSION, "robot_id": self.config.robot_id, "robot": robot.name,
                "joint_names": list(robot.joint_names), "joint_lower_rad": robot.joint_lower_rad.tolist(),
                "joint_upper_rad": robot.joint_upper_rad.tolist(),
                "joint_velocity_max_rad_s": robot.joint_velocity_max_rad_s.tolist(),
                "limits": {**self.sim.limiter.info(), "missed_command_periods_max": self.missed.periods_max},
                "gripper_width_max_m": robot.gripper_width_max_m,
                "cameras": [{"name": cam.name, "height_px": cam.height_px, "width_px": cam.width_px, "channels": 3}],
                "control_hz": self.sim_config.control_hz, "command_timeout_s": self.config.command_timeout_s,
                "transport": self.transport, "simulated": True,
                "ros2": None if self.ros2 is None else self.ros2.as_dict()}

    def stats(self, parameters: dict[str, str]) -> dict[str, Any]:
        stats = {**self.gate.stats(), "ticks": self.ticks, "overruns": self.overruns, "dropped": self.drops.as_dict(),
                 "task": self.scene[0], "difficulty": self.scene[1], "seed": self.scene[2],
                 "limits": {**self.sim.limiter.stats(), "missed_command_holds": self.missed.holds}}
        if self.can is not None:
            stats["can"] = self.can.stats()
        stats["lease"] = self.zenoh.lease.stats()
        if "arrivals" in parameters:
            stats["arrivals"] = list(self.gate.arrivals)
        return stats

    def _query(self, name: str, message: dict[str, Any], parameters: dict[str, str]) -> dict[str, Any]:
        if name == "info":
            return self.info()
        if name == "success":
            return {"success": bool(self.sim.success())}
        if name == "stats":
            return self.stats(parameters)
        task, difficulty, seed = self.scene
        seed = message.get("seed", seed)
        if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**63:
            raise ConfigError(f"ctl/reset needs seed as a non-negative integer, got {seed!r}.")
        scene = self._reset(str(message.get("task", task)), str(message.get("difficulty", difficulty)), seed)
        log.info(f"reset to {scene['task']} {scene['difficulty']} seed {scene['seed']}")
        return {"ok": True, **scene}

    # -- the loop ------------------------------------------------------------------------------------------------------
    def tick(self) -> None:
        self.zenoh.answer_queries(self._query)
        measured = self.sim.joint_pos_rad()
        targets, gripper, flags = self.gate.decide(time.monotonic_ns(), measured)
        hold = self.missed.check(self.gate.newest_arrival_ns(), self.sim.limiter.moving, measured)
        if hold is not None:
            targets, flags = hold, flags | StateFlag.HOLDING
        self.sim.apply(targets, gripper, hold=bool(flags & StateFlag.HOLDING))
        obs = self.sim.observe()
        flags |= StateFlag.SIMULATED | (StateFlag.SUCCESS if self.sim.success() else 0)
        self.ticks += 1
        stamp_ns = time.monotonic_ns()
        if self.can is not None:
            self.can.publish(obs.joint_pos_rad, obs.gripper, self.ticks, flags, stamp_ns)
        image = obs.image
        if self.camera_fault == "frozen":
            self._frozen_image = image.copy() if self._frozen_image is None else self._frozen_image
            image = self._frozen_image
        elif self.camera_fault is not None:
            image = CAMERA_FAULTS[self.camera_fault](image)
        self.zenoh.publish(obs.joint_pos_rad, obs.gripper, image, self.ticks, flags, stamp_ns)

    def run(self, stop: threading.Event) -> None:
        """Tick at the control rate until ``stop`` is set."""
        period_ns = round(1e9 / self.sim_config.control_hz)
        deadline = time.monotonic_ns()
        last_status, status_at = None, time.monotonic()
        while not stop.is_set():
            try:
                self.tick()
            except Exception as err:  # the simulator itself failed: a fault, not bad input
                raise BridgeFault(f"the simulated arm failed ({type(err).__name__}: {err}); restart the bridge.") \
                    from err
            while self.gate.events:
                log.info(self.gate.events.popleft())
            while self.zenoh.lease.events:
                log.info(self.zenoh.lease.events.popleft())
            status = self._status()
            if status != last_status and time.monotonic() - status_at >= STATUS_PERIOD_S:
                log.info(status)
                last_status, status_at = status, time.monotonic()
            deadline += period_ns
            delay_ns = deadline - time.monotonic_ns()
            if delay_ns < 0:
                self.overruns += 1
                deadline = time.monotonic_ns()
            else:
                stop.wait(delay_ns / 1e9)

    def _status(self) -> str:
        s = self.gate.stats()
        return (f"commands received {s['commands_received']} (missing {s['seq_missing']}, out of order "
                f"{s['out_of_order']}), dropped {self.drops.total}, e-stopped {s['estopped']}, holding "
                f"{s['holding']}, ticks {self.ticks}, overruns {self.overruns}")

    def close(self) -> None:
        log.info(f"stopping: {self._status()}")
        self.zenoh.close()
        if self.can is not None:
            self.can.close()
        self.sim.close()


def parser() -> argparse.ArgumentParser:
    p = make_parser("hypergoal-bridge", "The simulated arm as a separate process.",
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_SAFETY_STOP),
                    meanings={EXIT_OK: "stopped with Ctrl-C or SIGTERM",
                              EXIT_SAFETY_STOP: "the simulator or a transport failed while serving"},
                    log_level="INFO", json_option=False)
    p.add_argument("--transport", required=True, choices=TRANSPORTS, help="how joints travel (camera: Zenoh)")
    p.add_argument("--robot-id", help="override the arm config's robot_id (Zenoh keys hypergoal/<ID>/...)")
    p.add_argument("--scene", metavar="GOAL_JSON",
                   help="set up the scene a goal was made in: the goal.json next to a goal image (or the image "
                        "itself); examples/<task>/goal.json is found in the installed package too")
    p.add_argument("--task", choices=list(TASKS), help="the scene's task (default pick_place)")
    p.add_argument("--difficulty", choices=list(DIFFICULTIES),
                   help="scene randomisation: d0 fixed layout, d1 and d2 wider (default d0)")
    p.add_argument("--seed", type=int, help="scene seed (default 0)")
    p.add_argument("--config", help="arm config YAML (default: config/robots/<transport>.yaml)")
    p.add_argument("--ros2", nargs="?", const="", metavar="NAMESPACE",
                   help="also be a ROS 2 node over Zenoh (rmw_zenoh, zenoh-bridge-ros2dds) under NAMESPACE (default "
                        "/<robot id>) on ROS_DOMAIN_ID; docs/ros2.md")
    p.add_argument("--insecure", action="store_true",
                   help="plain TCP instead of the config's mutual TLS: anyone who reaches the endpoint can command "
                        "the arm (docs/security.md)")
    p.add_argument("--camera-fault", choices=tuple(CAMERA_FAULTS), default=None,
                   help="test aid: publish a faulty camera (dark: 0.3x brightness, overexposed: 2.5x, blur: Gaussian "
                        "sigma 3 px, frozen: the first frame repeated) to try hypergoal-run --camera-check")
    return p


def scene_of(args: argparse.Namespace) -> tuple[str, str, int]:
    """(task, difficulty, seed) from ``--scene``'s goal.json, else from ``--task/--difficulty/--seed`` (defaults
    pick_place, d0, 0)."""
    if args.scene is None:
        return args.task or "pick_place", args.difficulty or "d0", 0 if args.seed is None else args.seed
    given = [f"--{name}" for name in ("task", "difficulty", "seed") if getattr(args, name) is not None]
    if given:
        raise UsageError(f"--scene sets the task, difficulty and seed; drop {' and '.join(given)} or --scene.")
    path = Path(args.scene)
    path = path if path.suffix == ".json" else path.with_suffix(".json")
    if not path.is_absolute() and not path.exists() and path.parts[:1] == ("examples",):
        path = Path(hypergoal.__file__).resolve().parent.joinpath(*path.parts)  # the example the package ships
    if not path.is_file():
        raise GoalInputError(f"no goal.json at {path}; give the one hypergoal-sim goal wrote next to the goal "
                             f"image, or pass --task, --difficulty and --seed.")
    scene = read_goal_scene(path)
    return scene.task, scene.difficulty, scene.seed


def _main(argv: list[str] | None) -> int:
    args = parse_args(parser(), argv)
    scene = scene_of(args)
    config = load_arm_config(args.config or args.transport, robot_id=args.robot_id, insecure=args.insecure)
    if config.driver != args.transport:
        raise ConfigError(f"{config.path} is a {config.driver} arm config; pass one for --transport {args.transport}.")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    bridge = Bridge(config, args.transport, scene, args.ros2, args.camera_fault)
    if args.camera_fault:
        log.warning(f"--camera-fault {args.camera_fault}: the camera frames are faulty on purpose (a test aid)")
    where = config.zenoh.endpoint + (f", socketcand {config.can.host}:{config.can.port}" if bridge.can else "")
    log.info(f"serving {config.robot_id} over {args.transport} ({where}), {scene[0]} {scene[1]} seed {scene[2]}, "
             f"{bridge.sim_config.control_hz:g} Hz, command timeout {config.command_timeout_s:g} s")
    if bridge.ros2 is not None:
        log.info(f"ROS 2: namespace {bridge.ros2.namespace}, domain {bridge.ros2.domain_id}; topics "
                 f"{', '.join(bridge.ros2.as_dict()['topics'])}")
    try:
        bridge.run(stop)
    finally:
        bridge.close()
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
