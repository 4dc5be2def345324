"""hypergoal-estop: e-stop an arm from any process, and wait until the arm confirms it.

    hypergoal-estop [--robot zenoh|can|YAML] [--timeout S] [--identity NAME] [--insecure]

Over Zenoh it presents the host's certificate, or ``--identity``'s (any certificate from the arm's CA may e-stop;
``hypergoal-keys issue NAME`` makes one).

The exit codes are listed by --help.
"""

from __future__ import annotations

from hypergoal.cli_util import (EXIT_ERROR, EXIT_OK, EXIT_SAFETY_STOP, EXIT_USAGE, make_parser, parse_args,
                                 print_summary, run_cli)
from hypergoal.drivers.arm import ArmFault
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.drivers.registry import open_arm
from hypergoal.drivers.remote import RemoteArm
from hypergoal.errors import ConfigError, HypergoalError


def send_estop(robot: str, timeout_s: float | None = None, *, identity: str | None = None,
               insecure: bool = False) -> str:
    """E-stop the arm of config ``robot`` (a name or YAML path) as ``identity`` (Zenoh; default the host's);
    ArmFault unless it confirms within ``timeout_s`` (default: the config's ``ready_timeout_s``). Returns the arm's
    robot id."""
    arm = open_arm(load_arm_config(robot, insecure=insecure))
    if identity is not None:
        if not hasattr(arm, "identity"):
            raise ConfigError(f"--identity is for an arm reached over Zenoh; {robot!r} is a {arm.config.driver} arm.")
        arm.identity = identity
    if not isinstance(arm, RemoteArm):
        raise ConfigError(f"arm {robot!r} runs inside another process's runtime; stop that process instead.")
    timeout_s = timeout_s or arm.config.ready_timeout_s
    arm.connect()
    try:
        try:
            arm.wait_link(timeout_s)
        except HypergoalError as err:
            raise ArmFault(f"the e-stop could not be delivered: {err}") from err
        arm.estop()
        if not arm.wait_estop_confirmed(timeout_s):
            raise ArmFault(f"the e-stop was sent but arm {arm.config.robot_id!r} did not confirm it within "
                           f"{timeout_s:g} s; stop the arm by other means.")
    finally:
        arm.close()
    return arm.config.robot_id


def _main(argv: list[str] | None) -> int:
    p = make_parser("hypergoal-estop", "E-stop an arm and wait for its confirmation.",
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_SAFETY_STOP),
                    meanings={EXIT_OK: "the arm reports itself e-stopped",
                              EXIT_SAFETY_STOP: "the arm could not be reached or did not confirm: stop it by other "
                                                "means"})
    p.add_argument("--robot", default="zenoh", help="arm config name or YAML path (default zenoh)")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds to wait for the arm (default: the config's ready_timeout_s)")
    p.add_argument("--identity", default=None, metavar="NAME",
                   help="Zenoh: present NAME.pem from the keys folder instead of the host's certificate")
    p.add_argument("--insecure", action="store_true", help="plain TCP instead of the config's mutual TLS")
    args = parse_args(p, argv)
    robot_id = send_estop(args.robot, args.timeout, identity=args.identity, insecure=args.insecure)
    print_summary([f"arm {robot_id} is e-stopped; reset it (ctl/reset) before moving it again."],
                  {"robot_id": robot_id, "estopped": True}, args.json)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
