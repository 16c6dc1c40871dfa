"""The robot's own firmware in the loop (issue 24): the ELF that would be flashed, on simavr's
ATmega2560 in lockstep with the MuJoCo body (`FirmwareBoard`, `hexgait_sim --lockstep`), as
the board `run-robot` walks through, in one process on one clock (`Lockstep`).

- a short walk through the ELF: a confirmed disarm, no collision or fall, every pulse on
  the pins as the Python model of the firmware makes it (slew, clamp, safe stance), every
  report's touch bits and distance value as the body put them on the pins, and the torso
  path of the same session against the Python board;
- the same walk through a firmware with one constant changed (the slew, a touch pin), built
  here from a copy: the checks catch it;
- link loss mid-walk: the ELF's watchdog puts the safe stance on the pins within 350 ms of
  the last valid frame, and the robot comes to rest without falling;
- `hexgait virtual-robot --board firmware` and `hexgait run-robot` as two processes over a
  pty, the run folder with the board's logs; one-line errors for bad board options.

The numbers are printed (pytest -s); docs/hardware.md section 8 has the full basic motion."""

from __future__ import annotations

import bisect
import csv
import json
import os
import select
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import HardwareSettings, load_calibration
from hexgait.hardware.firmware_header import servo_slot_offsets_us
from hexgait.hardware.link import RobotDisarmed
from hexgait.hardware.session import run_robot
from hexgait.hardware.virtual.board import EMULATED_PULSE_ORIGIN_US, VirtualBoard
from hexgait.hardware.virtual.faults import LinkFaults
from hexgait.hardware.virtual.firmware import FirmwareBoard
from hexgait.hardware.virtual.robot import Lockstep, VirtualRobot, sim_virtual_robot
from hexgait.runs import COMPLETED, read_manifest
from hexgait.study.measures.deviation import path_distance, time_aligned

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "harness"))
import emulator as em  # noqa: E402

MS = em.F_CPU // 1000
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]
STEPS = 10  # recalls: with standing up, about 3.7 s of robot time
TOL_US = 10.0
SLOT_TOL_US = 20.0  # a rise against its slot (other interrupts, setup time: ~3 us seen)


@pytest.fixture(scope="module")
def cal():
    return load_calibration()


def short_config(steps: int = STEPS):
    cfg = load_config()
    return cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"recall_steps": steps})})


@dataclass
class Walk:
    robot: VirtualRobot
    run_dir: Path
    error: BaseException | None = None

    @property
    def path(self) -> np.ndarray:
        """The torso path, t = 0 at the first ARM."""
        path = self.robot.body.robot.path.copy()
        path[:, 0] -= self.robot.first_arm_s
        return path[path[:, 0] >= 0]

    @property
    def summary(self) -> dict:
        return read_manifest(self.run_dir)["summary"]


def walk(cal, out: Path, board=None, faults: LinkFaults | None = None, steps: int = STEPS,
         linger_s: float = 0.0) -> Walk:
    """run-robot in lockstep with a virtual robot (board None: the Python board), then
    `linger_s` more of the robot alone."""
    cfg = short_config(steps)
    robot = sim_virtual_robot(cfg, cal, faults, board=board)
    ls = Lockstep(robot)
    error = None
    try:
        try:
            run_robot(cfg, HardwareSettings(), cal, "lockstep", out_dir=out,
                      transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep, echo=lambda _: None)
        except RobotDisarmed as exc:
            error = exc
        if linger_s:
            robot.advance_to(robot.time + linger_s)
    finally:
        robot.close()
    (run_dir,) = out.glob("run-robot-*")
    return Walk(robot, run_dir, error)


def firmware_board(build: Path, cal, log: Path, elf: Path | None = None) -> FirmwareBoard:
    return FirmwareBoard.start(cal, elf or build / "avr" / "hexgait_bridge.elf",
                               build / "hexgait_sim", log)


# -- what the firmware must have done -------------------------------------------------------------


def _inputs(log: Path) -> dict[str, tuple[list[int], list[int]]]:
    """The input changes the emulator logged: kind -> (cycles, values)."""
    out: dict[str, tuple[list[int], list[int]]] = {}
    with (log / "events.csv").open() as handle:
        for row in csv.DictReader(handle):
            cycles, values = out.setdefault(row["kind"], ([], []))
            cycles.append(int(row["cycle"]))
            values.append(int(row["value"]))
    return out


def _values_in(change: tuple[list[int], list[int]], start: int, end: int) -> set[int]:
    """The values an input had at some time in [start, end] (cycles)."""
    cycles, values = change
    first = max(bisect.bisect_right(cycles, start) - 1, 0)
    last = bisect.bisect_right(cycles, end)
    return set(values[first:last])


def adc_of_mv(mv: int) -> int:
    """What simavr's ADC converts a pin voltage to (10 bits of AVCC = 5000 mV, floored)."""
    return mv * 1023 // 5000


def firmware_problems(log: Path, cal, since_ms: float = 40.0) -> list[str]:
    """What the firmware did against what it must do, from the emulator's logs: the pulses
    against the Python model of the firmware replaying the received frames (slew, clamp,
    safe stance: within 10 us, from `since_ms` on: simavr starts Timer1's first compare
    only after the timer's first wrap, 32.8 ms after power-up); each report's touch bits
    and distance value against what the body put on the pins (debounce 3 ms; median of
    5 samples 2 ms apart); every pulse's rise against its channel's slot in the Python
    board's model of the pulse frame."""
    problems = []
    rx = em.read_rx(log)
    changes = em.replay_targets(rx, cal)
    check = em.check_pulses(em.read_pulses(log), changes, [int(v) for v in cal.safe_pulses_us],
                            cal.slew_us_per_period, since=int(since_ms * MS))
    bad = sum(1 for e in check.errors_us if e > TOL_US)
    if bad or check.checked < 12 * 50:
        problems.append(f"pulses: {bad} of {check.checked} off the model of the firmware "
                        f"(slew {cal.slew_us_per_period} us a period, the clamp, the safe "
                        f"stance) by more than {TOL_US:g} us; worst (channel, rise, width, "
                        f"expected): {check.worst}")
    period = cal.servo_file.period_us * MS // 1000
    slot_at = [(EMULATED_PULSE_ORIGIN_US + off) * MS / 1000
               for off in servo_slot_offsets_us(cal.servo_file.period_us)]
    off_slot = [(q.ch, q.rise) for train in em.read_pulses(log).values() for q in train
                if abs((q.rise - slot_at[q.ch] + period / 2) % period - period / 2)
                > SLOT_TOL_US * MS / 1000]
    if off_slot:
        problems.append(f"slots: {len(off_slot)} pulses rise more than {SLOT_TOL_US:g} us off "
                        f"the Python board's slot of their channel; first (channel, rise): "
                        f"{off_slot[:3]}")
    inputs = _inputs(log)
    touch_wrong, adc_wrong, reports = [], [], 0
    for cycle, frame in em.read_tx(log):
        if not isinstance(frame.msg, p.Report):
            continue
        reports += 1
        # made when its first byte went out (board_ms is millis(), which runs up to ~2 ms
        # behind the cycle count: Timer0 starts after power-up and ticks every 1.024 ms);
        # simavr sends a byte as an 11-bit word
        made = cycle - (p.wire_size(p.MsgType.REPORT) - 1) * 11 * em.F_CPU // 57600
        # the touch pins up to 5 ms before (the debounce: 3 equal samples, 1 ms apart)
        if frame.msg.touch not in _values_in(inputs["touch"], made - 5 * MS, made):
            touch_wrong.append((frame.msg.board_ms, frame.msg.touch))
        adcs = {adc_of_mv(mv) for mv in _values_in(inputs["mv"], made - 12 * MS, made)}
        if "mv" in inputs and frame.msg.distance_adc not in adcs:
            adc_wrong.append((frame.msg.board_ms, frame.msg.distance_adc, sorted(adcs)))
    if touch_wrong:
        problems.append(f"touch: {len(touch_wrong)} of {reports} reports do not show the "
                        f"switches the body put on the pins; first (board ms, bits): "
                        f"{touch_wrong[:3]}")
    if adc_wrong:
        problems.append(f"distance: {len(adc_wrong)} of {reports} reports do not show the "
                        f"voltage on the ADC pin; first (board ms, adc, expected): "
                        f"{adc_wrong[:3]}")
    return problems


# -- a walk through the ELF -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def python_walk(cal, tmp_path_factory):
    """The same session against the Python board (with the emulator's UART timing)."""
    return walk(cal, tmp_path_factory.mktemp("python-board"), VirtualBoard.beside_emulator(cal))


def test_run_robot_walks_through_the_elf(build, cal, python_walk, tmp_path):
    log = tmp_path / "board"
    fw = walk(cal, tmp_path, firmware_board(build, cal, log))
    summary = fw.summary
    assert read_manifest(fw.run_dir)["status"] == COMPLETED
    assert summary["recall_steps"] == STEPS and summary["disarmed_confirmed"] is True
    assert summary["decoder"]["bad"] == 0 and summary["board_rx_errors"] == 0
    body = fw.robot.body.robot
    assert not body.collided and not body.fell
    assert firmware_problems(log, cal) == []

    stats = fw.robot.stats()
    assert stats["board"] == "firmware" and stats["sessions_ended"] == 1
    assert stats["board_decoder"]["frames"] == summary["link"]["tx_frames"]
    timing = stats["firmware"]
    assert timing["cycles_per_step"] == 160_000  # 10 ms of the body, 16 MHz
    assert [e[1] for e in fw.robot.board.events][:2] == ["hello", "arm"]
    # armed at the ARM frame's arrival (its last byte, at the link's byte rate)
    assert 0 <= fw.robot.first_arm_s - python_walk.robot.first_arm_s < 0.004

    aligned = time_aligned(python_walk.path, fw.path)
    shape = path_distance(python_walk.path, fw.path)
    print(f"\nthrough the ELF, {STEPS} recalls: against the Python board time-aligned mean "
          f"{aligned.mean_m * 100:.1f} cm (max {aligned.max_m * 100:.1f}), path shape mean "
          f"{shape.mean_m * 100:.1f} cm; emulator {timing['emulator_real_time_factor']}x "
          "real time")
    # the Python board as the firmware meets the world (VirtualBoard.beside_emulator): the
    # straight walk within a few millimetres (measured 0.1 cm mean, 0.3 max)
    assert aligned.mean_m < 0.01 and aligned.max_m < 0.02


# -- a firmware constant changed: the same walk catches it ----------------------------------------

HEADER = "hexgait_bridge/hexgait_config.h"
PLANTS = {
    "slew": ("#define HEXGAIT_SLEW_US_PER_PERIOD 76", "#define HEXGAIT_SLEW_US_PER_PERIOD 38",
             "pulses:"),
    "frame_start": ("#define HEXGAIT_SERVO_FRAME_START_US 100",
                    "#define HEXGAIT_SERVO_FRAME_START_US 300", "slots:"),
    "touch_pin": ("HEXGAIT_TOUCH_PIN[6] = {34, 35,", "HEXGAIT_TOUCH_PIN[6] = {35, 34,",
                  "touch:"),
}


def planted_elf(tmp: Path, old: str, new: str) -> Path:
    """The firmware built from a copy of firmware/ with `old` replaced by `new` in its
    header (the harness stays the shipped one: the wiring of the calibration)."""
    copy = tmp / "firmware"
    shutil.copytree(ROOT / "firmware", copy, ignore=shutil.ignore_patterns("build", "build-*"))
    header = copy / HEADER
    text = header.read_text()
    assert text.count(old) == 1, f"{old!r} is not in {HEADER} once"
    header.write_text(text.replace(old, new))
    out = tmp / "build"
    done = subprocess.run(["make", "-C", str(copy), f"BUILD={out}", "firmware"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return out / "avr" / "hexgait_bridge.elf"


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_a_changed_firmware_constant_is_caught(build, cal, tmp_path, plant):
    old, new, caught_by = PLANTS[plant]
    elf = planted_elf(tmp_path, old, new)
    log = tmp_path / "board"
    fw = walk(cal, tmp_path, firmware_board(build, cal, log, elf), steps=4)
    assert fw.summary["recall_steps"] == 4  # it still walks: only the checks can tell
    problems = firmware_problems(log, cal)
    print(f"\nplanted {plant} ({new!r}): " + " | ".join(problems))
    assert any(problem.startswith(caught_by) for problem in problems), problems


# -- link loss mid-walk ---------------------------------------------------------------------------


def test_link_loss_watchdog_brings_the_safe_stance(build, cal, tmp_path):
    """The robot goes deaf 2.5 s after arming (walking since ~0.7 s): the PC's frames stop
    reaching it; the ELF's watchdog (run-robot's ARM: 230 ms; it trips early by its lead and
    the slew from the pose) puts the safe stance on every pin within 230 ms and the servos
    settle in the rest of the 350 ms (issue 24, target 2); the PC sees that in the reports and
    stops; the robot then stands."""
    log = tmp_path / "board"
    fw = walk(cal, tmp_path, firmware_board(build, cal, log),
              LinkFaults(deaf_after_s=2.5), steps=20, linger_s=1.5)
    assert isinstance(fw.error, RobotDisarmed) and "watchdog fired" in str(fw.error)
    summary = fw.summary
    assert summary["disarmed_confirmed"] is True  # the report said SAFE_STANCE + WATCHDOG
    assert next(e for e in fw.robot.board.events if e[1] == "disarmed")[2] == "watchdog"

    rx = em.read_rx(log)
    last = max(r.cycle for r in rx.frames if r.frame is not None)
    safe = [int(v) for v in cal.safe_pulses_us]
    pulses = em.read_pulses(log)
    on_pins = []  # per channel: the end of the first pulse from which on it stays safe
    for ch, train in pulses.items():
        k = len(train)
        while k > 0 and abs(train[k - 1].width_us - safe[ch]) <= TOL_US:
            k -= 1
        assert k < len(train), f"channel {ch} never reached the safe stance"
        on_pins.append(max(train[k].end, last))  # a lift already at 0: there all along
    pins_ms = (max(on_pins) - last) / MS

    body = fw.robot.body.robot
    motion = body.motion
    t = motion["t"]
    joints = motion["qpos"][:, body.world.joint_qpos]
    off_deg = np.degrees(np.abs(joints - cal.safe_angles_rad)).max(axis=1)
    after = t > last / em.F_CPU
    late = np.flatnonzero(after & (off_deg > 2.0))
    joints_ms = (t[late[-1] + 1] - last / em.F_CPU) * 1000 if late.size else 0.0
    tail = body.path[body.path[:, 0] > body.path[-1, 0] - 1.0]
    speed = float(np.linalg.norm(np.diff(tail[:, 1:3], axis=0), axis=1).sum()
                  / (tail[-1, 0] - tail[0, 0]))
    print(f"\nlink loss: last valid frame -> safe stance on every pin {pins_ms:.0f} ms, the "
          f"joints within 2 deg of it {joints_ms:.0f} ms; torso speed in the last second "
          f"{speed * 1000:.2f} mm/s; fell: {body.fell}")
    watchdog_ms = HardwareSettings().watchdog_ms
    assert pins_ms <= watchdog_ms
    # then the simulated servos' position loop: within 2 deg in settle_ms (servos.yaml)
    assert joints_ms <= watchdog_ms + cal.servo_file.settle_ms <= 350
    assert not body.fell and not body.collided
    assert speed < 0.002 and off_deg[-1] < 2.0


# -- a PC faster than the line --------------------------------------------------------------------


def test_a_flood_from_the_pc_is_delayed_never_dropped(build, cal, tmp_path):
    """10 kB at once (HEARTBEATs, then 2.5 kB of noise without a delimiter): the bytes wait
    their turn at the line's byte rate (as in a pty), every one reaches the firmware, and it
    counts what the reference decoder counts."""
    from hexgait.hardware.virtual.bodies import KinematicBody

    board = firmware_board(build, cal, tmp_path / "board")
    robot = VirtualRobot(board, KinematicBody(cal, dt=0.01))
    try:
        robot.receive(b"\x00" + p.encode_frame(p.Hello(), 0))
        robot.advance_to(0.1)
        beats = b"".join(p.encode_frame(p.Heartbeat(), seq) for seq in range(1, 1200))
        robot.receive(beats + bytes(range(1, 251)) * 10 + b"\x00")
        robot.advance_to(0.2)
        assert board._pending or board._queued  # not all of it fits the line at once
        while board._pending or board._queued:
            robot.advance_to(robot.time + 0.25)
        robot.advance_to(robot.time + 0.1)
    finally:
        robot.close()
    seconds = (len(beats) + 2501) * 10 / 57600
    assert robot.time > 0.1 + seconds  # the byte rate held it back
    assert board.decoder.stats.frames == 1200 and board.decoder.stats.bad == 1  # oversize
    assert board.report.last_rx_seq == 1199 and board.rx_errors == 1


# -- the command line -----------------------------------------------------------------------------


def test_virtual_robot_serves_the_elf_to_run_robot(build, tmp_path):
    """Two processes over a real pty, in real time; the run folder keeps the board's logs."""
    link = tmp_path / "robot"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    robot = subprocess.Popen(
        [*HEXGAIT, "virtual-robot", "--board", "firmware", "--elf",
         str(build / "avr" / "hexgait_bridge.elf"), "--harness", str(build / "hexgait_sim"),
         "--link", str(link), "--sessions", "1", "--out", str(tmp_path / "vr")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    # a busy host may stall the emulated board for a moment: the PC's timeouts get room
    hardware = tmp_path / "hardware.yaml"
    hardware.write_text("link_timeout_s: 2.0\nhandshake_timeout_s: 1.0\narm_timeout_s: 1.0\n")
    try:
        ready, _, _ = select.select([robot.stdout], [], [], 60)
        assert ready, "the virtual robot printed nothing"
        first = robot.stdout.readline()
        assert first.startswith("virtual robot: serving on /dev/pts/"), first
        assert "(board: the firmware ELF, emulated)" in first
        pc = subprocess.run([*HEXGAIT, "run-robot", "--port", str(link), "--steps", "4",
                             "--hardware", str(hardware), "--out", str(tmp_path / "rr")],
                            capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
        assert pc.returncode == 0, pc.stdout + pc.stderr
        assert "disarmed to the safe stance: confirmed" in pc.stdout
        out, err = robot.communicate(timeout=60)
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.communicate()
    assert robot.returncode == 0, err
    assert "stopped: 1 session(s) ended" in out and "real-time factor: " in out
    assert "160000 cycles per body step (10 ms)" in out
    (run_dir,) = (tmp_path / "vr").iterdir()
    manifest = read_manifest(run_dir)
    assert manifest["status"] == COMPLETED and manifest["board"] == "firmware"
    assert len(manifest["firmware"]["elf_sha256"]) == 64
    summary = manifest["summary"]
    assert summary["board"] == "firmware" and summary["board_decoder"]["bad"] == 0
    assert summary["firmware"]["cycles_per_step"] == 160_000
    assert manifest["serve"]["real_time_factor"] > 0
    for name in ("pulses.csv", "rx.csv", "tx.csv", "events.csv"):
        assert f"board/{name}" in manifest["files"], name  # sealed with the run
    assert len(em.read_pulses(run_dir / "board")) == 12
    json.dumps(summary)


@pytest.mark.parametrize(("args", "message"), [
    (["--board", "nope"], "error: --board nope: one of python, firmware"),
    (["--elf", "x.elf"], "error: --elf: only with --board firmware"),
    (["--board", "firmware", "--elf", "missing.elf"], "error: --elf missing.elf: no such file"),
    (["--board", "firmware", "--elf", sys.executable], "an ELF for another machine"),
])
def test_bad_board_options_are_one_line_errors(tmp_path, args, message):
    done = subprocess.run([*HEXGAIT, "virtual-robot", *args, "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=60)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert not list(tmp_path.glob("virtual-robot-*"))  # refused before anything was made
