"""The wire protocol between the PC and the robot's Arduino Mega (docs/protocol.md): COBS
frames ended by 0x00, each holding type, sequence number, a fixed-size little-endian payload
and a CRC-16/XMODEM.

This module is the reference codec: the firmware's C codec is tested against it and against
the golden vectors in tests/golden/. It does no I/O.

    frame on the wire = COBS(body) 0x00
    body              = type:u8  seq:u16  payload  crc:u16     (crc over type, seq, payload)
"""

from __future__ import annotations

import binascii
import struct
from collections.abc import Callable, Iterable
from dataclasses import astuple, dataclass, field, fields
from enum import IntEnum
from typing import ClassVar

from hexgait.names import JOINTS, LEGS

#: Bumped whenever a byte of any frame changes meaning. Both sides refuse a different one.
PROTOCOL_VERSION = 1
DELIMITER = 0x00
HEADER_SIZE = 3  # type u8, seq u16
CRC_SIZE = 2
#: Longest COBS-encoded frame a receiver must buffer (without the delimiter); longer input
#: is garbage and is dropped up to the next delimiter. The longest frame (POSE) needs 30.
MAX_ENCODED_SIZE = 64

SERVO_COUNT = len(JOINTS)
TOUCH_COUNT = len(LEGS)
ADC_MAX = 1023
#: The pulse width that frees a KRS servo (REFERENCE section 2); never a position target.
FREE_PULSE_US = 50
PULSE_MIN_US, PULSE_MAX_US = 500, 2500  # the widest any calibration may allow
WATCHDOG_DEFAULT_MS = 300
WATCHDOG_MIN_MS, WATCHDOG_MAX_MS = 100, 2000
REPORT_PERIOD_MIN_MS, REPORT_PERIOD_MAX_MS = 10, 1000


class MsgType(IntEnum):
    """Message types. The high bit marks the board's messages."""

    HELLO = 0x01
    ARM = 0x02
    DISARM = 0x03
    POSE = 0x04
    HEARTBEAT = 0x05
    HELLO_ACK = 0x81
    REPORT = 0x82


class BoardState(IntEnum):
    """What the servos do (REPORT.state)."""

    RELAXED = 0  # 50 us pulses: motors free (after power-up, or DISARM mode RELAX)
    SAFE_STANCE = 1  # holding the calibrated safe stance, POSE ignored
    ARMED = 2  # following POSE frames


class DisarmMode(IntEnum):
    SAFE_STANCE = 0
    RELAX = 1


class ReportFlag:
    """Bits of REPORT.flags; the other bits are 0 in version 1."""

    WATCHDOG = 0x01  # the watchdog fired since the last ARM (safe stance by watchdog_ms)
    CLAMPED = 0x02  # a target of the last accepted POSE lay outside its pulse limits
    ALL = 0x03


class FieldError(ValueError):
    """A field outside its bounds (encoding refuses it; decoding drops the frame)."""


def crc16_xmodem(data: bytes) -> int:
    """CRC-16/XMODEM: poly 0x1021, init 0, no reflection, no final xor (check 0x31C3)."""
    return binascii.crc_hqx(data, 0)


# -- COBS ---------------------------------------------------------------------------------------


class CobsError(ValueError):
    pass


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing (Cheshire and Baker, canonical form): the result
    holds no 0x00; one byte longer than `data` below 255 bytes. The delimiter is not added."""
    out = bytearray([0])
    code_at, code = 0, 1
    last = len(data) - 1
    for i, byte in enumerate(data):
        if byte == 0:
            out[code_at] = code
            code_at, code = len(out), 1
            out.append(0)
        else:
            out.append(byte)
            code += 1
            if code == 0xFF and i < last:  # a full block of 254 bytes, and more to come
                out[code_at] = code
                code_at, code = len(out), 1
                out.append(0)
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of `cobs_encode` (input without the delimiter); CobsError on bad input."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError("zero byte inside a frame")
        end = i + code
        if end > n:
            raise CobsError("block runs past the end of the frame")
        block = data[i + 1:end]
        if 0 in block:
            raise CobsError("zero byte inside a frame")
        out += block
        i = end
        if code < 0xFF and i < n:
            out.append(0)
    return bytes(out)


# -- messages -----------------------------------------------------------------------------------


def _check_range(name: str, value: int, low: int, high: int) -> None:
    if not low <= value <= high:
        raise FieldError(f"{name} = {value} is outside [{low}, {high}]")


@dataclass(frozen=True)
class Message:
    """A message: fields in wire order; `FORMAT` is their struct layout (little-endian)."""

    TYPE: ClassVar[MsgType]
    FORMAT: ClassVar[str]

    def check(self) -> None:
        """Raise FieldError when a field is outside its bounds."""

    def values(self) -> tuple[int, ...]:
        return astuple(self)

    def pack(self) -> bytes:
        self.check()
        return struct.pack(self.FORMAT, *self.values())

    @classmethod
    def unpack(cls, payload: bytes) -> Message:
        msg = cls(*struct.unpack(cls.FORMAT, payload))
        msg.check()
        return msg

    @classmethod
    def payload_size(cls) -> int:
        return struct.calcsize(cls.FORMAT)

    def describe(self) -> str:
        """Fields as `name=value` pairs, for the frame log."""
        return " ".join(f"{f.name}={getattr(self, f.name)}" for f in fields(self))


@dataclass(frozen=True)
class Hello(Message):
    """PC -> board: open a session, agree on the version, set the report period."""

    TYPE = MsgType.HELLO
    FORMAT = "<BH"
    protocol_version: int = PROTOCOL_VERSION
    report_period_ms: int = 20

    def check(self) -> None:
        _check_range("protocol_version", self.protocol_version, 1, 255)
        _check_range("report_period_ms", self.report_period_ms, REPORT_PERIOD_MIN_MS,
                     REPORT_PERIOD_MAX_MS)


@dataclass(frozen=True)
class Arm(Message):
    """PC -> board: start following POSE frames, from the safe stance."""

    TYPE = MsgType.ARM
    FORMAT = "<H"
    watchdog_ms: int = 0  # 0: the firmware default (300 ms)

    def check(self) -> None:
        if self.watchdog_ms != 0:
            _check_range("watchdog_ms", self.watchdog_ms, WATCHDOG_MIN_MS, WATCHDOG_MAX_MS)


@dataclass(frozen=True)
class Disarm(Message):
    """PC -> board: stop following poses; hold the safe stance or free the servos."""

    TYPE = MsgType.DISARM
    FORMAT = "<B"
    mode: int = DisarmMode.SAFE_STANCE

    def check(self) -> None:
        _check_range("mode", self.mode, 0, max(DisarmMode))


@dataclass(frozen=True)
class Pose(Message):
    """PC -> board: 12 servo targets, pulse widths in microseconds, `names.JOINTS` order."""

    TYPE = MsgType.POSE
    FORMAT = f"<{SERVO_COUNT}H"
    pulses_us: tuple[int, ...] = (1500,) * SERVO_COUNT

    def __init__(self, *pulses: int | Iterable[int]) -> None:
        # Pose(1500, 1500, ...) as unpacked from the wire, Pose([1500, ...]), or Pose():
        # all at 1500 us
        if not pulses:
            pulses = ((1500,) * SERVO_COUNT,)
        values = tuple(pulses[0]) if len(pulses) == 1 and not isinstance(pulses[0], int) \
            else tuple(pulses)
        object.__setattr__(self, "pulses_us", tuple(int(v) for v in values))

    def check(self) -> None:
        if len(self.pulses_us) != SERVO_COUNT:
            raise FieldError(f"pulses_us: expected {SERVO_COUNT} values, "
                             f"got {len(self.pulses_us)}")
        # Any uint16 is a valid frame: the board clamps to its own limits (and says so).
        for i, value in enumerate(self.pulses_us):
            _check_range(f"pulses_us[{i}]", value, 0, 0xFFFF)

    def values(self) -> tuple[int, ...]:
        return self.pulses_us

    def describe(self) -> str:
        return "pulses_us=" + ",".join(str(v) for v in self.pulses_us)


@dataclass(frozen=True)
class Heartbeat(Message):
    """PC -> board: keeps the watchdog fed; nothing else."""

    TYPE = MsgType.HEARTBEAT
    FORMAT = "<"


@dataclass(frozen=True)
class HelloAck(Message):
    """Board -> PC: the answer to HELLO, sent even when the versions differ."""

    TYPE = MsgType.HELLO_ACK
    FORMAT = "<BBBBBHH"
    protocol_version: int = PROTOCOL_VERSION
    firmware_major: int = 0
    firmware_minor: int = 1
    servo_count: int = SERVO_COUNT
    touch_count: int = TOUCH_COUNT
    echo_seq: int = 0  # seq of the HELLO this answers
    calibration_crc: int = 0  # CRC-16/XMODEM of the board's servo table (docs/protocol.md)

    def check(self) -> None:
        _check_range("protocol_version", self.protocol_version, 1, 255)
        for name in ("firmware_major", "firmware_minor", "servo_count", "touch_count"):
            _check_range(name, getattr(self, name), 0, 255)
        _check_range("echo_seq", self.echo_seq, 0, 0xFFFF)
        _check_range("calibration_crc", self.calibration_crc, 0, 0xFFFF)


@dataclass(frozen=True)
class Report(Message):
    """Board -> PC, every report period once a HELLO was accepted: sensors and state."""

    TYPE = MsgType.REPORT
    FORMAT = "<BHHBBHI"
    touch: int = 0  # bit i: foot names.LEGS[i] touches the ground
    distance_adc: int = 0  # raw 10-bit ADC value of the distance sensor
    last_rx_seq: int = 0  # seq of the last valid frame the board received
    state: int = BoardState.RELAXED
    flags: int = 0  # ReportFlag bits
    rx_errors: int = 0  # frames the board dropped since power-up (saturates at 65535)
    board_ms: int = 0  # the board's millisecond clock (wraps after 49.7 days)

    def check(self) -> None:
        _check_range("touch", self.touch, 0, (1 << TOUCH_COUNT) - 1)
        _check_range("distance_adc", self.distance_adc, 0, ADC_MAX)
        _check_range("last_rx_seq", self.last_rx_seq, 0, 0xFFFF)
        _check_range("state", self.state, 0, max(BoardState))
        _check_range("flags", self.flags, 0, ReportFlag.ALL)
        _check_range("rx_errors", self.rx_errors, 0, 0xFFFF)
        _check_range("board_ms", self.board_ms, 0, 0xFFFFFFFF)

    def touch_states(self) -> tuple[bool, ...]:
        return tuple(bool(self.touch >> i & 1) for i in range(TOUCH_COUNT))


MESSAGES: dict[MsgType, type[Message]] = {
    cls.TYPE: cls for cls in (Hello, Arm, Disarm, Pose, Heartbeat, HelloAck, Report)
}
PC_TYPES = frozenset(t for t in MsgType if t < 0x80)
BOARD_TYPES = frozenset(t for t in MsgType if t >= 0x80)


def body_size(msg_type: MsgType) -> int:
    return HEADER_SIZE + MESSAGES[msg_type].payload_size() + CRC_SIZE


def wire_size(msg_type: MsgType) -> int:
    """Bytes on the wire: COBS adds one byte to a body under 255 bytes, plus the delimiter."""
    return body_size(msg_type) + 2


# -- frames -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    seq: int
    msg: Message

    @property
    def type(self) -> MsgType:
        return self.msg.TYPE


def encode_body(msg: Message, seq: int) -> bytes:
    _check_range("seq", seq, 0, 0xFFFF)
    head = struct.pack("<BH", msg.TYPE, seq) + msg.pack()
    return head + struct.pack("<H", crc16_xmodem(head))


def encode_frame(msg: Message, seq: int) -> bytes:
    """The bytes to send: COBS(type, seq, payload, crc) then the 0x00 delimiter."""
    return cobs_encode(encode_body(msg, seq)) + bytes([DELIMITER])


class BadFrame(ValueError):
    """A frame that fails a check; `reason` is one of DecodeStats' counter names."""

    def __init__(self, reason: str, detail: str) -> None:
        self.reason = reason
        super().__init__(f"{reason}: {detail}")


def decode_body(encoded: bytes, accept: frozenset[MsgType] | None = None) -> Frame:
    """One frame from its COBS bytes (without the delimiter); BadFrame when it fails."""
    try:
        body = cobs_decode(encoded)
    except CobsError as exc:
        raise BadFrame("bad_cobs", str(exc)) from None
    if len(body) < HEADER_SIZE + CRC_SIZE:
        raise BadFrame("bad_length", f"{len(body)} bytes, shorter than any frame")
    (crc,) = struct.unpack_from("<H", body, len(body) - CRC_SIZE)
    if crc16_xmodem(body[:-CRC_SIZE]) != crc:
        raise BadFrame("bad_crc", f"crc 0x{crc:04X} does not match")
    msg_type, seq = struct.unpack_from("<BH", body)
    if msg_type not in MESSAGES or (accept is not None and msg_type not in accept):
        raise BadFrame("unknown_type", f"type 0x{msg_type:02X}")
    cls = MESSAGES[MsgType(msg_type)]
    payload = body[HEADER_SIZE:-CRC_SIZE]
    if len(payload) != cls.payload_size():
        raise BadFrame("bad_length", f"{cls.__name__} payload of {len(payload)} bytes, "
                                     f"expected {cls.payload_size()}")
    try:
        return Frame(seq, cls.unpack(payload))
    except FieldError as exc:
        raise BadFrame("bad_field", str(exc)) from None


@dataclass
class DecodeStats:
    """What a decoder has seen. A bad frame is counted under exactly one reason."""

    frames: int = 0
    bad_cobs: int = 0
    bad_length: int = 0
    bad_crc: int = 0
    unknown_type: int = 0
    bad_field: int = 0
    oversize: int = 0

    @property
    def bad(self) -> int:
        return (self.bad_cobs + self.bad_length + self.bad_crc + self.unknown_type
                + self.bad_field + self.oversize)

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)} | {"bad": self.bad}


@dataclass
class FrameDecoder:
    """Bytes in, frames out, never an exception: bad frames are counted in `stats`, shown to
    `on_bad(reason, raw)` and dropped. Every 0x00 ends a frame, so one lost or corrupted byte
    costs at most the frame it hit and, when it hit a delimiter, the next one."""

    accept: frozenset[MsgType] | None = None
    on_bad: Callable[[str, bytes], None] | None = None
    stats: DecodeStats = field(default_factory=DecodeStats)
    _buffer: bytearray = field(default_factory=bytearray, repr=False)
    _overflowed: bool = field(default=False, repr=False)

    def feed(self, data: bytes) -> list[Frame]:
        out: list[Frame] = []
        for byte in data:
            if byte != DELIMITER:
                if len(self._buffer) < MAX_ENCODED_SIZE:
                    self._buffer.append(byte)
                elif not self._overflowed:
                    self._overflowed = True
                    self._bad("oversize", bytes(self._buffer))
                continue
            raw, overflowed = bytes(self._buffer), self._overflowed
            self._buffer.clear()
            self._overflowed = False
            if overflowed or not raw:
                continue  # an empty frame is idle fill; an oversize one was counted
            try:
                frame = decode_body(raw, self.accept)
            except BadFrame as exc:
                self._bad(exc.reason, raw)
                continue
            self.stats.frames += 1
            out.append(frame)
        return out

    def _bad(self, reason: str, raw: bytes) -> None:
        setattr(self.stats, reason, getattr(self.stats, reason) + 1)
        if self.on_bad is not None:
            self.on_bad(reason, raw)


def seq_newer(seq: int, than: int) -> bool:
    """Serial-number order on 16 bits: is `seq` after `than` (by less than half the range)?"""
    return 0 < (seq - than) & 0xFFFF < 0x8000


__all__ = [
    "BOARD_TYPES",
    "MESSAGES",
    "PC_TYPES",
    "PROTOCOL_VERSION",
    "Arm",
    "BoardState",
    "DecodeStats",
    "Disarm",
    "DisarmMode",
    "FieldError",
    "Frame",
    "FrameDecoder",
    "Heartbeat",
    "Hello",
    "HelloAck",
    "Message",
    "MsgType",
    "Pose",
    "Report",
    "ReportFlag",
    "body_size",
    "cobs_decode",
    "cobs_encode",
    "crc16_xmodem",
    "decode_body",
    "encode_frame",
    "wire_size",
]
