"""The one interface every arm implements: in-process sim, Zenoh, CAN — or a real arm's vendor driver.

The runtime's control loop only ever talks to an :class:`Arm`. All vectors are numpy float arrays; joint
positions and targets are in radians, one value per joint of the arm's :class:`~hypergoal.robot.RobotDescription`;
the gripper is an opening fraction in [0, 1] (1 = open). Timestamps are ``time.monotonic_ns()`` of the process that
reads them (the moment the state or frame arrived), so the runtime can judge their age without synchronised clocks.

Implementations must never block in ``read_state``/``read_image`` (they return the newest sample, or ``None`` when
there is none yet) and must make ``send`` cheap: it is called once per control tick.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from hypergoal.errors import HypergoalError
from hypergoal.robot import RobotDescription


class ArmError(HypergoalError):
    """The arm could not be reached or configured (exit code 1: nothing was moved)."""


class ArmFault(HypergoalError):
    """The arm went away or faulted while running (exit code 4: a safety stop)."""

    exit_code = 4


@dataclass(frozen=True)
class ArmState:
    """Joint feedback: positions (J,) [rad], gripper opening [0, 1], when it arrived [ns, monotonic], the
    sender's sequence number (0 where the transport has none) and the sender's own monotonic stamp [ns] (0 where
    the transport has none; comparable with ``stamp_ns`` only when both processes run on one host)."""

    joint_pos_rad: np.ndarray
    gripper: float
    stamp_ns: int
    seq: int = 0
    source_stamp_ns: int = 0


@dataclass(frozen=True)
class CameraFrame:
    """One camera image (H, W, 3) uint8 RGB, when it arrived [ns, monotonic], the sender's sequence number and
    the sender's capture stamp [ns, monotonic] (0 where unknown; see :class:`ArmState`)."""

    image: np.ndarray
    stamp_ns: int
    seq: int = 0
    source_stamp_ns: int = 0


@dataclass(frozen=True)
class SentCommand:
    """What :meth:`Arm.send` put on the wire: joint targets (J,) [rad], gripper [0, 1], its sequence number;
    ``written`` is False when the link was down and the command could not be written (the arm holds at its command
    timeout)."""

    joint_targets_rad: np.ndarray
    gripper: float
    seq: int
    written: bool = True


class Arm(abc.ABC):
    """A position-controlled arm with a parallel gripper and one camera.

    Life cycle: ``connect()`` → ``wait_ready(timeout_s)`` (the arm is alive and has sent a state and a frame) →
    per tick ``read_state()``, ``read_image()``, ``send(...)`` → ``close()``. ``estop()`` stops the arm at once;
    ``estopped`` tells whether anyone (this process or another) has e-stopped it.
    """

    #: True when the arm advances only when commanded (an in-process simulator stepping one control period per
    #: ``send``): the control loop then runs as fast as it can instead of sleeping to the tick deadline.
    lockstep: bool = False

    def __init__(self, robot: RobotDescription):
        self.robot = robot

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the transport (sockets, sessions, buses). Raises :class:`ArmError` with a clear sentence."""

    @abc.abstractmethod
    def wait_ready(self, timeout_s: float) -> None:
        """Block until the arm is alive and a joint state and a camera frame have arrived; :class:`ArmError` after
        ``timeout_s`` without them."""

    @abc.abstractmethod
    def read_state(self) -> ArmState | None:
        """The newest joint state, or None if none arrived yet. Never blocks."""

    @abc.abstractmethod
    def read_image(self) -> CameraFrame | None:
        """The newest camera frame, or None if none arrived yet. Never blocks."""

    @abc.abstractmethod
    def send(self, joint_targets_rad: np.ndarray, gripper: float) -> SentCommand:
        """Command joint targets (J,) [rad] and a gripper opening [0, 1]; returns what was sent. The caller has
        already passed them through the safety filter."""

    @abc.abstractmethod
    def estop(self) -> None:
        """Stop the arm now (it holds position and ignores commands until reset on the arm side)."""

    @property
    def estopped(self) -> bool:
        """Whether an e-stop was raised, by this process or another."""
        return False

    @property
    def holding(self) -> bool:
        """Whether the arm side's latest state says it holds position instead of following commands (watchdog,
        disabled, e-stopped); False where the arm reports no such flag."""
        return False

    @property
    def host_lost(self) -> bool:
        """Whether the arm side's latest state says it stopped listening to this host (CAN: HOST_LOST); False
        where the transport has no such flag."""
        return False

    @property
    def link_alive(self) -> bool:
        """Whether the arm side is reachable now (its liveliness token or heartbeat); an in-process arm always is.
        Informational: the runtime judges staleness from ``stamp_ns``."""
        return True

    def env_success(self) -> bool | None:
        """The task's own success signal where the arm is simulated; None on a real arm."""
        return None

    @abc.abstractmethod
    def close(self) -> None:
        """Release the transport. Safe to call twice."""

    def __enter__(self) -> Arm:
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
