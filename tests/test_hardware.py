"""The PC side of the real robot: calibration files and their errors, the firmware header,
the link budget, and `HardwareRobot` / `run_robot` against the virtual board on one
simulated clock (fast, deterministic): clamping, rate limit, link loss, watchdog, Ctrl-C,
dry run, handshake errors; and the one-line errors of `run-robot` on real ports."""

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from hexgait.gait.sensors import psd_distance_from_adc
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import (
    HardwareSettings,
    check_link_budget,
    link_budget,
    load_calibration,
    load_hardware_settings,
)
from hexgait.hardware.firmware_header import firmware_header
from hexgait.hardware.link import (
    HandshakeTimeout,
    Link,
    LinkError,
    LinkLost,
    RobotDisarmed,
    RobotMismatch,
    VersionMismatch,
    pipe_pair,
)
from hexgait.hardware.robot import HardwareRobot
from hexgait.hardware.session import run_robot
from hexgait.hardware.virtual.board import VirtualBoard
from hexgait.hardware.virtual.bodies import KinematicBody
from hexgait.hardware.virtual.faults import LinkFaults
from hexgait.hardware.virtual.robot import Lockstep, VirtualRobot
from hexgait.hardware.virtual.server import PtyTransport, serve
from hexgait.names import JOINTS
from hexgait.reading import ConfigError
from hexgait.runs import FAILED, INCOMPLETE, read_manifest

REPO = Path(__file__).resolve().parents[1]
CALIBRATION = REPO / "configs" / "calibration"
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]


@pytest.fixture(scope="module")
def cal():
    return load_calibration(CALIBRATION)


def kinematic(cal, faults=None, **board):
    robot = VirtualRobot(VirtualBoard(cal, **board), KinematicBody(cal), faults or LinkFaults())
    return robot, Lockstep(robot)


def hardware(cal, lockstep, settings=None, **options):
    link = Link(lockstep.pc_end, lockstep.clock)
    return HardwareRobot(link, cal, settings or HardwareSettings(), sleep=lockstep.sleep,
                         **options)


def board_events(robot, what):
    return [ms / 1000 for ms, kind, _ in robot.board.events if kind == what]


# -- calibration --------------------------------------------------------------------------------


def test_joint_limits_are_the_models(cal):
    import mujoco

    from hexgait.sim.model import model_file

    model = mujoco.MjModel.from_xml_path(str(model_file()))
    ranges = np.array([model.joint(j).range for j in JOINTS])
    lo, hi = cal.joint_limits_rad
    np.testing.assert_allclose(lo, ranges[:, 0], atol=1e-9)
    np.testing.assert_allclose(hi, ranges[:, 1], atol=1e-9)


def test_pulses_and_angles(cal):
    lo, hi = cal.joint_limits_rad
    angles = np.linspace(lo, hi, 7)
    for a in angles:
        back = cal.angles_rad(cal.pulses_us(a))
        assert np.max(np.abs(np.degrees(back - a))) <= 0.5 / 8.89 + 1e-9  # half a microsecond
    # 45 deg: left side 1500 + 8.89 * 45 = 1900, the mirrored right side 1100
    pulses = cal.pulses_us(np.radians([45.0] * 12))
    assert list(pulses[:6]) == [1900] * 6 and list(pulses[6:]) == [1100] * 6
    # the pulse limits hold even for angles far outside the joint limits
    assert list(cal.pulses_us(np.radians([500.0] * 12))) == [1950] * 6 + [1050] * 6
    assert list(cal.safe_pulses_us) == [1500] * 12


def test_distance_table_matches_the_simulations_conversion(cal):
    for adc in range(0, 1024):
        expected = psd_distance_from_adc(adc)
        got = cal.distance_m(adc)
        if math.isinf(expected):
            assert math.isinf(got), adc
        else:
            assert got == pytest.approx(expected, rel=0.01), adc
    assert cal.distance_m(187) == pytest.approx(0.30, abs=0.001)
    assert cal.distance_m(1023) == 0.10 and math.isinf(cal.distance_m(0))


def _calibration_copy(tmp_path, file, replace, by):
    folder = tmp_path / "cal"
    shutil.copytree(CALIBRATION, folder)
    path = folder / file
    text = path.read_text()
    assert replace in text
    path.write_text(text.replace(replace, by, 1))
    return folder


@pytest.mark.parametrize(("file", "replace", "by", "message"), [
    ("servos.yaml", "min_us: 1050", "min_us: 100",
     "servos.yaml: servos.L1_swing.min_us: Input should be greater than or equal to 500 "
     "(got 100)"),
    ("servos.yaml", "max_us: 1950", "max_us: 1000",
     "servos.yaml: servos.L1_swing.min_us: must be below max_us = 1000, got 1050"),
    ("servos.yaml", "neutral_us: 1500", "neutral_us: 1500, speed: 3",
     "servos.yaml: servos.L1_swing.speed: unknown key; allowed keys here: pin, neutral_us, "
     "direction"),
    ("servos.yaml", "  L1_swing:", "  L7_swing:",
     "servos.yaml: servos: missing joints ['L1_swing']"),
    ("servos.yaml", "min_deg: -45", "min_deg: -60",
     "servos.yaml: servos.L1_swing.min_deg: -60 deg maps to 967 us, outside the pulse limits"),
    ("servos.yaml", "direction:  1", "direction:  2",
     "servos.yaml: servos.L1_swing.direction: Input should be 1 or -1"),
    ("board.yaml", "L2: 35", "L2: 22",
     "board.yaml: touch_pins.L2: pin 22 is already used by L1_swing"),
    ("board.yaml", "L1: 34", "L1: 19",
     "board.yaml: touch_pins.L1: pin 19 is already used by Serial1"),
    ("distance.yaml", "[ 105,  59.84]", "[ 105,  90.0]",
     "distance.yaml: table[4]: distances must fall as the adc rises, got 90 cm after 65 cm"),
    ("distance.yaml", "vref_v: 5.0", "vref_v: [5.0",
     "distance.yaml: not valid YAML"),
])
def test_calibration_errors_name_file_and_key(tmp_path, file, replace, by, message):
    folder = _calibration_copy(tmp_path, file, replace, by)
    with pytest.raises(ConfigError) as info:
        load_calibration(folder)
    assert any(message in line for line in info.value.problems), info.value.problems
    assert all(line.startswith(str(folder)) for line in info.value.problems)


def test_calibration_folder_missing(tmp_path):
    with pytest.raises(ConfigError, match="calibration folder not found"):
        load_calibration(tmp_path / "nowhere")


def test_hardware_settings(tmp_path):
    assert load_hardware_settings(REPO / "configs" / "calibration" / "hardware.yaml") == \
        HardwareSettings()
    bad = tmp_path / "hw.yaml"
    bad.write_text("baud: 10\nlink_timeout: 3\n")
    with pytest.raises(ConfigError) as info:
        load_hardware_settings(bad)
    assert f"{bad}: baud: Input should be greater than or equal to 1200 (got 10)" in \
        info.value.problems
    assert any(line.startswith(f"{bad}: link_timeout: unknown key; allowed keys here: port, "
                               "baud") for line in info.value.problems)


# -- the header and the budget ------------------------------------------------------------------


def test_firmware_header_values(cal):
    text = firmware_header(cal)
    assert f"#define HEXGAIT_CALIBRATION_CRC 0x{cal.crc:04X}" in text
    assert "#define HEXGAIT_PROTOCOL_VERSION 1" in text
    assert "HEXGAIT_SERVO_PIN[12] = {22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33};" in text
    assert "HEXGAIT_SAFE_US[12] = {" + ", ".join(["1500"] * 12) + "};" in text
    for i, joint in enumerate(JOINTS):
        assert f"#define HEXGAIT_CH_{joint.upper()} {i}\n" in text
    assert "#define HEXGAIT_PAYLOAD_POSE 24" in text and "#define HEXGAIT_MSG_REPORT 0x82" in text


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")
def test_firmware_header_compiles_and_its_crc_checks(cal, tmp_path):
    # the firmware can recompute the CRC it reports from the header's own arrays
    (tmp_path / "hexgait_config.h").write_text(firmware_header(cal))
    (tmp_path / "check.c").write_text(r"""
#include <stdio.h>
#include "hexgait_config.h"
static uint16_t crc_xmodem_update(uint16_t crc, uint8_t data) {
    crc ^= (uint16_t)data << 8;
    for (int i = 0; i < 8; i++) crc = crc & 0x8000 ? (crc << 1) ^ 0x1021 : crc << 1;
    return crc;
}
int main(void) {
    uint16_t crc = 0;
    for (int i = 0; i < HEXGAIT_SERVO_COUNT; i++) {
        uint16_t v[3] = {HEXGAIT_SERVO_MIN_US[i], HEXGAIT_SERVO_MAX_US[i], HEXGAIT_SAFE_US[i]};
        crc = crc_xmodem_update(crc, HEXGAIT_SERVO_PIN[i]);
        for (int k = 0; k < 3; k++) {
            crc = crc_xmodem_update(crc, v[k] & 0xFF);
            crc = crc_xmodem_update(crc, v[k] >> 8);
        }
    }
    printf("%d %d\n", crc == HEXGAIT_CALIBRATION_CRC, HEXGAIT_PAYLOAD_REPORT);
    return 0;
}
""")
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-const-variable",
                    "-o", str(tmp_path / "check"), str(tmp_path / "check.c")], check=True)
    out = subprocess.run([str(tmp_path / "check")], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "13"]


def test_link_budget_numbers():
    slow = link_budget(57600, 50, 20)
    assert slow.pose_frame_ms == pytest.approx(5.38, abs=0.01)
    assert slow.report_frame_ms == pytest.approx(3.47, abs=0.01)
    assert slow.to_board_load == pytest.approx(0.269, abs=0.001)
    assert slow.to_pc_load == pytest.approx(0.174, abs=0.001)
    fast = link_budget(115200, 50, 20)
    assert fast.to_board_load == pytest.approx(slow.to_board_load / 2)
    with pytest.raises(LinkError, match="at 9600 baud the frames need 161% of the link"):
        check_link_budget(HardwareSettings(baud=9600))
    check_link_budget(HardwareSettings(baud=9600, pose_rate_hz=10, report_period_ms=100))


# -- the hardware robot against the virtual board -----------------------------------------------


def test_handshake_arm_sense(cal):
    robot, ls = kinematic(cal)
    hw = hardware(cal, ls)
    ack = hw.handshake()
    assert (ack.protocol_version, ack.servo_count, ack.calibration_crc) == (1, 12, cal.crc)
    hw.arm()
    assert robot.board.state == p.BoardState.ARMED
    hw.move_to(np.radians([10, 30] * 6))
    state = hw.sense()
    np.testing.assert_allclose(np.degrees(state.angles), [10, 30] * 6)  # last commanded
    assert not state.touch.any()  # every lift at 30 deg: no foot below 12.5 deg
    assert state.distance_m == pytest.approx(cal.distance_m(100))
    hw.move_to(np.radians([0, 0] * 6))
    assert hw.sense().touch.all()
    assert hw.safe_stop() is True
    assert robot.board.state == p.BoardState.SAFE_STANCE


def test_commands_beyond_the_joint_limits_are_clamped(cal):
    robot, ls = kinematic(cal)
    hw = hardware(cal, ls)
    hw.handshake()
    hw.arm()
    hw.move_to(np.radians([90.0, -90.0] * 6))
    assert hw.stats.clamped_joint_commands == 12
    lo, hi = cal.joint_limits_rad
    expected = cal.pulses_us(np.where(np.arange(12) % 2 == 0, hi, lo))
    assert list(robot.board.targets_us) == list(expected)  # swing at +45, lift at -30
    assert list(expected[:2]) == [1900, 1233]
    np.testing.assert_allclose(hw.sense().angles, np.where(np.arange(12) % 2 == 0, hi, lo))
    assert robot.board.flags & p.ReportFlag.CLAMPED == 0  # nothing reached the board's limits
    # nan holds a joint
    hw.move_to(np.full(12, np.nan))
    assert list(robot.board.targets_us) == list(expected)


def test_joint_speed_is_limited(cal):
    _, ls = kinematic(cal)
    log = []
    hw = hardware(cal, ls)
    hw.link.send = _recording(hw.link.send, log)
    hw.handshake()
    hw.arm()
    t0 = hw.time
    hw.command(np.radians([40.0, 0.0] * 6))
    hw.wait(0.3)
    poses = [m.pulses_us for m in log if isinstance(m, p.Pose)]
    steps = np.abs(np.diff(np.array(poses), axis=0)).max()
    per_period = 428.0 * (1 / 50) * 8.89
    assert steps <= math.ceil(2 * per_period) + 1  # never more than two periods' worth
    reached = next(i for i, q in enumerate(poses) if q[0] == 1856)  # 1500 + 8.89 * 40
    assert reached >= 40 / 428 * 50 - 1  # 40 deg at 428 deg/s: about 5 pose periods
    assert hw.time - t0 >= 0.3


def _recording(send, log):
    def wrapped(msg):
        log.append(msg)
        return send(msg)
    return wrapped


def test_the_board_clamps_on_its_own(cal):
    board = VirtualBoard(cal)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(300), 1), 0)
    board.receive((REPO / "tests" / "golden" / "pose_out_of_limits.bin").read_bytes(), 10)
    assert list(board.targets_us[:4]) == [1050, 1950, 1050, 1950]
    reports = p.FrameDecoder().feed(board.tick(30, lambda: (0, 0)))
    assert reports[-1].msg.flags & p.ReportFlag.CLAMPED


def _short_config(tmp_path, steps=6):
    from hexgait.config import load_config

    path = tmp_path / "short.yaml"
    path.write_text(f"simulation: {{recall_steps: {steps}}}\n")
    return load_config(path)


def test_link_loss_disarms_within_the_timeout(cal, tmp_path):
    settings = HardwareSettings(link_timeout_s=0.5)
    robot, ls = kinematic(cal, LinkFaults(silence_after_s=2.0))
    with pytest.raises(LinkLost, match=r"link lost: no valid report for 0\.5"):
        run_robot(_short_config(tmp_path, 30), settings, cal, "lockstep", out_dir=tmp_path,
                  transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep, echo=lambda _: None)
    (run_dir,) = tmp_path.glob("run-robot-*")
    manifest = read_manifest(run_dir)
    assert manifest["status"] == FAILED
    assert manifest["summary"]["ended_by"] == "LinkLost"
    assert manifest["summary"]["disarmed_confirmed"] is False
    silenced = robot.first_arm_s + 2.0
    disarms = board_events(robot, "disarm")
    assert len(disarms) == settings.disarm_tries  # unconfirmed (no reports): repeated
    disarm = disarms[0]
    # reports stop at `silenced`; the PC sends DISARM once link_timeout_s has passed
    assert 0.5 - 0.03 <= disarm - silenced <= 0.5 + 2 / settings.pose_rate_hz
    assert robot.board.state == p.BoardState.SAFE_STANCE
    assert board_events(robot, "disarmed") == [disarm]  # not the watchdog: the PC's DISARM


def test_board_watchdog_fires_and_the_pc_stops(cal, tmp_path):
    robot, ls = kinematic(cal, LinkFaults(deaf_after_s=1.0))
    with pytest.raises(RobotDisarmed, match=r"watchdog fired: .* safe stance within 230 ms"):
        run_robot(_short_config(tmp_path, 30), HardwareSettings(), cal, "lockstep",
                  out_dir=tmp_path, transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep,
                  echo=lambda _: None)
    (fired,) = [ms / 1000 for ms, kind, why in robot.board.events
                if kind == "disarmed" and why == "watchdog"]
    deaf = robot.first_arm_s + 1.0
    last_heard = robot.board.last_valid_rx_ms / 1000
    assert last_heard <= deaf + 1e-9
    # the deadline is for the body: it trips early by the reach (lead, slew, settling)
    ((trip, why),) = [(ms / 1000, why) for ms, kind, why in robot.board.events
                      if kind == "watchdog"]
    reach = int(why.removeprefix("reach_ms=")) / 1000
    assert trip == fired and 0.03 < reach < 0.23
    assert 0.23 - reach < fired - last_heard <= 0.23 - reach + 0.004  # to the body's 2 ms step
    assert robot.board.state == p.BoardState.SAFE_STANCE
    assert robot.board.flags & p.ReportFlag.WATCHDOG


def test_ctrl_c_disarms_and_keeps_the_steps(cal, tmp_path, monkeypatch):
    import hexgait.gait.controller as controller

    real, calls = controller.control_step, {"n": 0}

    def interrupt_at_four(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(controller, "control_step", interrupt_at_four)
    robot, ls = kinematic(cal)
    with pytest.raises(KeyboardInterrupt):
        run_robot(_short_config(tmp_path, 10), HardwareSettings(), cal, "lockstep",
                  out_dir=tmp_path, transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep,
                  echo=lambda _: None)
    (run_dir,) = tmp_path.glob("run-robot-*")
    manifest = read_manifest(run_dir)
    assert manifest["status"] == INCOMPLETE
    assert manifest["summary"]["disarmed_confirmed"] is True
    assert len(list(csv.DictReader((run_dir / "trajectory.csv").open()))) == 3
    assert robot.board.state == p.BoardState.SAFE_STANCE
    assert len(board_events(robot, "disarm")) == 1


def test_run_folder_logs_every_frame_and_report(cal, tmp_path):
    robot, ls = kinematic(cal)
    out = run_robot(_short_config(tmp_path, 6), HardwareSettings(), cal, "lockstep",
                    out_dir=tmp_path, transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep,
                    echo=lambda _: None)
    frames = list(csv.DictReader((out / "frames.csv").open()))
    tx = [f for f in frames if f["dir"] == "tx"]
    rx = [f for f in frames if f["dir"] == "rx"]
    assert len(tx) == robot.board.decoder.stats.frames  # everything sent arrived, and is logged
    assert len(rx) == robot.board.frames_sent - _unread_reports(robot, ls)
    assert [f["type"] for f in tx[:2]] == ["HELLO", "ARM"] and tx[-1]["type"] == "DISARM"
    for row in frames:  # the hex column decodes to what the fields column says
        (frame,) = p.FrameDecoder().feed(bytes.fromhex(row["hex"]))
        assert frame.msg.describe() == row["fields"]
    sensors = list(csv.DictReader((out / "sensors.csv").open()))
    assert len(sensors) == sum(f["type"] == "REPORT" for f in rx)
    assert {s["distance_adc"] for s in sensors} == {"100"}
    steps = list(csv.DictReader((out / "trajectory.csv").open()))
    assert [s["pattern"] for s in steps] == ["F1", "F2", "F3", "F4", "F1", "F2"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["calibration"]["crc"] == f"0x{cal.crc:04X}"
    assert manifest["summary"]["decoder"]["bad"] == 0


def _unread_reports(robot, ls):
    """Reports the board sent after the PC stopped reading."""
    return len(p.FrameDecoder().feed(ls.pc_end.read_available()))


def test_dry_run_never_arms(cal, tmp_path):
    robot, ls = kinematic(cal)
    out = run_robot(_short_config(tmp_path, 4), HardwareSettings(), cal, "lockstep",
                    dry_run=True, out_dir=tmp_path, transport=ls.pc_end, clock=ls.clock,
                    sleep=ls.sleep, echo=lambda _: None)
    frames = list(csv.DictReader((out / "frames.csv").open()))
    sent = {f["type"] for f in frames if f["dir"] == "tx"}
    assert sent == {"HELLO", "HEARTBEAT"}
    assert any(f["dir"] == "dry" and f["type"] == "POSE" for f in frames)
    assert robot.board.state == p.BoardState.RELAXED and not board_events(robot, "arm")
    assert read_manifest(out)["summary"]["disarmed_confirmed"] is None


def test_version_and_calibration_mismatch(cal):
    _, ls = kinematic(cal, protocol_version=2)
    with pytest.raises(VersionMismatch, match="the robot speaks version 2, this hexgait "
                                              "speaks version 1"):
        hardware(cal, ls).handshake()
    _, ls = kinematic(cal, calibration_crc=0x1234)
    with pytest.raises(RobotMismatch, match="another servo calibration"):
        hardware(cal, ls).handshake()


def test_no_answer_to_the_handshake(cal):
    pc_end, _ = pipe_pair()
    clock = {"t": 0.0}

    def sleep(dt):
        clock["t"] += dt

    settings = HardwareSettings(handshake_timeout_s=0.4, handshake_tries=3)
    hw = HardwareRobot(Link(pc_end, lambda: clock["t"]), cal, settings, sleep=sleep)
    with pytest.raises(HandshakeTimeout, match=r"no answer to the handshake after 3 tries"):
        hw.handshake()
    assert clock["t"] == pytest.approx(1.2, abs=0.02)
    assert hw.link.stats.tx_frames == 3


# -- the command line on real ports -------------------------------------------------------------


def _cli(*args, user=None, timeout=60):
    out = subprocess.run([*HEXGAIT, "run-robot", *args], capture_output=True, text=True,
                         cwd=REPO, timeout=timeout, user=user)
    assert "Traceback" not in out.stderr and "Traceback" not in out.stdout, out.stderr
    return out


def _one_error(out, code=1):
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == code, (out.stdout, out.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    return lines[0]


def test_composed_cli_has_each_command_once_and_keeps_help_light():
    code = (
        "import sys\n"
        "import typer.main\n"
        "from hexgait.cli import app\n"
        "names = list(typer.main.get_command(app).commands)\n"
        "print('NAMES', ' '.join(names))\n"
        "print('DUPLICATES', len(names) - len(set(names)))\n"
        "sys.argv = ['hexgait', '--help']\n"
        "try:\n    app()\nexcept SystemExit:\n    pass\n"
        "heavy = [m for m in ('numba', 'mujoco', 'matplotlib', 'serial', 'imageio', 'pandas',"
        " 'dask', 'distributed')"
        " if m in sys.modules]\n"
        "print('HEAVY', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO)
    assert "DUPLICATES 0" in out.stdout and "HEAVY []" in out.stdout
    names = out.stdout.split("NAMES ", 1)[1].split("\n", 1)[0].split()
    assert len(names) == 23  # 22 commands and the learn group
    for name in ("run-robot", "virtual-robot", "compare", "firmware-header", "simulate",
                 "sweep-sensor-errors", "validate", "render", "replay", "view", "export-world",
                 "compare-runs", "benchmark", "sweep", "learn"):
        assert name in names


def test_cli_port_does_not_exist(tmp_path):
    line = _one_error(_cli("--port", "/dev/hexgait-no-such-port", "--out", str(tmp_path)))
    assert "port /dev/hexgait-no-such-port does not exist" in line
    assert not any(tmp_path.iterdir())  # nothing written before the port opened


def test_cli_no_port_given(tmp_path):
    assert "no port: give --port PORT" in _one_error(_cli("--out", str(tmp_path)), code=2)


@pytest.mark.skipif(os.geteuid() == 0, reason="root opens any device node")
def test_cli_permission_denied(tmp_path):
    pty = PtyTransport()
    try:
        os.chmod(pty.path, 0)
        out = _cli("--port", pty.path, "--out", str(tmp_path / "r"))
        assert f"permission denied on {pty.path}" in _one_error(out)
    finally:
        pty.close()


def test_cli_permission_denied_as_pyserial_reports_it(tmp_path, monkeypatch):
    # what pyserial raises for EACCES (serialposix.Serial.open), through the real command
    import errno

    import serial
    from typer.testing import CliRunner

    from hexgait.cli.robot import app as robot_app

    pty = PtyTransport()

    def refuse(url, **kwargs):
        raise serial.SerialException(errno.EACCES, f"could not open port {url}: [Errno 13] "
                                                   f"Permission denied: '{url}'")

    monkeypatch.setattr(serial, "serial_for_url", refuse)
    try:
        result = CliRunner().invoke(robot_app, ["run-robot", "--port", pty.path,
                                                       "--out", str(tmp_path)])
    finally:
        pty.close()
    assert result.exit_code == 1
    assert result.output.strip() == (
        f"error: permission denied on {pty.path} (add your user to the port's group, e.g. "
        "`sudo usermod -aG dialout $USER`, then log in again)")


def test_cli_port_busy(tmp_path):
    import serial

    pty = PtyTransport()
    holder = serial.Serial(pty.path, exclusive=True)
    try:
        line = _one_error(_cli("--port", pty.path, "--out", str(tmp_path)))
        assert f"port {pty.path} is busy" in line
    finally:
        holder.close()
        pty.close()


def test_cli_no_answer(tmp_path):
    pty = PtyTransport()  # a port nobody answers on
    hw = tmp_path / "hw.yaml"
    hw.write_text("handshake_timeout_s: 0.2\nhandshake_tries: 2\n")
    try:
        line = _one_error(_cli("--port", pty.path, "--hardware", str(hw), "--out",
                               str(tmp_path / "r")))
        assert "no answer to the handshake after 2 tries (0.4 s)" in line
    finally:
        pty.close()
    (run_dir,) = (tmp_path / "r").iterdir()
    frames = list(csv.DictReader((run_dir / "frames.csv").open()))
    assert [f["type"] for f in frames] == ["HELLO", "HELLO"]  # both tries are logged


def test_cli_version_mismatch(cal, tmp_path):
    pty = PtyTransport()
    robot = VirtualRobot(VirtualBoard(cal, protocol_version=2), KinematicBody(cal))
    stop = threading.Event()
    server = threading.Thread(target=serve, args=(robot, pty), kwargs={"stop": stop.is_set},
                              daemon=True)
    server.start()
    try:
        line = _one_error(_cli("--port", pty.path, "--out", str(tmp_path)))
        assert line == ("error: protocol version mismatch: the robot speaks version 2, this "
                        "hexgait speaks version 1 (flash the firmware that matches this "
                        "hexgait, or use the hexgait that matches the firmware)")
    finally:
        stop.set()
        server.join(5)
        pty.close()
    assert robot.board.state == p.BoardState.RELAXED  # nothing was armed


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_cli_ctrl_c_disarms_over_a_real_pty(cal, tmp_path, sig):
    import signal
    import time

    pty = PtyTransport()
    robot = VirtualRobot(VirtualBoard(cal), KinematicBody(cal))
    stop = threading.Event()
    server = threading.Thread(target=serve, args=(robot, pty), kwargs={"stop": stop.is_set},
                              daemon=True)
    server.start()
    try:
        proc = subprocess.Popen([*HEXGAIT, "run-robot", "--port", pty.path, "--steps", "100",
                                 "--out", str(tmp_path)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, cwd=REPO)
        deadline = time.monotonic() + 30
        while not board_events(robot, "arm") and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)  # walking now
        assert robot.board.state == p.BoardState.ARMED
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=20)
    finally:
        stop.set()
        server.join(5)
        pty.close()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("interrupted: the run folder keeps")
    assert robot.board.state == p.BoardState.SAFE_STANCE
    assert [why for _, kind, why in robot.board.events if kind == "disarmed"] == ["disarm"]
    (run_dir,) = tmp_path.iterdir()
    manifest = read_manifest(run_dir)
    assert manifest["status"] == INCOMPLETE
    assert manifest["summary"]["disarmed_confirmed"] is True
