"""`VirtualBoard`: what the Arduino firmware does with frames and time (docs/protocol.md,
"Behaviour"), in Python: the reference the C firmware is checked against."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import Calibration
from hexgait.hardware.firmware_header import servo_slot_offsets_us
from hexgait.names import JOINTS, LEGS

#: When the emulated ELF's pulse generator starts its timer, in board (body) microseconds:
#: the firmware's setup() until hg_pulses_start (1538.8 us) plus Timer1's first wrap
#: (65536 ticks, 32 768 us: simavr fires the first compare only after it, docs/hardware.md
#: section 7), measured: channel 0's first pulse rises at cycle 550 509 = this + 100 us
#: (HEXGAIT_SERVO_FRAME_START_US). tests/test_firmware_in_the_loop.py checks every pulse
#: of a walk through the ELF against it. A real board starts at about 1.5 ms.
EMULATED_PULSE_ORIGIN_US = 34306.8


@dataclass
class VirtualBoard:
    """What the Arduino firmware does with frames and time (docs/protocol.md, "Behaviour").
    Time is the board's millisecond clock, passed in.

    Misbehaviours, for the PC's safety tests (all off by default): `ignore_arm` (ARM frames
    have no effect), `ignore_disarm` (DISARM frames have no effect), `freeze_ack_after_arm_ms`
    (from this long after arming on, its reports keep the last_rx_seq they had: it reports
    ARMED but stops acknowledging), `flood` (this many extra REPORT frames on every tick,
    whatever the period).

    Servo timing (`servo_slots`, the default): as the firmware's pulse generator
    (hexgait_pulses.c), each channel c takes its next slew step towards the newest target
    once per servo period, at its own slot of the pulse frame (`slot_ms`[c]: the origin
    `pulse_origin_us` plus `servo_slot_offsets_us`), and `outputs_us`[c], what the body
    follows, is that pulse once it has ended (the last complete pulse on the pin, as
    `FirmwareBoard` reads them). `servo_slots=False`: all 12 outputs step at once every
    period (the firmware core's `hg_board_servo_period`, as its host tests drive it)."""

    calibration: Calibration
    protocol_version: int = p.PROTOCOL_VERSION
    firmware: tuple[int, int] = (0, 1)
    calibration_crc: int | None = None  # None: the calibration's own
    state: p.BoardState = p.BoardState.RELAXED
    flags: int = 0
    hello_done: bool = False
    report_period_ms: int = 20
    watchdog_ms: int = p.WATCHDOG_DEFAULT_MS
    last_rx_seq: int = 0
    last_valid_rx_ms: int = 0
    sessions_ended: int = 0  # times the board left ARMED (DISARM or watchdog)
    events: list[tuple[int, str, str]] = field(default_factory=list)
    decoder: p.FrameDecoder = field(default_factory=lambda: p.FrameDecoder(accept=p.PC_TYPES))
    targets_us: np.ndarray = field(init=False)
    outputs_us: np.ndarray | None = None  # None: relaxed (50 us pulses)
    frames_sent: int = 0
    ignore_arm: bool = False
    ignore_disarm: bool = False
    freeze_ack_after_arm_ms: int | None = None
    flood: int = 0
    servo_slots: bool = True
    pulse_origin_us: float = EMULATED_PULSE_ORIGIN_US
    uart_byte_ms: float | None = None  # None: a frame is taken when it is received
    # the watchdog trips early by the time the safe stance takes to reach the pins
    # (`watchdog_reach_ms`); None: the firmware's HEXGAIT_WATCHDOG_LEAD_MS (a period + 10 ms)
    watchdog_lead_ms: int | None = None
    _armed_at_ms: int | None = None
    _frozen_ack: int | None = None
    _seq: int = 0
    _last_pose_seq: int = 0
    _next_report_ms: int = 0
    _next_servo_ms: int = 0

    def __post_init__(self) -> None:
        self.safe_us = self.calibration.safe_pulses_us.copy()
        self.min_us, self.max_us = self.calibration.pulse_limits_us
        sf = self.calibration.servo_file
        self.servo_period_ms = sf.period_us / 1000.0
        self.slew_us = self.calibration.slew_us_per_period
        if self.watchdog_lead_ms is None:  # HEXGAIT_WATCHDOG_LEAD_MS
            self.watchdog_lead_ms = sf.period_us // 1000 + 10
        self.targets_us = self.safe_us.copy()
        offsets = np.array(servo_slot_offsets_us(sf.period_us, len(JOINTS)))
        self.slot_ms = (self.pulse_origin_us + offsets) / 1000.0  # each channel's first slot
        self._slot_next_ms = self.slot_ms.copy()
        self._slew_out: np.ndarray | None = None  # the firmware's output_us (None: relaxed)
        self._pulse_end_ms = np.full(len(JOINTS), -np.inf)  # of each channel's last pulse
        self._pulse_us = self.safe_us.copy()  # and its width
        self._rx_line: list[tuple[float, int]] = []  # bytes on the UART line, their arrival
        self._line_free_ms = 0.0

    @property
    def rx_errors(self) -> int:
        return min(self.decoder.stats.bad, 0xFFFF)

    @property
    def first_arm_ms(self) -> int | None:
        """The board's time of its first ARM (None: never armed)."""
        return self._armed_at_ms

    def step(self, now_ms: int, body: Any) -> bytes:
        """`tick` with the body's sensors (the `Board` seam of `VirtualRobot`)."""
        return self.tick(now_ms, body.read_sensors)

    def stats(self) -> dict[str, Any]:
        return {"board": "python", "board_decoder": self.decoder.stats.as_dict(),
                "board_frames_sent": self.frames_sent, "sessions_ended": self.sessions_ended}

    def close(self) -> None:
        """Nothing to release (a firmware board stops its emulator)."""

    def _event(self, now_ms: int, what: str, detail: str = "") -> None:
        self.events.append((now_ms, what, detail))

    def _frame(self, msg: p.Message) -> bytes:
        data = p.encode_frame(msg, self._seq)
        self._seq = (self._seq + 1) & 0xFFFF
        self.frames_sent += 1
        return data

    def receive(self, data: bytes, now_ms: int) -> bytes:
        """Bytes from the PC; returns the bytes to answer at once (HELLO_ACK). With
        `uart_byte_ms`, the bytes cross the line one after another (a frame is taken when
        its last byte has arrived, as the firmware's UART does), from now_ms on."""
        if self.uart_byte_ms is not None:
            for byte in data:
                self._line_free_ms = max(float(now_ms), self._line_free_ms) + self.uart_byte_ms
                self._rx_line.append((self._line_free_ms, byte))
            return self._take_line(now_ms)
        return self._decode(data, now_ms)

    def _take_line(self, now_ms: float) -> bytes:
        """The bytes that have crossed the line by now_ms, each at its arrival time."""
        out, taken = b"", 0
        for at, byte in self._rx_line:
            if at > now_ms:
                break
            out += self._decode(bytes([byte]), at)
            taken += 1
        del self._rx_line[:taken]
        return out

    def _decode(self, data: bytes, now_ms: float) -> bytes:
        out = b""
        self._run_slots(now_ms)  # slots before the frame's arrival took the older targets
        for frame in self.decoder.feed(data):
            self.last_rx_seq = frame.seq
            self.last_valid_rx_ms = now_ms  # every valid frame feeds the watchdog
            out += self._handle(frame, now_ms)
        return out

    def _handle(self, frame: p.Frame, now_ms: int) -> bytes:
        msg = frame.msg
        if isinstance(msg, p.Hello):
            crc = self.calibration.crc if self.calibration_crc is None else self.calibration_crc
            ack = p.HelloAck(self.protocol_version, *self.firmware, len(JOINTS), len(LEGS),
                             frame.seq, crc)
            if self.state == p.BoardState.ARMED:  # a new session never inherits the arming
                self._leave_armed(now_ms, "new session")
                self._to_safe_stance()
            if msg.protocol_version != self.protocol_version:
                self.hello_done = False
                self._event(now_ms, "hello_refused", f"version {msg.protocol_version}")
                return self._frame(ack)
            self.hello_done = True
            self.report_period_ms = msg.report_period_ms
            self._next_report_ms = now_ms + msg.report_period_ms
            self._event(now_ms, "hello", f"report_period_ms={msg.report_period_ms}")
            return self._frame(ack)
        if isinstance(msg, p.Arm):
            if self.ignore_arm:
                self._event(now_ms, "arm_ignored")
                return b""
            if not self.hello_done:
                self._event(now_ms, "arm_refused", "no accepted HELLO")
                return b""
            self.watchdog_ms = msg.watchdog_ms or p.WATCHDOG_DEFAULT_MS
            if self.state != p.BoardState.ARMED:
                self._to_safe_stance()
                self.state = p.BoardState.ARMED
                self._last_pose_seq = frame.seq
                if self._armed_at_ms is None:
                    self._armed_at_ms = now_ms
            self.flags &= ~p.ReportFlag.WATCHDOG
            self._event(now_ms, "arm", f"watchdog_ms={self.watchdog_ms}")
        elif isinstance(msg, p.Disarm):
            if self.ignore_disarm:
                self._event(now_ms, "disarm_ignored")
                return b""
            if self.state == p.BoardState.ARMED:
                self._leave_armed(now_ms, "disarm")
            if msg.mode == p.DisarmMode.RELAX:
                self.state = p.BoardState.RELAXED
                self.outputs_us = None
                self._slew_out = None
            else:
                self._to_safe_stance()
            self._event(now_ms, "disarm", p.DisarmMode(msg.mode).name)
        elif isinstance(msg, p.Pose):
            if self.state == p.BoardState.ARMED and p.seq_newer(frame.seq, self._last_pose_seq):
                self._last_pose_seq = frame.seq
                pulses = np.array(msg.pulses_us)
                clamped = np.clip(pulses, self.min_us, self.max_us)
                self.targets_us = clamped
                if np.any(clamped != pulses):
                    self.flags |= p.ReportFlag.CLAMPED
                else:
                    self.flags &= ~p.ReportFlag.CLAMPED
        return b""

    def _to_safe_stance(self) -> None:
        self.state = p.BoardState.SAFE_STANCE
        self.targets_us = self.safe_us.copy()
        if self.outputs_us is None:
            self.outputs_us = self.safe_us.copy()  # from relaxed: the servo finds its way
            self._slew_out = self.safe_us.copy()
            self._pulse_us = self.safe_us.copy()
            self._pulse_end_ms[:] = -np.inf

    def _leave_armed(self, now_ms: int, why: str) -> None:
        self.sessions_ended += 1
        self._event(now_ms, "disarmed", why)

    def watchdog_reach_ms(self) -> int:
        """How long the safe stance takes to reach the pins from the outputs now (ms), as
        the firmware's hg_watchdog_reach_ms: the fixed lead and whole servo periods of slew
        from the farthest output. The watchdog trips this much before `watchdog_ms`, so the
        safe stance is on the pins by then from any pose."""
        out = self._slew_out if self.servo_slots else self.outputs_us
        far = 0 if out is None else int(np.max(np.abs(np.asarray(out) - self.safe_us)))
        periods = -(-far // self.slew_us)
        return min(self.watchdog_lead_ms
                   + periods * (self.calibration.servo_file.period_us // 1000), 0xFFFF)

    def tick(self, now_ms: int, read_sensors: Callable[[], tuple[int, int]]) -> bytes:
        """Watchdog, servo outputs and reports at time now_ms; returns the bytes to send."""
        early = self._take_line(now_ms) if self._rx_line else b""
        if (self.state == p.BoardState.ARMED and now_ms - self.last_valid_rx_ms
                > max(self.watchdog_ms - self.watchdog_reach_ms(), 0)):
            self._event(now_ms, "watchdog", f"reach_ms={self.watchdog_reach_ms()}")
            self._leave_armed(now_ms, "watchdog")
            self._to_safe_stance()
            self.flags |= p.ReportFlag.WATCHDOG
        if self.servo_slots:
            self._run_slots(now_ms)
        elif now_ms >= self._next_servo_ms:
            self._next_servo_ms = now_ms + self.servo_period_ms
            if self.outputs_us is not None:
                self.outputs_us = self.outputs_us + np.clip(self.targets_us - self.outputs_us,
                                                            -self.slew_us, self.slew_us)
        if not self.hello_done:
            return early
        due = now_ms >= self._next_report_ms
        if not due and not self.flood:
            return early
        if due:
            self._next_report_ms = max(self._next_report_ms + self.report_period_ms,
                                       now_ms + 1)
        touch, adc = read_sensors()
        report = p.Report(touch, adc, self._ack(now_ms), int(self.state), self.flags,
                          self.rx_errors, now_ms & 0xFFFFFFFF)
        return early + b"".join(self._frame(report) for _ in range(int(due) + self.flood))

    def _run_slots(self, now_ms: float) -> None:
        """The pulse generator up to now_ms: every channel slot that has started takes a
        slew step towards the targets in effect (the firmware asks a slot's width just
        before it starts); `outputs_us` shows each channel's last pulse that has ended."""
        if not self.servo_slots:
            return
        due = self._slot_next_ms <= now_ms
        while due.any():
            if self._slew_out is not None:
                out = self._slew_out.copy()
                out[due] += np.clip(self.targets_us[due] - out[due], -self.slew_us,
                                    self.slew_us)
                self._slew_out = out
                self._pulse_end_ms[due] = self._slot_next_ms[due] + out[due] / 1000.0
                self._pulse_us[due] = out[due]
            self._slot_next_ms[due] += self.servo_period_ms
            due = self._slot_next_ms <= now_ms
        if self.outputs_us is None:
            return
        ended = self._pulse_end_ms <= now_ms
        if np.any(self.outputs_us[ended] != self._pulse_us[ended]):
            shown = self.outputs_us.copy()  # a new array: the body may keep the old one
            shown[ended] = self._pulse_us[ended]
            self.outputs_us = shown

    def _ack(self, now_ms: int) -> int:
        """The last_rx_seq a report carries (frozen by `freeze_ack_after_arm_ms`)."""
        freeze = self.freeze_ack_after_arm_ms
        if freeze is None or self._armed_at_ms is None or now_ms - self._armed_at_ms < freeze:
            return self.last_rx_seq
        if self._frozen_ack is None:
            self._frozen_ack = self.last_rx_seq
        return self._frozen_ack

