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
    ArmFailed,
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
    ack_age_max_s: float = 0.0  # largest acknowledgement age seen while checking the link
    data_ages_s: list[float] = field(default_factory=list)  # at each sense(): the data's age
    data_age_bound_s: float = 0.0
    data_age_over_bound: int = 0  # decisions taken on data older than the bound
    arm_tries: int = 0  # ARM frames sent
    disarm_tries: int = 0  # DISARM frames sent

    def summary(self) -> dict[str, Any]:
        def ms(x: float | None) -> float | None:
            return None if x is None else round(1000 * x, 2)

        ages, data = self.report_ages_s, self.data_ages_s
        return {"clamped_joint_commands": self.clamped_joint_commands,
                "board_clamped_reports": self.board_clamped_reports,
                "report_age_median_ms": ms(statistics.median(ages)) if ages else None,
                "report_age_max_ms": ms(max(ages)) if ages else None,
                "max_report_gap_ms": ms(self.max_report_gap_s),
                "ack_age_max_ms": ms(self.ack_age_max_s),
                "data_age_median_ms": ms(statistics.median(data)) if data else None,
                "data_age_max_ms": ms(max(data)) if data else None,
                "data_age_bound_ms": ms(self.data_age_bound_s),
                "data_age_over_bound": self.data_age_over_bound,
                "arm_tries": self.arm_tries, "disarm_tries": self.disarm_tries}


@dataclass
class HardwareRobot:
    """The `Robot` of the real robot, over a `Link`.

    - `sense()`: the latest report. The angles are the last commanded ones: hobby servos
      give no position feedback. Touch from the report's bits; distance from the raw ADC value
      through the calibration table, the window and the hold of the experiment config.
    - `command()`: clamps to the joint limits (nan: hold), then moves the target towards it
      at no more than the servo speed, and sends it as a POSE frame.
    - `wait()`: keeps sending POSE frames (HEARTBEAT in a dry run) at the pose rate and
      reading reports; raises LinkLost when no valid report came for `link_timeout_s`, when
      the reports acknowledge no frame sent in the last `link_timeout_s` (acknowledgement
      age), or when the newest report is older than `link_timeout_s` by the board's clock
      (data age: reports stuck behind a backlog); RobotDisarmed when the board left the armed
      state by itself.
    - Every read drains the input (`Link.drain`), so a decision uses the newest report;
      `sense()` records the data's age and calls `warn` (once) when it passes
      `settings.data_age_bound_s`.
    - `torso_pose()`: None; the robot cannot know where it is."""

    link: Link
    calibration: Calibration
    settings: HardwareSettings
    window_m: tuple[float, float] = (0.10, 0.80)
    hold_s: float = 0.0
    dry_run: bool = False
    sleep: Callable[[float], None] = time.sleep
    on_report: Callable[[float, p.Frame, float], None] | None = None
    warn: Callable[[str], None] | None = None
    stats: RobotStats = field(default_factory=RobotStats)
    hello: p.HelloAck | None = None
    armed: bool = False
    arm_sent: bool = False
    report: p.Report | None = None
    report_t: float = -math.inf
    report_board_s: float = math.nan  # the newest report's board time (s)
    ack_sent_t: float = -math.inf  # send time of the newest frame the board acknowledged
    _clock_offset: float = math.inf  # least (arrival - board time) seen: the fastest transit
    _warned_age: bool = False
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
        self.stats.data_age_bound_s = self.settings.data_age_bound_s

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
                        self.ack_sent_t = self.link.sent_at.get(seq, t)  # and the ack age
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
        """ARM, then wait for a report that says ARMED and acknowledges one of the ARMs (its
        last_rx_seq at or after the first); up to `arm_tries` ARM frames, each given
        `arm_timeout_s` (a report that acknowledges the latest ARM's seq or later but does not
        say ARMED: that ARM was lost, the next one goes at once). HEARTBEATs keep the
        watchdog fed meanwhile. The board starts from its safe stance, so the PC's target
        starts there too."""
        if self.dry_run:
            return
        s = self.settings
        self.arm_sent = True
        self._target = self.calibration.safe_angles_rad.copy()
        self._goal = self._target.copy()
        first: int | None = None
        for _ in range(s.arm_tries):
            seq = self.link.send(p.Arm(s.watchdog_ms))
            first = seq if first is None else first
            self.stats.arm_tries += 1
            deadline = self.link.now() + s.arm_timeout_s
            next_beat = self.link.now() + self._period
            while (now := self.link.now()) < deadline:
                self._service(check_state=False)
                r = self.report
                if (r is not None and r.state == p.BoardState.ARMED
                        and not p.seq_newer(first, r.last_rx_seq)):  # one of the ARMs came
                    self.armed = True
                    self._last_tick = self.link.now()
                    return
                if r is not None and not p.seq_newer(seq, r.last_rx_seq):
                    break  # the board heard this ARM's seq or later and is not armed: lost
                if now >= next_beat:  # armed already, perhaps: keep its watchdog fed
                    self.link.send(p.Heartbeat())
                    next_beat = now + self._period
                self.sleep(0.002)
        raise ArmFailed(f"the robot did not arm: no report said ARMED after {s.arm_tries} ARM "
                        f"tries ({s.arm_timeout_s:g} s each)")

    def move_to(self, angles_rad: np.ndarray, settle_s: float = 0.0) -> None:
        """Command a pose and wait until the rate-limited target reaches it, plus settle_s."""
        self.command(angles_rad)
        remaining = float(np.max(np.abs(self._goal - self._target))) / \
            self.calibration.max_speed_rad_s
        self.wait(remaining + self._period + settle_s)

    def safe_stop(self) -> bool | None:
        """DISARM to the safe stance, up to `disarm_tries` DISARM frames, each given
        `disarm_timeout_s`, until a report that acknowledges one of them (last_rx_seq at or
        after the first; nothing else is sent meanwhile) says SAFE_STANCE, or a report that
        arrived after the first DISARM says the watchdog put it there (True: the board leaves
        the safe stance only on an ARM), or not
        (False; the board's watchdog then moves it to the safe stance); never raises. None:
        no ARM was sent, nothing to stop. Ctrl-C and SIGTERM are ignored meanwhile, so a
        second one cannot cut the disarm short."""
        if not self.arm_sent:
            return None  # never armed in this session: a DISARM would move a relaxed robot
        s = self.settings
        restore: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                restore[sig] = signal.getsignal(sig)
                signal.signal(sig, signal.SIG_IGN)
        try:
            first: int | None = None
            sent_first = math.inf
            for _ in range(s.disarm_tries):
                try:
                    seq = self.link.send(p.Disarm(p.DisarmMode.SAFE_STANCE))
                except LinkError:
                    continue
                if first is None:
                    first, sent_first = seq, self.link.now()
                self.stats.disarm_tries += 1
                deadline = self.link.now() + s.disarm_timeout_s
                while self.link.now() < deadline:
                    try:
                        self._service(check_state=False, check_timeout=False)
                    except LinkError:
                        break
                    r = self.report
                    if (r is not None and r.state == p.BoardState.SAFE_STANCE
                            and (not p.seq_newer(first, r.last_rx_seq)  # a DISARM came
                                 or (r.flags & p.ReportFlag.WATCHDOG
                                     and self.report_t >= sent_first))):
                        self.armed = False
                        return True
                    if r is not None and not p.seq_newer(seq, r.last_rx_seq):
                        break  # it heard this DISARM's seq and is not in the safe stance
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
        self._note_data_age()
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

    def data_age(self) -> float:
        """How old the newest report's data is now: now minus its board time, on the PC's
        clock through the fastest transit seen (so a report that waited in a buffer counts
        as old as it is); inf before any report."""
        if not math.isfinite(self.report_board_s):
            return math.inf
        return self.link.now() - (self.report_board_s + self._clock_offset)

    def _note_data_age(self) -> None:
        age = self.data_age()
        self.stats.data_ages_s.append(age)
        bound = self.settings.data_age_bound_s
        if age > bound:
            self.stats.data_age_over_bound += 1
            if not self._warned_age and self.warn is not None:
                self._warned_age = True
                self.warn(f"sensor data {1000 * age:.0f} ms old at a recall (bound "
                          f"{1000 * bound:.0f} ms: 2 report periods + data_age_margin_ms); "
                          "going on, the summary counts such recalls; past link_timeout_s "
                          f"{self.settings.link_timeout_s:g} s the run stops as link lost")

    def _service(self, check_state: bool = True, check_timeout: bool = True) -> None:
        for t, frame in self.link.drain():
            if not isinstance(frame.msg, p.Report):
                continue  # a late HELLO_ACK of a repeated HELLO
            r = frame.msg
            if math.isfinite(self.report_t):
                self.stats.max_report_gap_s = max(self.stats.max_report_gap_s, t - self.report_t)
            self.report, self.report_t = r, t
            self.report_board_s = r.board_ms / 1000.0
            self._clock_offset = min(self._clock_offset, t - self.report_board_s)
            sent = self.link.sent_at.get(r.last_rx_seq)
            if sent is not None:
                self.stats.report_ages_s.append(t - sent)
                self.ack_sent_t = max(self.ack_sent_t, sent)
            if r.flags & p.ReportFlag.CLAMPED:
                self.stats.board_clamped_reports += 1
            if self.on_report is not None:
                self.on_report(t, frame, self.calibration.distance_m(r.distance_adc,
                                                                     self.window_m))
        now = self.link.now()
        timeout = self.settings.link_timeout_s
        if check_timeout:
            if now - self.report_t > timeout:
                raise LinkLost(f"link lost: no valid report for {now - self.report_t:.2f} s "
                               f"(link_timeout_s {timeout:g})")
            data_age = self.data_age()
            late = (f"link lost: the newest report is {data_age:.2f} s old by the board's "
                    f"clock (reports arrive late, behind a backlog; link_timeout_s {timeout:g})")
            if math.isfinite(self.ack_sent_t):
                ack_age = now - self.ack_sent_t
                self.stats.ack_age_max_s = max(self.stats.ack_age_max_s, ack_age)
                # while reports come; when they stop, the report age says so a moment later
                if ack_age > timeout and now - self.report_t <= self.settings.data_age_bound_s:
                    if data_age > self.settings.data_age_bound_s:
                        raise LinkLost(late)  # late reports carry late acknowledgements
                    raise LinkLost(
                        f"link lost: the robot's reports acknowledge no frame sent in the last "
                        f"{ack_age:.2f} s (their last_rx_seq stopped advancing; "
                        f"link_timeout_s {timeout:g})")
            if math.isfinite(data_age) and data_age > timeout:
                raise LinkLost(late)
        r = self.report
        if check_state and self.armed and r is not None and r.state != p.BoardState.ARMED:
            why = ("its watchdog fired: it got no valid frame for too long to reach the safe "
                   f"stance within {self.settings.watchdog_ms} ms"
                   if r.flags & p.ReportFlag.WATCHDOG
                   else f"it reports state {p.BoardState(r.state).name}")
            raise RobotDisarmed(f"the robot disarmed itself ({why})")
