"""Serving a virtual robot in (scaled) real time on a pty or a TCP port, as
`hexgait virtual-robot` does."""

from __future__ import annotations

import contextlib
import errno
import os
import socket
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hexgait.hardware.virtual.robot import VirtualRobot


class PtyTransport:
    """The robot's end of a pty pair; the PC opens `path` (a real serial device node)."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing, before anyone opens the path
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self._slave)
        self.overflow_bytes = 0

    def read_available(self) -> bytes:
        chunks = []
        while True:
            try:
                chunk = os.read(self.master, 4096)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno == errno.EIO:  # no one has the slave open
                    break
                raise
            if not chunk:
                break
            chunks.append(chunk)
        return b"".join(chunks)

    def write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except BlockingIOError:
            self.overflow_bytes += len(data)  # no one reads: drop, as a radio would

    def close(self) -> None:
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class TcpTransport:
    """A TCP server for one client at a time (the PC connects with `socket://host:port`)."""

    def __init__(self, host: str, port: int) -> None:
        self.server = socket.create_server((host, port))
        self.server.setblocking(False)
        self.port = self.server.getsockname()[1]
        self.path = f"socket://{host}:{self.port}"
        self.client: socket.socket | None = None

    def _accept(self) -> None:
        if self.client is None:
            try:
                self.client, _ = self.server.accept()
                self.client.setblocking(False)
            except BlockingIOError:
                pass

    def read_available(self) -> bytes:
        self._accept()
        if self.client is None:
            return b""
        try:
            data = self.client.recv(4096)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self.client.close()
            self.client = None
        return data

    def write(self, data: bytes) -> None:
        if self.client is not None:
            with contextlib.suppress(BlockingIOError, OSError):
                self.client.sendall(data)

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        self.server.close()


@dataclass
class ServeResult:
    wall_seconds: float
    sim_seconds: float
    lag_resyncs: int  # times the simulation fell behind the wall clock and skipped ahead
    ended_by: str
    busy_seconds: float = 0.0  # wall time spent running the robot (not waiting for the clock)
    #: simulated seconds per busy wall second: how much faster than real time the robot
    #: (board and body) could run on this machine; below 1 it cannot keep real time
    real_time_factor: float | None = None


def serve(robot: VirtualRobot, transport: Any, *, speed: float = 1.0,
          stop: Callable[[], bool] = lambda: False, sessions: int | None = None,
          linger_s: float = 0.5, max_lag_s: float = 0.25) -> ServeResult:
    """Run the virtual robot in (scaled) real time on a transport until `stop()`, Ctrl-C or
    `sessions` sessions have ended (plus `linger_s` to answer the PC's last frames)."""
    wall0, sim0 = time.monotonic(), robot.time
    start_sim = sim0
    resyncs = 0
    busy = 0.0
    ended_at: float | None = None
    ended_by = "stopped"
    try:
        while not stop():
            robot.receive(transport.read_available())
            target = sim0 + (time.monotonic() - wall0) * speed
            if target - robot.time > max_lag_s:  # too slow: skip ahead rather than rush
                resyncs += 1
                sim0 = robot.time - (time.monotonic() - wall0) * speed
                target = robot.time + robot.body.dt
            t_busy = time.monotonic()
            out = robot.advance_to(target)
            busy += time.monotonic() - t_busy
            if out:
                transport.write(out)
            if sessions is not None and ended_at is None \
                    and robot.board.sessions_ended >= sessions:
                ended_at = robot.time
            if ended_at is not None and robot.time - ended_at >= linger_s:
                ended_by = f"{sessions} session(s) ended"
                break
            time.sleep(0.0005)
    except KeyboardInterrupt:
        ended_by = "interrupted (Ctrl-C)"
    simulated = robot.time - start_sim
    return ServeResult(round(time.monotonic() - wall0, 3), round(simulated, 3), resyncs,
                       ended_by, round(busy, 3), round(simulated / busy, 2) if busy > 0 else None)

