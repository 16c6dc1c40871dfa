"""`HardwareRobot`: the `Robot` of the real robot, over a `Link` to the board."""

from __future__ import annotations

import math
import signal
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexgait.gait.patterns import RobotState
from hexgait.gait.sensors import NearestHold
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import Calibration, HardwareSettings
from hexgait.hardware.link import (
    HandshakeTimeout,
    Link,
    LinkError,
    LinkLost,
    RobotDisarmed,
    RobotMismatch,
    VersionMismatch,
)
from hexgait.names import JOINTS, LEGS


@dataclass
class RobotStats:
    clamped_joint_commands: int = 0  # joint targets outside the joint limits, clamped here
    board_clamped_reports: int = 0  # reports whose CLAMPED flag was set
    report_ages_s: list[float] = field(default_factory=list)  # now - send time of last_rx_seq
    max_report_gap_s: float = 0.0

    def summary(self) -> dict[str, Any]:
        ages = self.report_ages_s
        return {"clamped_joint_commands": self.clamped_joint_commands,
                "board_clamped_reports": self.board_clamped_reports,
                "report_age_median_ms": round(1000 * statistics.median(ages), 2) if ages else None,
                "report_age_max_ms": round(1000 * max(ages), 2) if ages else None,
                "max_report_gap_ms": round(1000 * self.max_report_gap_s, 2)}


@dataclass
class HardwareRobot:
    """The `Robot` of the real robot, over a `Link`.

    - `sense()`: the latest report. The angles are the last commanded ones: hobby servos
      give no position feedback. Touch from the report's bits; distance from the raw ADC value
      through the calibration table, the window and the hold of the experiment config.
    - `command()`: clamps to the joint limits (nan: hold), then moves the target towards it
      at no more than the servo speed, and sends it as a POSE frame.
    - `wait()`: keeps sending POSE frames (HEARTBEAT in a dry run) at the pose rate and
      reading reports; raises LinkLost when no valid report came for `link_timeout_s`,
      RobotDisarmed when the board left the armed state by itself.
    - `torso_pose()`: None; the robot cannot know where it is."""

    link: Link
    calibration: Calibration
    settings: HardwareSettings
    window_m: tuple[float, float] = (0.10, 0.80)
    hold_s: float = 0.0
    dry_run: bool = False
    sleep: Callable[[float], None] = time.sleep
    on_report: Callable[[float, p.Frame, float], None] | None = None
    stats: RobotStats = field(default_factory=RobotStats)
    hello: p.HelloAck | None = None
    armed: bool = False
    arm_sent: bool = False
    report: p.Report | None = None
    report_t: float = -math.inf
    _target: np.ndarray = field(init=False)
    _goal: np.ndarray = field(init=False)
    _last_tick: float = field(init=False)
    _hold: NearestHold = field(init=False)
    _t0: float = field(init=False)
    _period: float = field(init=False)

    def __post_init__(self) -> None:
        self._target = self.calibration.safe_angles_rad.copy()
        self._goal = self._target.copy()
        self._last_tick = self.link.now()
        self._hold = NearestHold(self.hold_s)
        self._t0 = self.link.now()
        self._period = 1.0 / self.settings.pose_rate_hz

    # -- session --------------------------------------------------------------------------------
    def handshake(self) -> p.HelloAck:
        """HELLO until a HELLO_ACK answers it; checks version, servo count, calibration."""
        s = self.settings
        self.link.send_flush()
        for _ in range(s.handshake_tries):
            seq = self.link.send(p.Hello(p.PROTOCOL_VERSION, s.report_period_ms))
            deadline = self.link.now() + s.handshake_timeout_s
            while self.link.now() < deadline:
                for t, frame in self.link.poll():
                    if isinstance(frame.msg, p.HelloAck) and frame.msg.echo_seq == seq:
                        self._check_hello(frame.msg)
                        self.hello = frame.msg
                        self.report_t = t  # the link timeout counts from here
                        return frame.msg
                    # anything else is left over from an earlier session
                self.sleep(0.005)
        raise HandshakeTimeout(
            f"no answer to the handshake after {s.handshake_tries} tries "
            f"({s.handshake_tries * s.handshake_timeout_s:g} s): is the robot powered, its "
            f"radio paired, and the firmware's baud {s.baud}?")

    def _check_hello(self, ack: p.HelloAck) -> None:
        if ack.protocol_version != p.PROTOCOL_VERSION:
            raise VersionMismatch(
                f"protocol version mismatch: the robot speaks version {ack.protocol_version}, "
                f"this hexgait speaks version {p.PROTOCOL_VERSION} (flash the firmware that "
                "matches this hexgait, or use the hexgait that matches the firmware)")
        if ack.servo_count != len(JOINTS) or ack.touch_count != len(LEGS):
            raise RobotMismatch(f"the robot reports {ack.servo_count} servos and "
                                f"{ack.touch_count} touch switches, expected {len(JOINTS)} "
                                f"and {len(LEGS)}")
        if ack.calibration_crc != self.calibration.crc:
            raise RobotMismatch(
                f"the firmware was built with another servo calibration (crc "
                f"0x{ack.calibration_crc:04X}, this calibration 0x{self.calibration.crc:04X}): "
                "regenerate its header with `hexgait firmware-header` and flash it")

    def arm(self) -> None:
        """ARM, then wait for a report that says ARMED after it. The board starts from its
        safe stance, so the PC's target starts there too."""
        if self.dry_run:
            return
        self.arm_sent = True
        seq = self.link.send(p.Arm(self.settings.watchdog_ms))
        self._target = self.calibration.safe_angles_rad.copy()
        self._goal = self._target.copy()
        deadline = self.link.now() + self.settings.arm_timeout_s
        next_beat = self.link.now() + self._period
        while (now := self.link.now()) < deadline:
            self._service(check_state=False)
            r = self.report
            if (r is not None and r.state == p.BoardState.ARMED
                    and not p.seq_newer(seq, r.last_rx_seq)):
                self.armed = True
                self._last_tick = self.link.now()
                return
            if now >= next_beat:  # armed already, perhaps: keep its watchdog fed
                self.link.send(p.Heartbeat())
                next_beat = now + self._period
            self.sleep(0.002)
        raise LinkError(f"the robot did not arm within {self.settings.arm_timeout_s:g} s "
                        "(no report saying ARMED after the ARM frame)")

    def move_to(self, angles_rad: np.ndarray, settle_s: float = 0.0) -> None:
        """Command a pose and wait until the rate-limited target reaches it, plus settle_s."""
        self.command(angles_rad)
        remaining = float(np.max(np.abs(self._goal - self._target))) / \
            self.calibration.max_speed_rad_s
        self.wait(remaining + self._period + settle_s)

    def safe_stop(self, tries: int = 3) -> bool | None:
        """DISARM to the safe stance, repeated until a report confirms it (True) or not
        (False; the board's watchdog then holds the safe stance); never raises. None: no ARM
        was sent, nothing to stop. Ctrl-C and SIGTERM are ignored meanwhile, so a second one
        cannot cut the disarm short."""
        if not self.arm_sent:
            return None  # never armed in this session: a DISARM would move a relaxed robot
        restore: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                restore[sig] = signal.getsignal(sig)
                signal.signal(sig, signal.SIG_IGN)
        try:
            for _ in range(tries):
                try:
                    seq = self.link.send(p.Disarm(p.DisarmMode.SAFE_STANCE))
                except LinkError:
                    continue
                deadline = self.link.now() + 0.1
                while self.link.now() < deadline:
                    try:
                        self._service(check_state=False, check_timeout=False)
                    except LinkError:
                        break
                    r = self.report
                    if (r is not None and r.state == p.BoardState.SAFE_STANCE
                            and not p.seq_newer(seq, r.last_rx_seq)):
                        self.armed = False
                        return True
                    self.sleep(0.005)
            self.armed = False
            return False
        finally:
            for sig, handler in restore.items():
                signal.signal(sig, handler if handler is not None else signal.SIG_DFL)

    # -- Robot interface ------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.link.now() - self._t0

    def sense(self) -> RobotState:
        self._service()
        r = self.report
        if r is None:
            raise LinkLost("no report from the robot yet")
        distance = self.calibration.distance_m(r.distance_adc, self.window_m)
        distance = self._hold(self.time, distance)
        return RobotState(self._target.copy(), np.array(r.touch_states()), distance)

    def command(self, angles_rad: np.ndarray) -> None:
        goal = np.asarray(angles_rad, dtype=float)
        goal = np.where(np.isnan(goal), self._goal, goal)
        self._goal, clamped = self.calibration.clamp_angles(goal)
        self.stats.clamped_joint_commands += clamped
        self._tick()

    def wait(self, seconds: float) -> None:
        deadline = self.link.now() + seconds
        next_tick = self._last_tick + self._period
        while (now := self.link.now()) < deadline:
            self._service()
            if now >= next_tick:
                self._tick()
                next_tick = max(next_tick + self._period, now + 0.5 * self._period)
            # short sleeps: reports are read within 2 ms of arriving
            self.sleep(min(max(min(next_tick, deadline) - now, 1e-4), 0.002))
        self._service()

    def torso_pose(self) -> None:
        return None

    # -- internals ------------------------------------------------------------------------------
    def _tick(self) -> None:
        """Move the target towards the goal by what the servo speed allows since the last
        tick (at most two periods' worth, so a late tick never jumps), and send it."""
        now = self.link.now()
        dt = min(now - self._last_tick, 2 * self._period)
        self._last_tick = now
        step = self.calibration.max_speed_rad_s * max(dt, 0.0)
        self._target = self._target + np.clip(self._goal - self._target, -step, step)
        pose = p.Pose(self.calibration.pulses_us(self._target).tolist())
        if self.armed:
            self.link.send(pose)
        else:
            self.link.note_unsent(pose)
            self.link.send(p.Heartbeat())

    def _service(self, check_state: bool = True, check_timeout: bool = True) -> None:
        for t, frame in self.link.poll():
            if not isinstance(frame.msg, p.Report):
                continue  # a late HELLO_ACK of a repeated HELLO
            r = frame.msg
            if math.isfinite(self.report_t):
                self.stats.max_report_gap_s = max(self.stats.max_report_gap_s, t - self.report_t)
            self.report, self.report_t = r, t
            sent = self.link.sent_at.get(r.last_rx_seq)
            if sent is not None:
                self.stats.report_ages_s.append(t - sent)
            if r.flags & p.ReportFlag.CLAMPED:
                self.stats.board_clamped_reports += 1
            if self.on_report is not None:
                self.on_report(t, frame, self.calibration.distance_m(r.distance_adc,
                                                                     self.window_m))
        now = self.link.now()
        if check_timeout and now - self.report_t > self.settings.link_timeout_s:
            raise LinkLost(f"link lost: no valid report for {now - self.report_t:.2f} s "
                           f"(link_timeout_s {self.settings.link_timeout_s:g})")
        r = self.report
        if check_state and self.armed and r is not None and r.state != p.BoardState.ARMED:
            why = ("its watchdog fired: it got no valid frame for "
                   f"{self.settings.watchdog_ms} ms" if r.flags & p.ReportFlag.WATCHDOG
                   else f"it reports state {p.BoardState(r.state).name}")
            raise RobotDisarmed(f"the robot disarmed itself ({why})")


