"""Safety of `run-robot` against a misbehaving board or link (on the virtual board, one
simulated clock: fast and deterministic), and the one-line errors of the robot commands:

- a session without a confirmed disarm is a failure (exit 1, FAILED, `check` says so);
- a board that reports ARMED but stops acknowledging the PC's frames is a link loss;
- under a flood of reports the PC acts on the newest, measures the data's age, warns past
  the bound and stops past the link timeout;
- ARM and DISARM are retried, so a session arms through 30 % frame corruption;
- `virtual-robot --link` never replaces or deletes what it did not make;
- option errors name the option as typed; thread counts in range; NaN in a YAML refused."""

import csv
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from hexgait.config import load_config
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import HardwareSettings, load_calibration
from hexgait.hardware.link import ArmFailed, DisarmNotConfirmed, Link, LinkLost
from hexgait.hardware.robot import HardwareRobot
from hexgait.hardware.session import run_robot
from hexgait.hardware.virtual.board import VirtualBoard
from hexgait.hardware.virtual.bodies import KinematicBody
from hexgait.hardware.virtual.faults import LinkFaults
from hexgait.hardware.virtual.robot import Lockstep, VirtualRobot
from hexgait.hardware.virtual.server import PtyTransport, serve
from hexgait.runs import COMPLETED, FAILED, read_manifest

REPO = Path(__file__).resolve().parents[1]
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]


@pytest.fixture(scope="module")
def cal():
    return load_calibration(REPO / "configs" / "calibration")


def kinematic(cal, faults=None, lockstep=None, **board):
    robot = VirtualRobot(VirtualBoard(cal, **board), KinematicBody(cal), faults or LinkFaults())
    return robot, Lockstep(robot, **(lockstep or {}))


def config(tmp_path, steps):
    path = tmp_path / "short.yaml"
    path.write_text(f"simulation: {{recall_steps: {steps}}}\n")
    return load_config(path)


def session(cal, ls, tmp_path, steps=6, settings=None, **kwargs):
    kwargs.setdefault("echo", lambda _: None)
    return run_robot(config(tmp_path, steps), settings or HardwareSettings(), cal, "lockstep",
                     out_dir=tmp_path / "runs", transport=ls.pc_end, clock=ls.clock,
                     sleep=ls.sleep, **kwargs)


def the_run(tmp_path):
    (run_dir,) = (tmp_path / "runs").glob("run-robot-*")
    return run_dir, read_manifest(run_dir)


def events(robot, what):
    return [ms / 1000 for ms, kind, _ in robot.board.events if kind == what]


def _one_error(out, code):
    assert "Traceback" not in out.stderr + out.stdout, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == code, (out.stdout, out.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    return lines[0]


# -- 5. no confirmed disarm: not a success ------------------------------------------------------


def test_unconfirmed_disarm_fails_the_run(cal, tmp_path):
    robot, ls = kinematic(cal, ignore_disarm=True)
    lines = []
    with pytest.raises(DisarmNotConfirmed, match="the disarm was NOT confirmed"):
        session(cal, ls, tmp_path, echo=lines.append)
    _, manifest = the_run(tmp_path)
    assert manifest["status"] == FAILED
    assert manifest["error"].startswith("DisarmNotConfirmed: ")
    summary = manifest["summary"]
    assert summary["disarmed_confirmed"] is False and summary["recall_steps"] == 6
    assert summary["disarm_tries"] == HardwareSettings().disarm_tries
    assert len(events(robot, "disarm_ignored")) == HardwareSettings().disarm_tries
    assert "disarmed to the safe stance: NOT confirmed (the board's watchdog holds it)" in lines
    assert summary["ended_by"] == "DisarmNotConfirmed" and manifest["disarm"] == "NOT confirmed"


def test_ctrl_c_with_an_unconfirmed_disarm_is_failed_not_incomplete(cal, tmp_path,
                                                                      monkeypatch):
    import hexgait.gait.controller as controller

    real, calls = controller.control_step, {"n": 0}

    def interrupt_at_three(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(controller, "control_step", interrupt_at_three)
    _, ls = kinematic(cal, ignore_disarm=True)
    with pytest.raises(KeyboardInterrupt):
        session(cal, ls, tmp_path, echo=lambda _: None)
    _, manifest = the_run(tmp_path)
    assert manifest["status"] == FAILED
    assert manifest["summary"]["disarmed_confirmed"] is False
    assert manifest["summary"]["ended_by"] == "KeyboardInterrupt"


def test_confirmed_disarm_still_completes(cal, tmp_path):
    _, ls = kinematic(cal)
    out = session(cal, ls, tmp_path, steps=3)
    manifest = read_manifest(out)
    assert manifest["status"] == COMPLETED and manifest["summary"]["disarmed_confirmed"]


def _serve(robot):
    pty = PtyTransport()
    stop = threading.Event()
    server = threading.Thread(target=serve, args=(robot, pty), kwargs={"stop": stop.is_set},
                              daemon=True)
    server.start()

    def close():
        stop.set()
        server.join(5)
        pty.close()
    return pty, close


def test_cli_unconfirmed_disarm_exits_1_and_check_fails_it(cal, tmp_path):
    robot = VirtualRobot(VirtualBoard(cal, ignore_disarm=True), KinematicBody(cal))
    pty, close = _serve(robot)
    try:
        out = subprocess.run([*HEXGAIT, "run-robot", "--port", pty.path, "--steps", "3",
                              "--out", str(tmp_path)], capture_output=True, text=True,
                             cwd=REPO, timeout=60)
    finally:
        close()
    line = _one_error(out, 1)
    assert line.startswith("error: the disarm was NOT confirmed: no report said SAFE_STANCE")
    assert "disarmed to the safe stance: NOT confirmed" in out.stdout
    (run_dir,) = tmp_path.iterdir()
    assert read_manifest(run_dir)["status"] == FAILED
    check = subprocess.run([*HEXGAIT, "check", str(run_dir)], capture_output=True, text=True,
                           cwd=REPO, timeout=60)
    assert check.returncode == 1, check.stdout + check.stderr
    assert "FAILED" in check.stdout + check.stderr


# -- 6. the acknowledgement age -----------------------------------------------------------------


def test_frozen_acknowledgements_are_a_link_loss(cal, tmp_path):
    settings = HardwareSettings(link_timeout_s=0.5)
    robot, ls = kinematic(cal, freeze_ack_after_arm_ms=1000)
    with pytest.raises(LinkLost, match=r"acknowledge no frame sent in the last 0\.5\d s"):
        session(cal, ls, tmp_path, steps=30, settings=settings)
    _, manifest = the_run(tmp_path)
    assert manifest["status"] == FAILED
    summary = manifest["summary"]
    assert summary["ended_by"] == "LinkLost" and summary["recall_steps"] < 30
    assert 500 <= summary["ack_age_max_ms"] <= 520
    frozen = robot.board._armed_at_ms / 1000 + 1.0
    (first_disarm, *_) = events(robot, "disarm")
    # the frame acknowledged last was sent just before the freeze; 0.5 s later: DISARM
    assert 0.5 - 0.03 <= first_disarm - frozen <= 0.5 + 0.03
    assert robot.board.state == p.BoardState.SAFE_STANCE
    # it reported ARMED all along: the report age alone never saw a problem
    assert summary["max_report_gap_ms"] <= 25


# -- 7. the data age under a flood of reports ---------------------------------------------------


def test_a_flood_is_drained_and_the_newest_report_used(cal):
    # 250 reports every 2 ms (5000 B) against a PC reading at most 4096 B a read (a pty)
    _, ls = kinematic(cal, lockstep={"pc_read_max": 4096}, flood=250)
    hw = HardwareRobot(Link(ls.pc_end, ls.clock), cal, HardwareSettings(), sleep=ls.sleep)
    hw.handshake()
    hw.arm()
    ages = []
    for _ in range(15):
        hw.wait(0.02)
        hw.sense()
        ages.append(ls.clock() - hw.report.board_ms / 1000)  # the board time of the data used
    assert max(ages) <= 0.004  # the newest report (to the 2 ms step), not one from a backlog
    assert max(hw.stats.data_ages_s) <= 0.004
    hw.safe_stop()


def test_a_flood_behind_a_slow_input_warns_and_records_the_data_age(cal, tmp_path):
    # 450 times the requested rate; the PC takes in 100 kB/s behind a 16 kB buffer (the
    # pace of decoding and logging every frame): the data it acts on is ~160 ms old
    _, ls = kinematic(cal, lockstep={"to_pc_bytes_per_s": 100_000,
                                     "to_pc_buffer_bytes": 16_000}, flood=44)
    warnings = []
    out = session(cal, ls, tmp_path, steps=4, warn=warnings.append)
    summary = read_manifest(out)["summary"]
    bound = HardwareSettings().data_age_bound_s
    assert summary["data_age_bound_ms"] == pytest.approx(1000 * bound) == 70
    assert 120 <= summary["data_age_median_ms"] <= 200, summary
    assert summary["data_age_max_ms"] < 500 and summary["data_age_over_bound"] >= 3
    assert len(warnings) == 1 and warnings[0].startswith("sensor data ")
    assert "ms old at a recall (bound 70 ms" in warnings[0]


def test_a_flood_behind_an_unbounded_backlog_is_a_link_loss(cal, tmp_path):
    # a UART's 5760 B/s against 450 kB/s of reports: the data gets older without end
    _, ls = kinematic(cal, lockstep={"to_pc_bytes_per_s": 5760}, flood=44)
    with pytest.raises(LinkLost, match=r"newest report is 0\.\d+ s old by the board.s clock"):
        session(cal, ls, tmp_path, steps=20, warn=lambda _: None)
    _, manifest = the_run(tmp_path)
    assert manifest["status"] == FAILED and manifest["summary"]["ended_by"] == "LinkLost"


def test_normal_sessions_record_a_small_data_age(cal, tmp_path):
    _, ls = kinematic(cal)
    warnings = []
    summary = read_manifest(session(cal, ls, tmp_path, warn=warnings.append))["summary"]
    assert summary["data_age_max_ms"] <= 22 and summary["data_age_over_bound"] == 0
    assert not warnings


# -- 8. ARM and DISARM retried ------------------------------------------------------------------


def test_sessions_arm_through_30_percent_corruption(cal):
    armed = confirmed = 0
    for seed in range(20):
        robot, ls = kinematic(cal, LinkFaults(corrupt=0.3, seed=seed))
        hw = HardwareRobot(Link(ls.pc_end, ls.clock), cal, HardwareSettings(), sleep=ls.sleep)
        try:
            hw.handshake()
            hw.arm()
            hw.wait(0.2)
            armed += robot.board.state == p.BoardState.ARMED
        finally:
            confirmed += hw.safe_stop() is True
    assert armed >= 19 and confirmed >= 19, (armed, confirmed)


def test_arm_is_retried_and_a_failed_arm_fails_safe(cal, tmp_path):
    settings = HardwareSettings()
    robot, ls = kinematic(cal, ignore_arm=True)
    with pytest.raises(ArmFailed, match=f"after {settings.arm_tries} ARM tries"):
        session(cal, ls, tmp_path, settings=settings)
    _, manifest = the_run(tmp_path)
    assert manifest["status"] == FAILED
    assert manifest["summary"]["arm_tries"] == settings.arm_tries
    assert len(events(robot, "arm_ignored")) == settings.arm_tries
    assert events(robot, "disarm")  # a DISARM all the same: the board is in the safe stance
    assert robot.board.state == p.BoardState.SAFE_STANCE


def test_one_lost_arm_is_sent_again_at_once(cal):
    robot, ls = kinematic(cal)
    hw = HardwareRobot(Link(ls.pc_end, ls.clock), cal, HardwareSettings(), sleep=ls.sleep)
    hw.handshake()
    sent = hw.link.send

    def lose_the_first_arm(msg):
        # faults apply as the frame enters the channel, at the next sleep: before the next send
        lost = isinstance(msg, p.Arm) and hw.stats.arm_tries == 0
        robot.to_board.faults = LinkFaults(drop=1.0 if lost else 0.0)
        return sent(msg)

    hw.link.send = lose_the_first_arm
    t0 = ls.clock()
    hw.arm()
    assert hw.stats.arm_tries == 2 and robot.board.state == p.BoardState.ARMED
    assert len(events(robot, "arm")) == 1
    # noticed by the report acknowledging the heartbeat after it, not after the timeout
    assert ls.clock() - t0 < HardwareSettings().arm_timeout_s
    assert hw.safe_stop() is True


# -- 9. virtual-robot --link --------------------------------------------------------------------


def _virtual_robot(*args):
    return subprocess.run([*HEXGAIT, "virtual-robot", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=60)


def test_link_in_a_missing_folder_is_a_one_line_error(tmp_path):
    out = _virtual_robot("--link", str(tmp_path / "missing" / "x"), "--out", str(tmp_path))
    line = _one_error(out, 2)
    assert line == f"error: --link {tmp_path / 'missing' / 'x'}: the folder " \
                   f"{tmp_path / 'missing'} does not exist"


def test_link_never_replaces_an_existing_symlink(tmp_path):
    target = tmp_path / "precious"
    target.write_text("keep me")
    link = tmp_path / "robot"
    link.symlink_to(target)
    line = _one_error(_virtual_robot("--link", str(link), "--out", str(tmp_path)), 2)
    assert f"--link {link}: a symlink already exists there (to {target})" in line
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "keep me"
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nothing")
    _one_error(_virtual_robot("--link", str(dangling), "--out", str(tmp_path)), 2)
    assert dangling.is_symlink()


def test_link_is_removed_only_while_it_points_to_its_pty(tmp_path):
    from hexgait.cli.robot import make_link, remove_link

    link = tmp_path / "robot"
    assert make_link(link, "/dev/pts/999") is None and os.readlink(link) == "/dev/pts/999"
    assert "refusing to replace it" in make_link(link, "/dev/pts/998")
    link.unlink()
    link.symlink_to("/dev/pts/5")  # someone else's now
    assert remove_link(link, "/dev/pts/999") is False and link.is_symlink()
    assert remove_link(link, "/dev/pts/5") is True and not link.is_symlink()
    assert remove_link(link, "/dev/pts/5") is False


# -- 10. option errors --------------------------------------------------------------------------


def _invoke(*args):
    from typer.testing import CliRunner

    from hexgait.cli import app

    return CliRunner().invoke(app, list(args))


@pytest.mark.parametrize(("value", "message"), [
    ("0.01", "error: --link-timeout: Input should be greater than or equal to 0.05 (got 0.01)"),
    ("nan", "error: --link-timeout: Input should be a finite number (got nan)"),
    ("inf", "error: --link-timeout: Input should be a finite number (got inf)"),
])
def test_link_timeout_errors_name_the_option_as_typed(tmp_path, value, message):
    result = _invoke("run-robot", "--port", "/dev/null", "--link-timeout", value,
                     "--out", str(tmp_path))
    assert result.exit_code == 2 and result.output.strip() == message
    assert not any(tmp_path.iterdir())


def test_baud_error_names_the_option(tmp_path):
    result = _invoke("run-robot", "--port", "/dev/null", "--baud", "10", "--out", str(tmp_path))
    assert result.exit_code == 2
    assert result.output.strip() == ("error: --baud: Input should be greater than or equal "
                                     "to 1200 (got 10)")


@pytest.mark.parametrize("command", ["recall", "sweep-sensor-errors"])
@pytest.mark.parametrize("threads", ["-1", "100000"])
def test_thread_counts_out_of_range(tmp_path, command, threads):
    result = _invoke(command, "--threads", threads, "--out", str(tmp_path))
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    text = result.output
    assert "Traceback" not in text and "Invalid value for '--threads'" in text
    assert ("greater than or equal to 0" if threads == "-1" else "less than or equal to 1024") \
        in text
    assert not any(tmp_path.iterdir())


def test_nan_in_a_hardware_yaml_is_a_one_line_error(tmp_path):
    hw = tmp_path / "hw.yaml"
    hw.write_text("link_timeout_s: .nan\n")
    out = subprocess.run([*HEXGAIT, "run-robot", "--port", "/dev/null", "--hardware", str(hw),
                          "--out", str(tmp_path / "r")], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert _one_error(out, 2) == f"error: {hw}: link_timeout_s: Input should be a finite " \
                                 "number (got nan)"
    assert not (tmp_path / "r").exists()


def test_frames_logged_in_a_failed_session(cal, tmp_path):
    # the FAILED run folder still holds every frame up to the end, DISARMs included
    _, ls = kinematic(cal, ignore_disarm=True)
    with pytest.raises(DisarmNotConfirmed):
        session(cal, ls, tmp_path, steps=2)
    run_dir, _ = the_run(tmp_path)
    frames = list(csv.DictReader((run_dir / "frames.csv").open()))
    tx = [f["type"] for f in frames if f["dir"] == "tx"]
    assert tx[-HardwareSettings().disarm_tries:] == ["DISARM"] * HardwareSettings().disarm_tries
