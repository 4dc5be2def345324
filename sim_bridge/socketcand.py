"""A virtual CAN bus served with the socketcand ASCII protocol (raw mode), so python-can's stock ``socketcand``
interface connects to the simulated arm as it would to a real bus through socketcand.

Per connection: the server greets ``< hi >``; ``< open CHANNEL >`` -> ``< ok >``; ``< rawmode >`` -> ``< ok >``;
then ``< send ID LEN B0 B1 ... >`` puts a frame on the bus and the server writes every frame on the bus as
``< frame ID SEC.USEC HEXDATA >``: the arm's and every other connection's, never a connection's own (as a SocketCAN
socket without CAN_RAW_RECV_OWN_MSGS). python-can reads each handshake reply with a single ``recv``, so a frame
written right behind the last ``< ok >`` would break its handshake: frames reach a connection once it has sent a
raw-mode message (its handshake is then read) or FIRST_FRAME_DELAY_S after that ``< ok >``, whichever comes first,
so a client that only listens (a logger, ``candump``) gets every frame from then on.

At most ``max_connections`` connections are served, one thread each; one more is answered
``< error ... >``, closed and counted (``socketcand_refused``) by the accept thread, and a connection that has not
reached raw mode within HANDSHAKE_TIMEOUT_S is closed (``socketcand_handshake_timeout``), so idle connections
cannot hold the slots. Malformed input is counted and ignored; a connection that stops reading for
SEND_TIMEOUT_S is closed.
"""

from __future__ import annotations

import itertools
import select
import socket
import struct
import threading
import time
from collections.abc import Callable

from hypergoal.errors import HypergoalError
from hypergoal.wire import DropCounter, WireError

#: the longest message accepted between '<' and '>' [bytes]; longer input is dropped
MAX_MESSAGE_BYTES = 256
#: a write to a connection that stopped reading (its socket buffer full) may block the control loop this long
#: before the connection is closed [s]
SEND_TIMEOUT_S = 0.02
#: the accept thread checks for close() this often [s]
ACCEPT_POLL_S = 0.2
#: a connection that only listens gets frames from this long after its rawmode ``< ok >`` [s]
FIRST_FRAME_DELAY_S = 0.5
#: a connection must reach raw mode this soon after it was accepted, or it is closed [s]
HANDSHAKE_TIMEOUT_S = 2.0
MAX_STANDARD_ID, MAX_EXTENDED_ID = 0x7FF, 0x1FFFFFFF

FrameHandler = Callable[[int, int, bytes, bool], None]   # (connection id, CAN id, data, extended)


def split_messages(buffer: bytearray, drops: DropCounter) -> list[str]:
    """Remove and return the complete ``< ... >`` messages at the start of ``buffer`` (their inner text)."""
    messages = []
    while True:
        start = buffer.find(b"<")
        if start < 0:
            if buffer.strip():
                drops.count("socketcand_garbage")
            buffer.clear()
            return messages
        if buffer[:start].strip():
            drops.count("socketcand_garbage")
        end = buffer.find(b">", start)
        if end < 0:
            del buffer[:start]
            if len(buffer) > MAX_MESSAGE_BYTES:
                drops.count("socketcand_too_long")
                buffer.clear()
            return messages
        messages.append(buffer[start + 1:end].decode("latin-1").strip())
        del buffer[:end + 1]


def parse_send(args: list[str]) -> tuple[int, bytes, bool]:
    """(CAN id, data, extended) of the arguments of a ``send`` message; WireError when malformed."""
    try:
        can_id, length, data = int(args[0], 16), int(args[1], 16), bytes(int(b, 16) for b in args[2:])
    except (IndexError, ValueError):
        raise WireError("socketcand_syntax", f"malformed send arguments {args!r}.") from None
    extended = len(args[0]) > 3
    if can_id > (MAX_EXTENDED_ID if extended else MAX_STANDARD_ID) or not 0 <= length <= 8 or len(data) != length:
        raise WireError("socketcand_syntax", f"send arguments {args!r} do not form a classic CAN frame.")
    return can_id, data, extended


def format_frame(can_id: int, data: bytes, extended: bool, stamp_s: float) -> bytes:
    """The ``< frame ... >`` message of one frame."""
    ident = f"{can_id:08X}" if extended else f"{can_id:03X}"
    return f"< frame {ident} {stamp_s:.6f} {data.hex().upper()} >".encode()


class _Connection:
    def __init__(self, conn_id: int, sock: socket.socket):
        self.conn_id = conn_id
        self.sock = sock
        self.raw_since_s: float | None = None   # when the rawmode ``< ok >`` was written [s, monotonic]
        self.spoke = False                      # has sent a raw-mode message: its handshake has been read
        self.lock = threading.Lock()

    def receives(self, now_s: float) -> bool:
        """Whether frames may be written to it now (see the module docstring)."""
        return self.spoke or (self.raw_since_s is not None and now_s - self.raw_since_s >= FIRST_FRAME_DELAY_S)

    def write(self, data: bytes) -> bool:
        with self.lock:
            try:
                self.sock.sendall(data)
                return True
            except OSError:
                return False


class SocketcandServer:
    """The bus on ``host:port`` with one ``channel``, serving at most ``max_connections`` clients; ``on_frame``
    gets every frame a client puts on it."""

    def __init__(self, host: str, port: int, channel: str, on_frame: FrameHandler, drops: DropCounter,
                 max_connections: int, on_close: Callable[[int], None] = lambda conn_id: None):
        if max_connections < 1:
            raise HypergoalError(f"a socketcand bus needs max_connections of at least 1, got {max_connections}; "
                                 f"set can.max_connections in the arm config.")
        self.host, self.port, self.channel = host, port, channel
        self.max_connections = max_connections
        self.refused = 0
        self._on_frame, self._on_close, self._drops = on_frame, on_close, drops
        self._connections: dict[int, _Connection] = {}
        self._lock = threading.Lock()
        self._ids = itertools.count(1)
        self._listener: socket.socket | None = None
        self._closed = threading.Event()

    def start(self) -> SocketcandServer:
        """Listen; HypergoalError when the port is taken."""
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((self.host, self.port))
        except OSError as err:
            listener.close()
            raise HypergoalError(f"cannot serve socketcand on {self.host}:{self.port} ({err.strerror}); stop what "
                                 f"holds the port or change can.port in the arm config.") from err
        listener.listen(8)
        listener.settimeout(ACCEPT_POLL_S)
        self._listener = listener
        threading.Thread(target=self._accept, name="socketcand-accept", daemon=True).start()
        return self

    def _accept(self) -> None:
        while not self._closed.is_set():
            try:
                sock, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, struct.pack("ll", 0, int(SEND_TIMEOUT_S * 1e6)))
            with self._lock:
                full = len(self._connections) >= self.max_connections
                conn = None if full else _Connection(next(self._ids), sock)
                if conn is not None:
                    self._connections[conn.conn_id] = conn
            if conn is None:
                self._refuse(sock)
                continue
            threading.Thread(target=self._serve, args=(conn,), name=f"socketcand-{conn.conn_id}",
                             daemon=True).start()

    def _refuse(self, sock: socket.socket) -> None:
        self.refused += 1
        self._drops.count("socketcand_refused")
        try:
            sock.sendall(f"< error the bus serves {self.max_connections} connections and all are in use; close "
                         f"one or raise can.max_connections >".encode())
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        sock.close()

    def _serve(self, conn: _Connection) -> None:
        buffer = bytearray()
        opened = False
        handshake_deadline_s = time.monotonic() + HANDSHAKE_TIMEOUT_S
        try:
            if not conn.write(b"< hi >"):
                return
            while True:
                if conn.raw_since_s is None:
                    wait_s = max(0.0, handshake_deadline_s - time.monotonic())
                    if not select.select([conn.sock], [], [], wait_s)[0]:
                        self._drops.count("socketcand_handshake_timeout")
                        return
                chunk = conn.sock.recv(4096)
                if not chunk:
                    return
                if hasattr(socket, "TCP_QUICKACK"):
                    conn.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_QUICKACK, 1)
                buffer += chunk
                for message in split_messages(buffer, self._drops):
                    words = message.split()
                    command, args = (words[0], words[1:]) if words else ("", [])
                    if conn.raw_since_s is not None:
                        conn.spoke = True
                        self._raw_message(conn, command, args)
                    elif not opened and command == "open":
                        opened = args == [self.channel]
                        conn.write(b"< ok >" if opened else b"< error could not open bus >")
                    elif opened and command == "rawmode":
                        conn.write(b"< ok >")
                        conn.raw_since_s = time.monotonic()
                    else:
                        self._drops.count("socketcand_command")
        except (OSError, ValueError):  # ValueError: select on a socket close() has just closed
            return
        finally:
            self._drop(conn)

    def _raw_message(self, conn: _Connection, command: str, args: list[str]) -> None:
        if command == "echo":
            conn.write(b"< echo >")
            return
        if command != "send":
            self._drops.count("socketcand_command")
            return
        try:
            can_id, data, extended = parse_send(args)
        except WireError as err:
            self._drops.count(err.reason)
            return
        self.broadcast([(can_id, data)], extended=extended, exclude=conn.conn_id)
        self._on_frame(conn.conn_id, can_id, data, extended)

    def broadcast(self, frames: list[tuple[int, bytes]], *, extended: bool = False, exclude: int | None = None) -> None:
        """Write ``frames`` to every connection that receives frames but ``exclude``, one write per connection."""
        stamp_s = time.time()
        text = b"".join(format_frame(can_id, data, extended, stamp_s) for can_id, data in frames)
        now_s = time.monotonic()
        with self._lock:
            targets = [c for c in self._connections.values() if c.receives(now_s) and c.conn_id != exclude]
        for conn in targets:
            if not conn.write(text):
                self._drop(conn)

    @property
    def connections(self) -> int:
        with self._lock:
            return len(self._connections)

    def _drop(self, conn: _Connection) -> None:
        with self._lock:
            known = self._connections.pop(conn.conn_id, None) is not None
        if known:
            try:
                conn.sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            conn.sock.close()
            self._on_close(conn.conn_id)

    def close(self) -> None:
        self._closed.set()
        if self._listener is not None:
            self._listener.close()
        with self._lock:
            conns = list(self._connections.values())
        for conn in conns:
            self._drop(conn)
