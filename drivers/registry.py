"""Build an :class:`~hypergoal.drivers.arm.Arm` by name from its config (``config/robots/<name>.yaml``).

The config's ``driver`` key picks the factory. ``zenoh`` and ``can`` are built in; the command that parses the
command line adds the others it owns, e.g. the in-process simulator::

    arm = open_arm(args.robot, robot_id=args.robot_id, drivers={"sim": make_sim_arm})
    with arm:                      # connect() ... close()
        arm.wait_ready(timeout_s)

where ``make_sim_arm(config: ArmConfig) -> Arm``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path

from hypergoal.drivers.arm import Arm
from hypergoal.drivers.arm_config import ArmConfig, load_arm_config
from hypergoal.errors import ConfigError
from hypergoal.wire import check_robot_id

ArmFactory = Callable[[ArmConfig], Arm]


def _zenoh(config: ArmConfig) -> Arm:
    from hypergoal.drivers.zenoh_arm import ZenohArm

    return ZenohArm(config)


def _can(config: ArmConfig) -> Arm:
    from hypergoal.drivers.can_arm import CanArm

    return CanArm(config)


#: the drivers of this package, imported only when built (a runtime on Zenoh never imports python-can's buses)
BUILTIN_DRIVERS: Mapping[str, ArmFactory] = {"zenoh": _zenoh, "can": _can}


def open_arm(config: ArmConfig | str | Path, *, robot_id: str | None = None,
             drivers: Mapping[str, ArmFactory] | None = None) -> Arm:
    """The arm named by ``config`` (a name, a YAML path or a loaded config), not yet connected: ``connect()`` (or
    ``with arm:``) opens the transport. ``robot_id`` overrides the config's; ``drivers`` adds factories to (or
    overrides) :data:`BUILTIN_DRIVERS`.
    """
    if not isinstance(config, ArmConfig):
        config = load_arm_config(config, robot_id=robot_id)
    elif robot_id is not None:
        config = replace(config, robot_id=check_robot_id(robot_id))
    factories = {**BUILTIN_DRIVERS, **(drivers or {})}
    if config.driver not in factories:
        raise ConfigError(f"arm config {config.path} names the driver {config.driver!r}, which is not available "
                          f"here; drivers are: {', '.join(sorted(factories))}.")
    return factories[config.driver](config)
