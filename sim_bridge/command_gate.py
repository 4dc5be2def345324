"""CommandGate: what the bridge's arm does each tick — follow the newest command, or hold position.

It holds (at the joint positions measured when the hold began, gripper as last commanded) while no command arrived
for ``command_timeout_s`` (the watchdog), while disabled, and once e-stopped until :meth:`reset`. Transports call
:meth:`submit`, :meth:`estop` and :meth:`set_enabled` from their own threads; the control loop calls :meth:`decide`
once per tick. Sequence numbers are followed per sender, so gaps and reordering are counted, never guessed.
"""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass

import numpy as np

from hypergoal.wire import SeqTracker, StateFlag

#: how many command arrivals (source, seq, arrival [ns]) ctl/stats?arrivals can return
ARRIVALS_KEPT = 4096
#: senders whose sequence numbers are followed; the oldest is forgotten beyond this
MAX_SOURCES = 64


@dataclass(frozen=True)
class Command:
    """A joint command as received: targets (J,) [rad], gripper [0, 1], who sent it, its seq, arrival [ns]."""

    joints_rad: np.ndarray
    gripper: float
    source: str
    seq: int
    arrival_ns: int


class CommandGate:
    """Newest command, watchdog, enable and e-stop of one arm; thread-safe."""

    def __init__(self, command_timeout_s: float):
        self.command_timeout_ns = int(command_timeout_s * 1e9)
        self._lock = threading.Lock()
        self._trackers: collections.OrderedDict[str, SeqTracker] = collections.OrderedDict()
        self.arrivals: collections.deque[tuple[str, int, int]] = collections.deque(maxlen=ARRIVALS_KEPT)
        self.events: collections.deque[str] = collections.deque(maxlen=256)  # for the log, drained by the loop
        self.received = 0
        self.estops = 0
        self.watchdog_holds = 0
        self.estopped = False
        self.enabled = True
        self._newest: Command | None = None
        self._hold_rad: np.ndarray | None = None
        self._gripper = 1.0
        self._holding = True

    def reset(self, gripper: float) -> None:
        """A new episode: clear the e-stop and any pending command, enable, hold until a fresh command."""
        with self._lock:
            self.estopped, self.enabled = False, True
            self._newest, self._hold_rad, self._gripper, self._holding = None, None, gripper, True

    def submit(self, command: Command, seq_bits: int = 32) -> None:
        """A command arrived (counted even while e-stopped, then ignored)."""
        with self._lock:
            self.received += 1
            tracker = self._trackers.pop(command.source, None) or SeqTracker(seq_bits)
            self._trackers[command.source] = tracker
            if len(self._trackers) > MAX_SOURCES:
                self._trackers.popitem(last=False)
            gap = tracker.feed(command.seq)
            if gap:
                self.events.append(f"command sequence gap from {command.source}: {gap} missing before seq "
                                   f"{command.seq}")
            self.arrivals.append((command.source, command.seq, command.arrival_ns))
            if not self.estopped and self.enabled:
                self._newest = command

    def estop(self, origin: str) -> None:
        """Hold now and ignore commands until :meth:`reset`."""
        with self._lock:
            self.estops += 1
            if not self.estopped:
                self.events.append(f"e-stop from {origin}: holding position until ctl/reset")
            self.estopped = True
            self._newest = None

    def clear_estop(self, origin: str) -> bool:
        """Clear the e-stop of a disabled arm (it keeps holding until enabled and commanded); False, and nothing
        changes, while it is enabled or not e-stopped."""
        with self._lock:
            if not self.estopped or self.enabled:
                return False
            self.estopped = False
            self._newest = None
            self.events.append(f"e-stop cleared by {origin}: holding position until enabled")
            return True

    def set_enabled(self, enabled: bool, origin: str) -> None:
        """Disabled: hold and ignore commands until enabled again."""
        with self._lock:
            if enabled != self.enabled:
                self.events.append(f"{'enabled' if enabled else 'disabled'} by {origin}")
            self.enabled = enabled
            if not enabled:
                self._newest = None

    def decide(self, now_ns: int, measured_rad: np.ndarray) -> tuple[np.ndarray, float, int]:
        """This tick's (joint targets (J,) [rad], gripper [0, 1], StateFlag bits)."""
        with self._lock:
            fresh = self._newest is not None and now_ns - self._newest.arrival_ns <= self.command_timeout_ns
            if fresh:
                self._hold_rad, self._holding = None, False
                self._gripper = self._newest.gripper
                targets = self._newest.joints_rad
            else:
                if not self._holding and not self.estopped and self.enabled:
                    self.watchdog_holds += 1
                    self.events.append(f"no command for {self.command_timeout_ns / 1e9:g} s: holding position")
                self._holding = True
                if self._hold_rad is None:
                    self._hold_rad = np.array(measured_rad, dtype=np.float64)
                targets = self._hold_rad
            flags = (StateFlag.HOLDING if self._holding else 0) | (StateFlag.ESTOPPED if self.estopped else 0)
            return targets, self._gripper, int(flags)

    def newest_arrival_ns(self) -> int | None:
        """When the command the arm follows arrived [ns, monotonic]; None while there is none to follow."""
        with self._lock:
            return None if self._newest is None else self._newest.arrival_ns

    def stats(self) -> dict:
        """Counts for ctl/stats and the log."""
        with self._lock:
            sources = {name: {"received": t.received, "missing": t.missing, "out_of_order": t.out_of_order,
                              "first_seq": t.first, "last_seq": t.last} for name, t in self._trackers.items()}
            return {"commands_received": self.received, "seq_missing": sum(t.missing for t in self._trackers.values()),
                    "out_of_order": sum(t.out_of_order for t in self._trackers.values()), "sources": sources,
                    "estopped": self.estopped, "enabled": self.enabled, "holding": self._holding,
                    "estops": self.estops, "watchdog_holds": self.watchdog_holds}
