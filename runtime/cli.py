"""hypergoal-run: drive the arm toward the arrangement a goal image shows.

    hypergoal-run --goal goal.png [--bundle DIR] [--robot sim|zenoh|can] [--variant full|goal|hyperzero|gcbc]
                  [--max-steps N] [--rate-hz HZ] [--record DIR] [--rerun FILE.rrd] [--insecure] [--json]
                  [--camera-check off|warn|strict] [--log-level LEVEL]

With no --robot it runs on the embedded MuJoCo arm, on the scene named by goal.json (written next to the goal image
by `hypergoal-sim goal`). The exit codes are listed by --help (hypergoal.cli_util.EXIT_CODES).
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time

from hypergoal.cli_util import (EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_SAFETY_STOP, EXIT_TIMEOUT, EXIT_USAGE,
                                 make_parser, parse_args, print_summary, run_cli)
from hypergoal.drivers.arm import Arm
from hypergoal.errors import HypergoalError, UsageError
from hypergoal.manifest import VARIANT_GRAPHS
from hypergoal.runtime.goal import check_variant, default_bundle, load_goal
from hypergoal.runtime.loop import CAMERA_CHECK_MODES, ControlLoop, LoopConfig
from hypergoal.runtime.policy import Policy
from hypergoal.runtime.recorder import Recorder
from hypergoal.runtime.sessions import DEFAULT_THREADS

ROBOTS = ("sim", "zenoh", "can")
EXIT_CODES = (EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_TIMEOUT, EXIT_SAFETY_STOP, EXIT_INTERRUPTED)
EXIT_MEANINGS = {EXIT_OK: "goal reached (latent distance below epsilon for the manifest's hold ticks)",
                 EXIT_TIMEOUT: "timeout: no goal within --max-steps (or the config's episode_timeout_s)"}
log = logging.getLogger("hypergoal.runtime")


def process_start_ns() -> int:
    """This process's start on the time.monotonic_ns() clock (Linux /proc), so start-up time counts imports."""
    try:
        ticks = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        age_ns = time.clock_gettime_ns(time.CLOCK_BOOTTIME) - ticks * 1_000_000_000 // os.sysconf("SC_CLK_TCK")
        return time.monotonic_ns() - age_ns
    except (OSError, ValueError, IndexError):
        return time.monotonic_ns()


def set_realtime_priority(priority: int) -> None:
    """SCHED_FIFO for this process: on a busy computer it is what keeps tick lateness under a millisecond."""
    if not 1 <= priority <= 99:
        raise UsageError(f"--rt-priority must be within 1-99, got {priority}.")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as err:
        raise HypergoalError("this user may not set real-time priority (it needs CAP_SYS_NICE or root); drop "
                             "--rt-priority or start hypergoal-run under chrt.") from err


def build_arm(args, scene: dict | None) -> Arm:
    """The arm named by --robot: the in-process simulator here, or a transport driver from config/robots/."""
    if args.robot == "sim":
        task = args.task or (scene or {}).get("task")
        difficulty = args.difficulty or (scene or {}).get("difficulty")
        seed = args.seed if args.seed is not None else (scene or {}).get("seed")
        if task is None or difficulty is None or seed is None:
            raise UsageError("the simulated arm needs a scene: keep the goal.json next to the goal image or pass "
                             "--task, --difficulty and --seed.")
        from hypergoal.sim_bridge.sim_driver import InProcessSimArm  # only here: the robot side has no MuJoCo

        return InProcessSimArm(task, difficulty, int(seed), control_hz=args.rate_hz, realtime=not args.fast)
    from hypergoal.drivers.arm_config import load_arm_config
    from hypergoal.drivers.registry import open_arm

    return open_arm(load_arm_config(args.robot, robot_id=args.robot_id, insecure=args.insecure))


def parser():
    p = make_parser("hypergoal-run", __doc__.splitlines()[0], codes=EXIT_CODES, meanings=EXIT_MEANINGS)
    p.add_argument("--goal", required=True, help="goal image (PNG) as the arm's camera would see the goal")
    p.add_argument("--bundle", help="bundle folder from hypergoal-export (default: the one shipped for the task)")
    p.add_argument("--trust", default=None, metavar="PUB",
                   help="run only a bundle signed with the Ed25519 key whose public half (PEM) is PUB "
                        "(hypergoal-export --sign; docs/bundle.md); needs the trust extra")
    p.add_argument("--robot", default="sim", help="sim (in-process MuJoCo arm), zenoh, can, or a config/robots YAML")
    p.add_argument("--robot-id", default=None, help="robot id on the wire (default from the robot config)")
    p.add_argument("--variant", choices=tuple(VARIANT_GRAPHS), default=None,
                   help="which shipped bundle to use (default: the task's first in models/index.yaml; full: theta "
                        "every step, goal: theta once per goal)")
    p.add_argument("--max-steps", type=int, default=None, help="timeout in control ticks (exit 3)")
    p.add_argument("--rate-hz", type=float, default=None, help="control rate (default from the bundle)")
    p.add_argument("--record", default=None, metavar="DIR",
                   help="folder for per-step telemetry (steps.csv, frames.u8), the distance plot and camera.mp4")
    p.add_argument("--rerun", default=None, metavar="FILE.rrd",
                   help="also log every tick as a Rerun recording (camera, goal, joints, safety, latent distance, "
                        "timing; docs/rerun.md); needs the viz extra")
    p.add_argument("--camera-check", choices=CAMERA_CHECK_MODES, default="warn",
                   help="compare the live camera with the bundle's training frames on the first ticks and once a "
                        "second (too dark, overexposed, blurred, frozen; docs/runtime.md): warn logs each condition "
                        "when it starts and clears (default), strict holds the arm and exits 4, off skips it")
    p.add_argument("--threads", type=int, default=DEFAULT_THREADS,
                   help=f"onnxruntime intra-op threads (default {DEFAULT_THREADS})")
    p.add_argument("--ros2", nargs="?", const="", metavar="NAMESPACE",
                   help="--robot zenoh: also publish the arm's joint state and camera as ROS 2 topics under NAMESPACE "
                        "(default /<robot id>) unless the arm does itself; docs/ros2.md")
    p.add_argument("--insecure", action="store_true",
                   help="--robot zenoh|can: plain TCP instead of the config's mutual TLS; the arm is not "
                        "authenticated (docs/security.md)")
    p.add_argument("--rt-priority", type=int, default=None,
                   help="run the control loop under SCHED_FIFO at this priority (1-99; needs CAP_SYS_NICE)")
    p.add_argument("--task", help="simulated arm only: the task of the scene when there is no goal.json")
    p.add_argument("--difficulty", help="simulated arm only: the scene's difficulty (d0, d1, d2) when there is no "
                                        "goal.json")
    p.add_argument("--seed", type=int, help="simulated arm only: the scene's seed when there is no goal.json")
    p.add_argument("--fast", action="store_true", help="simulated arm only: run as fast as it steps, not real time")
    return p


def _main(argv: list[str] | None) -> int:
    started_ns = process_start_ns()
    args = parse_args(parser(), argv)
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError("--max-steps must be at least 1.")
    if args.rerun:
        from hypergoal.runtime.rerun_log import RerunLog, check_rerun_path  # the viz extra, only when asked for

        check_rerun_path(args.rerun)

    if args.rt_priority is not None:
        set_realtime_priority(args.rt_priority)
    goal = load_goal(args.goal)
    task = args.task or (goal.scene or {}).get("task")
    bundle = args.bundle or default_bundle(task, args.variant)
    policy = Policy.from_bundle(bundle, threads=args.threads, trusted_key=args.trust)
    check_variant(args.variant, policy.variant, bundle)
    log.info("bundle %s verified: %s variant, epsilon %s", bundle, policy.variant,
             policy.manifest.doc.goal.epsilon)
    policy.check_image(goal.image, f"goal image {args.goal}")
    cfg = LoopConfig.load(policy, rate_hz=args.rate_hz, max_steps=args.max_steps)
    arm = build_arm(args, goal.scene)
    if args.ros2 is not None:
        from hypergoal.drivers.zenoh_arm import republish_ros2

        republish_ros2(arm, args.ros2)
    policy.check_arm(arm.robot)
    policy.set_goal(goal.image)
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    sinks = []
    summary = {"bundle": str(bundle), "variant": policy.variant, "robot": args.robot, "rate_hz": cfg.rate_hz,
               "epsilon": cfg.epsilon}
    try:
        # the sinks start before the arm is waited for: the first observation must still be fresh at the first tick
        joint_names = list(arm.robot.joint_names)
        if args.record:
            sinks.append(Recorder(args.record, policy.image_shape, joint_names, cfg.epsilon, cfg.rate_hz))
        if args.rerun:
            sinks.append(RerunLog(args.rerun, policy.image_shape, joint_names, cfg.epsilon, started_ns=started_ns,
                                  goal_image=goal.image, config={**summary, "goal": str(args.goal)}))
        with arm:
            arm.wait_ready(cfg.ready_timeout_s)
            policy.check_arm_info(getattr(arm, "info", None), cfg.rate_hz)  # the arm's own joint limits and rate
            log.info("arm %s ready; control loop at %g Hz for at most %d ticks", args.robot, cfg.rate_hz,
                     cfg.max_steps)
            result = ControlLoop(arm, policy, cfg, sinks=sinks, stop=stop, started_ns=started_ns,
                                 camera_check=args.camera_check).run()
        summary = {**result.summary(), **summary}
        log.info("run ended: %s (%s); %d commands sent, safety %s", result.result, result.reason,
                 result.commands_sent, result.safety_counts)
    finally:
        signal.signal(signal.SIGINT, previous)
        for sink in sinks:  # also after a fault: what was recorded is kept, with its plot and video
            sink.close(summary)
            if sink.dropped:
                log.warning("%s dropped %d ticks: its writer fell behind", type(sink).__name__, sink.dropped)
    if args.rerun:
        summary["rerun_dropped_ticks"] = sinks[-1].dropped
    env = "" if result.env_success is None else f"; the simulator says {'done' if result.env_success else 'not done'}"
    lines = [f"{result.result}: {result.reason} after {result.steps} steps{env}",
             f"step compute median {summary['step_ms_median']} ms, p99 {summary['step_ms_p99']} ms; "
             f"missed ticks {result.missed_ticks}"]
    if result.camera is not None:
        started = {k: n for k, n in result.camera["warnings"].items() if n}
        lines.append(f"camera check ({result.camera['mode']}): "
                     + (", ".join(f"{k} {n}x" for k, n in started.items()) if started else "no warnings")
                     + ("" if result.camera["statistics"] else " (frozen frames only: the bundle has no camera "
                                                              "statistics)"))
    print_summary(lines, summary, args.json)
    return result.exit_code


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
