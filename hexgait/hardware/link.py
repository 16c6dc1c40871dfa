"""The PC end of the link: a byte transport (pyserial: a device path or any pyserial URL such
as `socket://host:port`, `loop://`, `rfc2217://host:port`; or an in-memory pipe for tests),
the framing of `hexgait.hardware.protocol` on top, sequence numbers, and a log of every frame.

Opening a port fails with one `LinkError` per cause (no such port, permission denied, busy,
not a serial device), each a one-line message the CLI prints as it is."""

from __future__ import annotations

import csv
import errno
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Protocol

from hexgait.columns import check_columns
from hexgait.hardware.protocol import (
    BOARD_TYPES,
    Frame,
    FrameDecoder,
    Message,
    Report,
    encode_frame,
)
from hexgait.runs import create_exclusive


class LinkError(RuntimeError):
    """A problem with the link to the robot; str() is a one-line message for the user."""


class PortNotFound(LinkError):
    pass


class PortPermissionDenied(LinkError):
    pass


class PortBusy(LinkError):
    pass


class PortOpenFailed(LinkError):
    pass


class HandshakeTimeout(LinkError):
    pass


class VersionMismatch(LinkError):
    pass


class RobotMismatch(LinkError):
    """The board answered but is built for another robot (servo count, calibration)."""


class LinkLost(LinkError):
    pass


class RobotDisarmed(LinkError):
    """The board left the armed state by itself (its watchdog fired, or it was reset)."""


class ArmFailed(LinkError):
    """No report said ARMED after any of the ARM tries."""


class DisarmNotConfirmed(LinkError):
    """The session ended, but no report said SAFE_STANCE after any of the DISARM tries: the
    run is not a success (the board's watchdog moves the robot to the safe stance alone)."""


# -- transports ---------------------------------------------------------------------------------


class Transport(Protocol):
    """Bytes in and out, never blocking on read."""

    def write(self, data: bytes) -> None: ...

    def read_available(self) -> bytes: ...

    def close(self) -> None: ...


@dataclass
class SerialTransport:
    """A pyserial port (opened by `open_port`)."""

    port: Any  # serial.SerialBase
    name: str = ""

    def write(self, data: bytes) -> None:
        import serial

        try:
            self.port.write(data)
        except serial.SerialTimeoutException:
            raise LinkLost(f"{self.name}: writing timed out (the other end stopped reading)"
                           ) from None
        except (serial.SerialException, OSError) as exc:
            raise LinkLost(f"{self.name}: write failed ({exc})") from None

    def read_available(self) -> bytes:
        import serial

        try:
            # in_waiting is a byte count on a device but only 0 or 1 on socket://; with
            # timeout 0, read(n) returns what is there, up to n
            waiting = self.port.in_waiting
            return self.port.read(max(waiting, 4096)) if waiting else b""
        except (serial.SerialException, OSError) as exc:
            raise LinkLost(f"{self.name}: read failed ({exc})") from None

    def close(self) -> None:
        try:
            self.port.close()
        except Exception:  # closing is best effort: the port may be gone already
            pass


@dataclass
class PipeEnd:
    """One end of an in-memory pipe. `max_read`: at most this many bytes per read (as a pty
    gives at most 4096), the rest waits for the next read."""

    inbox: deque[bytes]
    outbox: deque[bytes]
    lock: threading.Lock
    closed: bool = False
    max_read: int | None = None

    def write(self, data: bytes) -> None:
        if self.closed:
            raise LinkLost("pipe: closed")
        with self.lock:
            self.outbox.append(bytes(data))

    def read_available(self) -> bytes:
        with self.lock:
            data = b"".join(self.inbox)
            self.inbox.clear()
            if self.max_read is not None and len(data) > self.max_read:
                self.inbox.append(data[self.max_read:])
                data = data[:self.max_read]
        return data

    def close(self) -> None:
        self.closed = True


def pipe_pair() -> tuple[PipeEnd, PipeEnd]:
    """Two connected in-memory transports (what one writes the other reads): tests run the PC
    side against the virtual robot in one process with them."""
    a_to_b: deque[bytes] = deque()
    b_to_a: deque[bytes] = deque()
    lock = threading.Lock()
    return PipeEnd(b_to_a, a_to_b, lock), PipeEnd(a_to_b, b_to_a, lock)


_BUSY_ERRNOS = {errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK}


def open_port(port: str, baud: int) -> SerialTransport:
    """Open a device path or a pyserial URL, exclusively (a second opener gets PortBusy)."""
    import serial

    is_url = "://" in port
    if not is_url and not os.path.exists(port):
        raise PortNotFound(f"port {port} does not exist (is the radio adapter plugged in? "
                           "`ls /dev/serial/by-id/` lists serial devices)")
    try:
        handle = serial.serial_for_url(port, baudrate=baud, timeout=0, write_timeout=1.0,
                                       exclusive=True)
    except ValueError as exc:
        raise PortOpenFailed(f"cannot open {port}: {exc}") from None
    except (serial.SerialException, OSError) as exc:
        code = getattr(exc, "errno", None)
        text = str(exc)
        if code in (errno.EACCES, errno.EPERM) or "Permission denied" in text:
            raise PortPermissionDenied(
                f"permission denied on {port} (add your user to the port's group, e.g. "
                "`sudo usermod -aG dialout $USER`, then log in again)") from None
        if code in _BUSY_ERRNOS or "exclusively lock" in text or "busy" in text.lower():
            raise PortBusy(f"port {port} is busy: another program holds it (a second hexgait, "
                           "a serial monitor, ModemManager)") from None
        if code == errno.ENOENT:
            raise PortNotFound(f"port {port} does not exist") from None
        if "Connection refused" in text:
            raise PortOpenFailed(f"nothing answers at {port} (connection refused)") from None
        if "Inappropriate ioctl" in text or "configure port" in text:
            raise PortOpenFailed(f"{port} is not a serial device") from None
        raise PortOpenFailed(f"cannot open {port}: {text}") from None
    try:
        handle.reset_input_buffer()  # stale bytes from an earlier session
    except Exception:  # not every URL handler supports it
        pass
    return SerialTransport(handle, port)


# -- the frame log ------------------------------------------------------------------------------


class FrameLog:
    """frames.csv: one row per frame sent, received, dropped as bad, or (dry run) not sent.
    Flushed every `flush_every_s`, so an interrupted run keeps nearly everything."""

    COLUMNS = ("t_s", "dir", "type", "seq", "size_bytes", "fields", "hex")

    def __init__(self, path: Path, clock: Callable[[], float] = time.monotonic,
                 flush_every_s: float = 0.5) -> None:
        self._handle: IO[str] = create_exclusive(path)  # never through a planted link
        self._writer = csv.writer(self._handle)
        check_columns(self.COLUMNS, path.name)
        self._writer.writerow(self.COLUMNS)
        self._clock = clock
        self._flush_every = flush_every_s
        self._last_flush = clock()
        self.rows = 0

    def write(self, t: float, direction: str, kind: str, seq: int | str, raw: bytes,
              fields: str) -> None:
        self._writer.writerow((f"{t:.6f}", direction, kind, seq, len(raw), fields, raw.hex()))
        self.rows += 1
        now = self._clock()
        if now - self._last_flush >= self._flush_every:
            self._handle.flush()
            self._last_flush = now

    def close(self) -> None:
        if not self._handle.closed:
            self._handle.flush()
            self._handle.close()


# -- the link -----------------------------------------------------------------------------------


@dataclass
class LinkStats:
    tx_frames: int = 0
    tx_bytes: int = 0
    rx_bytes: int = 0
    rx_frames: int = 0
    reports: int = 0
    frames_lost: int = 0  # board frames missing: gaps in the board's sequence numbers

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class Link:
    """Frames over a transport. `send` numbers the PC's frames; `poll` returns the board's
    valid frames with the time they were read, and counts the rest."""

    transport: Transport
    clock: Callable[[], float] = time.monotonic
    log: FrameLog | None = None
    stats: LinkStats = field(default_factory=LinkStats)
    next_seq: int = 0
    sent_at: dict[int, float] = field(default_factory=dict)
    decoder: FrameDecoder = field(init=False)
    _t0: float = field(init=False)
    _board_seq: int | None = None

    def __post_init__(self) -> None:
        self._t0 = self.clock()
        self.decoder = FrameDecoder(accept=BOARD_TYPES, on_bad=self._log_bad)

    def now(self) -> float:
        """Seconds since the link was made (the time base of the frame log)."""
        return self.clock() - self._t0

    def send(self, msg: Message) -> int:
        seq = self.next_seq
        self.next_seq = (seq + 1) & 0xFFFF
        data = encode_frame(msg, seq)
        t = self.now()
        self.transport.write(data)
        self.stats.tx_frames += 1
        self.stats.tx_bytes += len(data)
        self.sent_at[seq] = t
        if len(self.sent_at) > 1024:  # keep the recent ones, for the report age
            for old in list(self.sent_at)[:512]:
                del self.sent_at[old]
        if self.log is not None:
            self.log.write(t, "tx", msg.TYPE.name, seq, data, msg.describe())
        return seq

    def note_unsent(self, msg: Message) -> None:
        """Log a frame that a dry run would have sent."""
        if self.log is not None:
            self.log.write(self.now(), "dry", msg.TYPE.name, "", encode_frame(msg, 0),
                           msg.describe())

    def send_flush(self) -> None:
        """A lone delimiter: ends whatever partial frame the board holds (sent before the
        first HELLO, so garbage from an earlier session cannot swallow it)."""
        self.transport.write(b"\x00")
        self.stats.tx_bytes += 1

    def poll(self) -> list[tuple[float, Frame]]:
        data = self.transport.read_available()
        if not data:
            return []
        t = self.now()
        self.stats.rx_bytes += len(data)
        out = []
        for frame in self.decoder.feed(data):
            self.stats.rx_frames += 1
            if isinstance(frame.msg, Report):
                self.stats.reports += 1
            if self._board_seq is not None:
                # the board numbers every frame it sends: a gap is a lost frame
                self.stats.frames_lost += max(0, ((frame.seq - self._board_seq) & 0xFFFF) - 1)
            self._board_seq = frame.seq
            if self.log is not None:
                # a valid frame re-encodes to exactly the bytes that arrived
                self.log.write(t, "rx", frame.type.name, frame.seq,
                               encode_frame(frame.msg, frame.seq), frame.msg.describe())
            out.append((t, frame))
        return out

    def drain(self, max_reads: int = 64) -> list[tuple[float, Frame]]:
        """Everything the transport holds now: reads until a read comes back empty (a pty
        gives at most 4096 bytes a read), at most `max_reads` reads so that a flood cannot
        hold the PC here; the last report returned is then the newest that had arrived."""
        out: list[tuple[float, Frame]] = []
        for _ in range(max_reads):
            before = self.stats.rx_bytes
            out += self.poll()
            if self.stats.rx_bytes == before:
                break
        return out

    def _log_bad(self, reason: str, raw: bytes) -> None:
        if self.log is not None:
            self.log.write(self.now(), "rx", "BAD", "", raw, f"reason={reason}")

    def close(self) -> None:
        self.transport.close()
        if self.log is not None:
            self.log.close()
