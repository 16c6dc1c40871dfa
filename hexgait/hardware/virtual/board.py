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

#: The firmware's sensing (hexgait_bridge.ino, hexgait_core.h; tests/test_firmware_core.py
#: reads them there): a touch switch's new level counts after this many equal 1 ms samples;
#: the distance is sampled every ADC_EVERY_MS and reported as the median of the last
#: ADC_SAMPLES; the ADC converts the pin's millivolts as simavr does (floor(mV * 1023 / 5000);
#: a real ATmega2560 floors mV * 1024 / 5000, at most 1 count more).
TOUCH_DEBOUNCE_SAMPLES = 3
ADC_EVERY_MS = 2
ADC_SAMPLES = 5
AVCC_MV = 5000

#: What the emulated board's UART takes per received byte: simavr 1.6 paces its receiver at
#: 11 bit times of the firmware's 57600 setting (UBRR 16: 272 cycles a bit), 2992 cycles,
#: 0.187 ms (measured in rx.csv), where the line itself (and a real board) takes 10 bits at
#: 57600 baud, 0.174 ms. The Python board uses this when it stands beside the emulated ELF.
CYCLES_PER_MS = 16_000  # the ATmega2560's 16 MHz
EMULATED_UART_BYTE_MS = 2992 / CYCLES_PER_MS
#: A byte on the robot's line: 10 bits at the link's 57600 baud.
LINE_BYTE_MS = 10 * 1000.0 / 57600
#: and the emulator's harness feeds the PC's bytes into that UART on a free-running timer of
#: one 57600-baud byte time, 2777 cycles (hexgait_sim.c's byte_cycles), from cycle 0
EMULATED_UART_FEED_CYCLES = 1000 * CYCLES_PER_MS * 10 // 57600

#: From a frame's last byte reaching the UART to its targets being what the pulse generator
#: asks for: the firmware's loop reads and decodes the frame (COBS, CRC) and a slot asks for
#: its width 24 us ahead: 0.23-0.29 ms measured on the emulated ELF (frames arriving that
#: close before a slot go out one period later), 0.26 ms in the middle.
FIRMWARE_DECODE_MS = 0.26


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
    # the time a byte takes on the UART line (a frame is taken when its last byte is in);
    # None: a frame is taken when it is received
    uart_byte_ms: float | None = None
    # bytes enter the UART only at ticks of a timer of this many cycles (16 MHz) from 0, as
    # the emulator's harness feeds them (EMULATED_UART_FEED_CYCLES); None: when they come
    uart_feed_cycles: int | None = None
    # from a frame's last byte to its targets in the pulse generator's hands (the firmware's
    # loop decodes it, then a slot asks 24 us ahead); None: at once
    decode_ms: float | None = None
    # the firmware's sensing in `step` (the body's read_inputs: touch debounced a millisecond
    # at a time, the distance voltage converted, sampled every 2 ms, the median of 5
    # reported); False: reports carry the body's read_sensors as they are
    firmware_sensing: bool = False
    # the watchdog trips early by the time the safe stance takes to reach the pins
    # (`watchdog_reach_ms`); None: the firmware's HEXGAIT_WATCHDOG_LEAD_MS (a period + 10 ms)
    watchdog_lead_ms: int | None = None
    _armed_at_ms: int | None = None
    _frozen_ack: int | None = None
    _seq: int = 0
    _last_pose_seq: int = 0
    _next_report_ms: int = 0
    _next_servo_ms: int = 0

    @classmethod
    def like_firmware(cls, calibration: Calibration, **options: Any) -> VirtualBoard:
        """The Python board as the firmware meets the world: frames cross the UART line a
        byte at a time and are decoded (FIRMWARE_DECODE_MS), the switches are debounced and
        the distance sampled and filtered as the firmware does. What `virtual-robot` runs;
        the plain constructor takes frames at once (the protocol's logic alone)."""
        return cls(calibration, **({"uart_byte_ms": LINE_BYTE_MS,
                                   "decode_ms": FIRMWARE_DECODE_MS,
                                   "firmware_sensing": True} | options))

    @classmethod
    def beside_emulator(cls, calibration: Calibration, **options: Any) -> VirtualBoard:
        """`like_firmware` with the emulated ELF's UART timing (simavr's receiver pace,
        the harness's feeding timer): the reference `FirmwareBoard` is compared with."""
        return cls.like_firmware(calibration, **({
            "uart_byte_ms": EMULATED_UART_BYTE_MS,
            "uart_feed_cycles": EMULATED_UART_FEED_CYCLES} | options))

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
        self._pulse_end_ms = np.full(len(JOINTS), np.inf)  # of each channel's last pulse
        self._pulse_us = np.full(len(JOINTS), np.nan)  # and its width (nan: none yet)
        # each channel's last complete position pulse, as FirmwareBoard reads the pins
        # (nan: none since power-up; kept while relaxed, where the pins carry free pulses)
        self._shown_us = np.full(len(JOINTS), np.nan)
        self._prev_end_ms = np.full(len(JOINTS), np.inf)
        self._prev_us = np.full(len(JOINTS), np.nan)
        self._rx_line: list[tuple[float, int]] = []  # bytes on the UART line, their arrival
        self._line_free_ms = 0.0
        self._line_fed_cycles = -(self.uart_feed_cycles or 0)
        self._sense_in = (0, 0)  # the body's touch bits and ADC count of this step
        self._adc_samples: list[int] | None = None  # None: before the firmware's setup()
        self._adc_next = 0
        self._last_adc_ms = 0
        self._touch_stable = 0
        self._touch_count = [0] * len(LEGS)

    @property
    def rx_errors(self) -> int:
        return min(self.decoder.stats.bad, 0xFFFF)

    @property
    def relaxed(self) -> bool:
        """The firmware's outputs are relaxed (free pulses), whatever the pins show yet."""
        return (self._slew_out if self.servo_slots else self.outputs_us) is None

    @property
    def first_arm_ms(self) -> int | None:
        """The board's time of its first ARM (None: never armed)."""
        return self._armed_at_ms

    def step(self, now_ms: int, body: Any) -> bytes:
        """`tick` with the body's sensors (the `Board` seam of `VirtualRobot`). The body
        then runs a step of `body.dt` on the outputs of now: bytes that cross the UART line
        within that step are decoded in it and answered at its end, as the emulated
        firmware does (their targets still wait for their arrival and decoding)."""
        if not self.firmware_sensing:
            read: Callable[[], tuple[int, int]] = body.read_sensors
        else:
            touch_raw, volts = body.read_inputs()
            mv = int(min(max(round(volts * 1000.0), 0), AVCC_MV))
            self._sense_in = (touch_raw, mv * 1023 // AVCC_MV)

            def read() -> tuple[int, int]:
                return self._touch_stable, int(np.median(self._adc_samples))
        out = b""
        end_ms = now_ms + 1000.0 * body.dt
        ms = now_ms
        while ms < end_ms - 1e-9:  # the firmware's loop within the step, a tick a millisecond
            if self.firmware_sensing:
                self._sense(ms)
            out += self.tick(ms, read, show=ms == now_ms)
            ms += 1
        return out

    def _sense(self, now_ms: int) -> None:
        """The firmware's sampling at now_ms (hexgait_bridge.ino's loop): the touch
        debounce (hg_touch_update) every millisecond, an ADC sample every ADC_EVERY_MS."""
        touch_raw, adc = self._sense_in
        if self._adc_samples is None:  # setup(): ADC_SAMPLES samples, the switches as they are
            self._adc_samples = [adc] * ADC_SAMPLES
            self._touch_stable, self._last_adc_ms = touch_raw, now_ms
            return
        for i in range(len(LEGS)):
            bit = 1 << i
            if (touch_raw ^ self._touch_stable) & bit:
                self._touch_count[i] += 1
                if self._touch_count[i] >= TOUCH_DEBOUNCE_SAMPLES:
                    self._touch_stable ^= bit
                    self._touch_count[i] = 0
            else:
                self._touch_count[i] = 0
        if now_ms - self._last_adc_ms >= ADC_EVERY_MS:
            self._last_adc_ms = now_ms
            self._adc_samples[self._adc_next] = adc
            self._adc_next = (self._adc_next + 1) % ADC_SAMPLES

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
            grid = self.uart_feed_cycles
            for byte in data:
                fed = float(now_ms)
                if grid:  # the next tick of the feeding timer, one a tick
                    cycles = max(-(-round(now_ms * CYCLES_PER_MS) // grid) * grid,
                                 self._line_fed_cycles + grid)
                    self._line_fed_cycles = cycles
                    fed = cycles / CYCLES_PER_MS
                self._line_free_ms = max(fed, self._line_free_ms) + self.uart_byte_ms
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
        for frame in self.decoder.feed(data):
            # slots before the frame's arrival (and its decoding) took the older targets
            self._run_slots(now_ms + (self.decode_ms or 0.0), show=False)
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
        if self.servo_slots:
            if self._slew_out is None:  # from relaxed the firmware's outputs start here; the
                self._slew_out = self.safe_us.copy()  # pins show it slot by slot
        elif self.outputs_us is None:
            self.outputs_us = self.safe_us.copy()  # from relaxed: the servo finds its way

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

    def tick(self, now_ms: int, read_sensors: Callable[[], tuple[int, int]],
             show: bool = True) -> bytes:
        """Watchdog, servo outputs and reports at time now_ms; returns the bytes to send.
        `show`: `outputs_us` shows the pulses ended by now (not inside a body step, whose
        pins are those of its start)."""
        early = self._take_line(now_ms) if self._rx_line else b""
        if (self.state == p.BoardState.ARMED and now_ms - self.last_valid_rx_ms
                > max(self.watchdog_ms - self.watchdog_reach_ms(), 0)):
            self._event(now_ms, "watchdog", f"reach_ms={self.watchdog_reach_ms()}")
            self._leave_armed(now_ms, "watchdog")
            self._to_safe_stance()
            self.flags |= p.ReportFlag.WATCHDOG
        if self.servo_slots:
            self._run_slots(now_ms, show)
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

    def _run_slots(self, now_ms: float, show: bool = True) -> None:
        """The pulse generator up to now_ms: every channel slot that has started takes a
        slew step towards the targets in effect (the firmware asks a slot's width just
        before it starts); `outputs_us` shows each channel's last pulse that has ended
        (`show`: not when looking ahead of the body's clock)."""
        if not self.servo_slots:
            return
        due = self._slot_next_ms <= now_ms
        while due.any():
            if self._slew_out is not None:
                out = self._slew_out.copy()
                out[due] += np.clip(self.targets_us[due] - out[due], -self.slew_us,
                                    self.slew_us)
                self._slew_out = out
                # the pulse before (ended by this slot) stays the one on show until this ends
                self._prev_end_ms[due] = self._pulse_end_ms[due]
                self._prev_us[due] = self._pulse_us[due]
                self._pulse_end_ms[due] = self._slot_next_ms[due] + out[due] / 1000.0
                self._pulse_us[due] = out[due]
            self._slot_next_ms[due] += self.servo_period_ms
            due = self._slot_next_ms <= now_ms
        if self._slew_out is None or not show:
            return  # relaxed: free pulses (the body holds where it was)
        last = np.where(self._pulse_end_ms <= now_ms, self._pulse_us,
                        np.where(self._prev_end_ms <= now_ms, self._prev_us, self._shown_us))
        fresh = ~np.isnan(last) & (last != self._shown_us)
        if fresh.any():
            self._shown_us = np.where(fresh, last, self._shown_us)
        if (fresh.any() or self.outputs_us is None) and not np.isnan(self._shown_us).any():
            self.outputs_us = self._shown_us.copy()  # a new array: the body may keep the old

    def _ack(self, now_ms: int) -> int:
        """The last_rx_seq a report carries (frozen by `freeze_ack_after_arm_ms`)."""
        freeze = self.freeze_ack_after_arm_ms
        if freeze is None or self._armed_at_ms is None or now_ms - self._armed_at_ms < freeze:
            return self.last_rx_seq
        if self._frozen_ack is None:
            self._frozen_ack = self.last_rx_seq
        return self._frozen_ack

