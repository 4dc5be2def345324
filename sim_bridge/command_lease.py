"""CommandLease: one commander at a time over Zenoh (docs/security.md).

A host takes the lease with ``ctl/lease`` (``hypergoal-run`` does in ``wait_ready``), naming its Zenoh session;
the arm grants it only while that session's liveliness token ``alive/client/<session>`` is up, and the lease ends
when the token goes away (the host closed, exited or its link dropped). Native commands (``zenoh:<source>``) are
admitted only from the holder's header source; a ROS 2 command only while the holder has not commanded for the
command timeout; CAN commands are outside the lease (the CAN bus has its own connection limit). Refused commands
are counted per source. Zenoh's threads call every method; all state is behind one lock.
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass

from hypergoal.errors import HypergoalError

#: refused senders whose counts are kept; the oldest is forgotten beyond this
MAX_REFUSED_SOURCES = 64


class LeaseRefused(HypergoalError):
    """Another host holds the command lease, or the request is malformed (an error reply to ``ctl/lease``)."""


@dataclass(frozen=True)
class Holder:
    """Who holds the lease: a Zenoh session id, the header source of its commands, when it was granted [ns]."""

    session: str
    source: str
    since_ns: int


class CommandLease:
    """The command lease of one arm ``robot_id``; ``command_timeout_s`` bounds how recently the holder must have
    commanded for ROS 2 commands to be refused."""

    def __init__(self, robot_id: str, command_timeout_s: float):
        self.robot_id = robot_id
        self.command_timeout_ns = int(command_timeout_s * 1e9)
        self._lock = threading.Lock()
        self._alive: set[str] = set()
        self.holder: Holder | None = None
        self._holder_command_ns: int | None = None
        self.refused: collections.OrderedDict[str, int] = collections.OrderedDict()
        self.granted = 0
        self.refused_total = 0
        self.events: collections.deque[str] = collections.deque(maxlen=256)  # for the log

    def client_alive(self, session: str, alive: bool) -> None:
        """A client's liveliness token ``alive/client/<session>`` came up or went away."""
        with self._lock:
            if alive:
                self._alive.add(session)
                return
            self._alive.discard(session)
            if self.holder is not None and self.holder.session == session:
                self.events.append(f"command lease of session {session} ended: its liveliness token went away")
                self.holder = self._holder_command_ns = None

    def connected(self, sessions: set[str]) -> None:
        """The sessions connected to the arm now (Zenoh's own peer list, which no peer can forge): a holder no
        longer among them loses the lease even if a token under its name is still up."""
        with self._lock:
            if self.holder is not None and self.holder.session not in sessions:
                self.events.append(f"command lease of session {self.holder.session} ended: it is no longer connected")
                self.holder = self._holder_command_ns = None

    def request(self, session: object, source: str, now_ns: int | None = None) -> dict:
        """``ctl/lease`` from ``session`` whose commands carry ``source``: the reply ``{"granted": True, ...}``,
        ``{"granted": False, "retry": True}`` while that session's token has not been seen yet, LeaseRefused while
        another session holds it."""
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        if not isinstance(session, str) or not session:
            raise LeaseRefused("ctl/lease needs session, the Zenoh session id whose liveliness token "
                               "alive/client/<session> is up.")
        with self._lock:
            holder = self.holder
            if holder is not None and holder.session != session:
                raise LeaseRefused(f"arm {self.robot_id!r} is commanded by another host (session {holder.session}, "
                                   f"for {(now_ns - holder.since_ns) / 1e9:.1f} s); stop that host's hypergoal-run "
                                   f"first, or wait until it exits.")
            if session not in self._alive:  # the token is what ends the lease: it must be up first
                return {"granted": False, "retry": True, "session": session}
            if holder is None or holder.source != source:
                self.holder, self._holder_command_ns = Holder(session, source, now_ns), None
                self.granted += 1
                self.events.append(f"command lease granted to session {session} ({source})")
            return {"granted": True, "session": session, "source": source}

    def admits(self, source: str, arrival_ns: int) -> bool:
        """Whether a command from ``source`` may enter the gate; a refused one is counted."""
        with self._lock:
            if source.startswith("zenoh:"):
                ok = self.holder is not None and self.holder.source == source
                if ok:
                    self._holder_command_ns = arrival_ns
            elif source.startswith("ros2:"):
                ok = self._holder_command_ns is None or arrival_ns - self._holder_command_ns > self.command_timeout_ns
            else:
                ok = True
            if not ok:
                self.refused_total += 1
                count = self.refused.pop(source, 0) + 1
                if count == 1:
                    self.events.append(f"commands from {source} refused: it does not hold the command lease")
                self.refused[source] = count
                if len(self.refused) > MAX_REFUSED_SOURCES:
                    self.refused.popitem(last=False)
            return ok

    def admits_control(self, source: str) -> bool:
        """Whether ``source`` may reset the arm: anyone while the lease is free, else only its holder."""
        with self._lock:
            return self.holder is None or self.holder.source == source

    def stats(self) -> dict:
        """For ctl/stats: the holder (None when free), grants, refused commands per source and in all."""
        with self._lock:
            holder = None if self.holder is None else {"session": self.holder.session, "source": self.holder.source}
            return {"holder": holder, "granted": self.granted, "refused": dict(self.refused),
                    "refused_total": self.refused_total}
