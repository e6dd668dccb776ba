"""One agent's TCP session with rcssservermj: init, then perceive -> act -> sync, once per 20 ms cycle.

Framing (rcsssmj `server/communication/tcp_lpm_connection.py`): each message, both ways, is a
4-byte big-endian length and that many bytes of S-expressions. The agent's first message is
`(init <robot> <team> <number>)`; the server does not answer it as such: it adds the robot on its
team's touchline (the first team to join plays left, x < 0) and from the next cycle on sends one
perception per cycle (`perception.py`). Every later agent message is a list of actions:
`(<actuator> q dq kp kd tau)` per joint (q in deg, dq in deg/s; the server turns both into rad and
applies tau_joint = kp (q - q_now) + kd (dq - dq_now) + tau, kp in Nm/rad, kd in Nm s/rad, tau in
Nm, clipped to the joint's actuatorfrcrange), `(beam x y theta_deg)`, and `(syn)`.

In sync mode (how `server.spawn_server` runs it) the server waits, each cycle, for exactly one
message per agent, the answer to the perception it sent, and drops an agent that takes longer than
5 s. So this link keeps the lock step itself: `perceive` returns the cycle's perception (read once,
then the same until answered), `act`/`beam` only queue, and `sync` sends the queue and `(syn)` as
the one answer. Commands persist on the server: a bare `sync()` keeps the last targets and gains.

Errors: nothing listening is a UsageError (nothing has started; the address is what to fix); a
closed or silent server is `RcssLost`; a message we cannot read is `RcssProtocolError`.
"""

from __future__ import annotations

import math
import numbers
import socket
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Self

from gaitgen.errors import UsageError
from gaitgen.rcss.joints import JointMap, load_joint_map
from gaitgen.rcss.perception import Perception, RcssProtocolError, parse_perception
from gaitgen.rcss.sexp import check_atom, format_node

MAX_MESSAGE = 1 << 24
DEFAULT_PORT = 60000


class RcssLost(ConnectionError):
    """The server closed the connection or stopped answering."""


class RcssLink:
    """A client of one rcssservermj agent port; use as a context manager (or call `close`)."""

    def __init__(self) -> None:
        self.address = ""
        self.timeout = 10.0
        self.joint_map: JointMap | None = None
        self.team = ""
        self.number = 0
        self._sock: socket.socket | None = None
        self._current: Perception | None = None
        self._answered = True
        self._commands: dict[str, str] = {}
        self._beam: str | None = None

    def connect(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, timeout: float = 10.0) -> RcssLink:
        """Open the TCP session; `timeout` (s) also bounds every later wait for a perception."""
        if self._sock is not None:
            raise UsageError(f"this link is already connected to {self.address}")
        if not (isinstance(port, int) and 0 < port < 65536) or not timeout > 0:
            raise UsageError(f"bad server address {host}:{port} (timeout {timeout}): a port 1-65535, a timeout > 0 s")
        self.address, self.timeout = f"{host}:{port}", float(timeout)
        try:
            sock = socket.create_connection((host, port), timeout=self.timeout)
        except ConnectionRefusedError:
            raise UsageError(f"no rcssservermj at {self.address} (connection refused): start one or fix the port") from None
        except OSError as error:
            raise UsageError(f"cannot connect to rcssservermj at {self.address}: {error}") from None
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = sock
        return self

    def init(self, robot: str = "T1", team: str = "gaitgen", number: int = 1, robot_file: Path | None = None) -> Perception:
        """Join the game as `team`'s player `number` with robot model `robot`; returns the first perception.

        The joint names come from the installed rcsssmj's robots/<robot>/robot.xml (or `robot_file`).
        A server that refuses (unknown robot, number taken, a third team) closes the connection.
        """
        sock = self._need_socket()
        if self.joint_map is not None:
            raise UsageError(f"this link already joined as {self.team} #{self.number}")
        if isinstance(number, bool) or not isinstance(number, int) or not 1 <= number <= 99:
            raise UsageError(f"player number {number!r}: an integer 1-99")
        joint_map = load_joint_map(check_atom(robot), robot_file)
        message = format_node("init", robot, check_atom(team), number)
        self._send(sock, message.encode(), "init")
        self.joint_map, self.team, self.number = joint_map, team, number
        self._current = self._receive(f"answer to {message} (the server closes an init it refuses: unknown robot, "
                                      f"player number taken or a third team)")
        self._answered = False
        return self._current

    def perceive(self) -> Perception:
        """This cycle's perception: the next from the server if the last one was answered (`sync`), else the same."""
        self._need_joined()
        if self._answered or self._current is None:
            self._current = self._receive("perception")
            self._answered = False
        return self._current

    @property
    def side(self) -> str:
        """"left" or "right": which team this agent plays for (the server's x < 0 half is left's)."""
        perception = self.perceive()
        return "left" if perception.team_left == self.team else "right"

    def act(self, commands: Mapping[str, tuple[float, float, float, float, float]]) -> None:
        """Queue motor commands for this cycle: joint name -> (q rad, dq rad/s, kp Nm/rad, kd Nm s/rad, tau Nm)."""
        joint_map = self._need_joined()
        queued: dict[str, str] = {}
        for joint, command in commands.items():
            actuator = joint_map.actuator(joint)
            if not isinstance(command, (tuple, list)) or len(command) != 5:
                raise UsageError(f"{joint}: a command is (q, dq, kp, kd, tau), got {command!r}")
            q, dq, kp, kd, tau = (_finite(joint, v) for v in command)
            if kp < 0 or kd < 0:
                raise UsageError(f"{joint}: kp and kd must be >= 0 (got {kp:g}, {kd:g})")
            queued[actuator] = format_node(actuator, math.degrees(q), math.degrees(dq), kp, kd, tau)
        self._commands.update(queued)

    def beam(self, x: float, y: float, theta_deg: float) -> None:
        """Queue a beam: the server drops the robot at (x, y) with joints at 0, but only before kick-off
        (and after a goal), and for the left team at x = -|x| (see `game.place`, which checks both)."""
        self._need_joined()
        self._beam = format_node("beam", _finite("beam", x), _finite("beam", y), _finite("beam", theta_deg))

    def sync(self) -> None:
        """End this cycle: send the queued commands (and beam) with `(syn)` as the answer to its perception."""
        self.perceive()  # the perception this message answers (read now if it was not yet)
        message = "".join(self._commands.values()) + (self._beam or "") + "(syn)"
        self._commands, self._beam = {}, None
        self._send(self._need_socket(), message.encode(), "actions")
        self._answered = True

    def close(self) -> None:
        """Leave: the server removes the robot. Safe to call twice."""
        sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def _need_socket(self) -> socket.socket:
        if self._sock is None:
            raise UsageError("the link is not connected (connect() first, or it was closed)")
        return self._sock

    def _need_joined(self) -> JointMap:
        self._need_socket()
        if self.joint_map is None:
            raise UsageError("the agent has not joined yet: init() first")
        return self.joint_map

    def _send(self, sock: socket.socket, payload: bytes, what: str) -> None:
        try:
            sock.sendall(len(payload).to_bytes(4, "big") + payload)
        except OSError as error:
            self.close()
            raise RcssLost(f"lost the connection to rcssservermj at {self.address} sending {what}: {error}") from None

    def _receive(self, what: str) -> Perception:
        assert self.joint_map is not None
        size = int.from_bytes(self._read(4, what), "big")
        if size > MAX_MESSAGE:
            self.close()
            raise RcssProtocolError(f"rcssservermj at {self.address} announced a {size}-byte message: not its protocol")
        return parse_perception(self._read(size, what), self.joint_map)

    def _read(self, count: int, what: str) -> bytes:
        sock = self._need_socket()
        chunks, got = [], 0
        while got < count:
            try:
                chunk = sock.recv(min(count - got, 1 << 16))
            except TimeoutError:
                self.close()
                raise RcssLost(f"rcssservermj at {self.address} sent no {what} within {self.timeout:g} s") from None
            except OSError as error:
                self.close()
                raise RcssLost(f"lost the connection to rcssservermj at {self.address} waiting for {what}: {error}") from None
            if not chunk:
                self.close()
                raise RcssLost(f"rcssservermj at {self.address} closed the connection (waiting for its {what})")
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)


def _finite(joint: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise UsageError(f"{joint}: {value!r} is not a finite number")
    return float(value)
