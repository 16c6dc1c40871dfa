"""The virtual robot: the firmware's behaviour (handshake, arming, sequence numbers,
watchdog, reports), link faults, the pty and TCP transports, and `run-robot` against it:
in one process on one clock (MuJoCo, with and without faults) and, end to end, as two
processes over a real pty: the virtual robot walks as it does in `hexgait simulate`."""

import csv
import json
import math
import os
import select
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import default_config, load_config
from hexgait.gait.paths import path_summary
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import HardwareSettings, load_calibration
from hexgait.hardware.firmware_header import servo_slot_offsets_us
from hexgait.hardware.link import open_port
from hexgait.hardware.session import run_robot
from hexgait.hardware.virtual.board import VirtualBoard
from hexgait.hardware.virtual.bodies import KinematicBody
from hexgait.hardware.virtual.faults import FaultyChannel, LinkFaults
from hexgait.hardware.virtual.robot import Lockstep, VirtualRobot, sim_virtual_robot
from hexgait.hardware.virtual.server import PtyTransport, TcpTransport, serve
from hexgait.runs import COMPLETED, read_manifest
from hexgait.study.experiments.simulate import run_episode
from hexgait.study.measures.deviation import path_distance

REPO = Path(__file__).resolve().parents[1]
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]


@pytest.fixture(scope="module")
def cal():
    return load_calibration(REPO / "configs" / "calibration")


def frames_of(data):
    return p.FrameDecoder(accept=p.BOARD_TYPES).feed(data)


def sensors():
    return 0b000111, 321


# -- the firmware's behaviour -------------------------------------------------------------------


def test_reports_only_after_hello_at_the_period(cal):
    board = VirtualBoard(cal)
    assert board.tick(0, sensors) == b"" and board.tick(500, sensors) == b""
    (ack,) = frames_of(board.receive(p.encode_frame(p.Hello(1, 50), 7), 1000))
    assert ack.msg == p.HelloAck(1, 0, 1, 12, 6, 7, cal.crc)
    reports = [f for ms in range(1000, 1301, 10) for f in frames_of(board.tick(ms, sensors))]
    assert [f.msg.board_ms for f in reports] == [1050, 1100, 1150, 1200, 1250, 1300]
    r = reports[0].msg
    assert (r.touch, r.distance_adc, r.last_rx_seq, r.state) == (7, 321, 7,
                                                                 p.BoardState.RELAXED)
    assert [f.seq for f in reports] == [1, 2, 3, 4, 5, 6]  # the board numbers its frames


def test_wrong_version_gets_an_answer_and_nothing_else(cal):
    board = VirtualBoard(cal)
    (ack,) = frames_of(board.receive(p.encode_frame(p.Hello(2, 20), 1), 0))
    assert ack.msg.protocol_version == 1 and ack.msg.echo_seq == 1
    board.receive(p.encode_frame(p.Arm(), 2), 10)
    assert board.state == p.BoardState.RELAXED  # refused: no accepted HELLO
    assert board.tick(100, sensors) == b""


def test_arm_pose_and_stale_poses(cal):
    board = VirtualBoard(cal)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(250), 1), 0)
    assert board.state == p.BoardState.ARMED and board.watchdog_ms == 250
    assert list(board.targets_us) == [1500] * 12  # arming starts from the safe stance
    board.receive(p.encode_frame(p.Pose([1600] * 12), 5), 10)
    board.receive(p.encode_frame(p.Pose([1400] * 12), 4), 12)  # older: arrived late
    assert list(board.targets_us) == [1600] * 12
    board.receive(p.encode_frame(p.Pose([1400] * 12), 0xFFFF), 14)  # older across the wrap
    assert list(board.targets_us) == [1600] * 12
    board.receive(p.encode_frame(p.Pose([1700] * 12), 6), 16)
    assert list(board.targets_us) == [1700] * 12


@pytest.mark.parametrize("slots", [True, False])
def test_outputs_slew_towards_the_targets(cal, slots):
    board = VirtualBoard(cal, servo_slots=slots)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(), 1), 0)
    board.receive(p.encode_frame(p.Pose([1900] * 12), 2), 0)
    outputs = []
    for ms in range(0, 200, 20):
        board.receive(p.encode_frame(p.Heartbeat(), 3 + ms), ms)
        board.tick(ms, sensors)
        outputs.append(None if board.outputs_us is None else int(board.outputs_us[0]))
    assert board.slew_us == 76  # 428 deg/s * 8.89 us/deg * 20 ms
    steps = [1576, 1652, 1728, 1804, 1880, 1900]
    if slots:  # channel 0's first slot is at 34.4 ms (the emulated ELF's pulse generator);
        # the body sees the pins once every channel has sent a pulse (as FirmwareBoard reads
        # them): channel 11's first ends at 54.3 ms, by when channel 0 has sent two
        assert board.slot_ms[0] == pytest.approx(34.4068)
        assert outputs[:8] == [None, None, None, *steps[1:]]
    else:  # all at once, every 20 ms from 0
        assert outputs[:6] == steps


def test_each_channel_takes_a_new_target_at_its_own_slot(cal):
    """As hexgait_pulses.c: a channel's slew step is taken at its own slot of the 20 ms pulse
    frame, and reaches the body when that pulse has ended (its last complete pulse)."""
    board = VirtualBoard(cal)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(), 1), 0)
    board.tick(100, sensors)
    assert list(board.outputs_us) == [1500] * 12
    board.receive(p.encode_frame(p.Pose([1900] * 12), 2), 100)
    seen: dict[int, int] = {}
    for ms in range(100, 125):
        board.tick(ms, sensors)
        for ch in np.flatnonzero(board.outputs_us != 1500):
            if int(ch) not in seen:
                seen[int(ch)] = ms
                assert board.outputs_us[ch] == 1576  # one slew step
    offsets = servo_slot_offsets_us(cal.servo_file.period_us)
    for ch in range(12):
        slot = (board.pulse_origin_us + offsets[ch]) / 1000
        slot += 20 * math.ceil((100 - slot) / 20)  # its first slot after the pose
        assert seen[ch] == math.ceil(slot + 1.576), ch
    assert len(set(seen.values())) >= 8  # spread over the frame, not all at once


def test_a_new_hello_never_inherits_the_arming(cal):
    board = VirtualBoard(cal)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(), 1), 0)
    board.receive(p.encode_frame(p.Pose([1800] * 12), 2), 5)
    board.receive(p.encode_frame(p.Hello(), 0), 10)
    assert board.state == p.BoardState.SAFE_STANCE
    assert list(board.targets_us) == [1500] * 12
    board.receive(p.encode_frame(p.Arm(), 1), 20)
    board.receive(p.encode_frame(p.Hello(protocol_version=9), 2), 30)  # nor a stranger's
    assert board.state == p.BoardState.SAFE_STANCE and not board.hello_done


def test_disarm_modes_and_bad_frames_counted(cal):
    board = VirtualBoard(cal)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(), 1), 0)
    board.receive(p.encode_frame(p.Disarm(p.DisarmMode.RELAX), 2), 5)
    assert board.state == p.BoardState.RELAXED and board.outputs_us is None
    board.receive(p.encode_frame(p.Disarm(p.DisarmMode.SAFE_STANCE), 3), 6)
    assert board.state == p.BoardState.SAFE_STANCE and not board.relaxed
    board.receive(b"\x01\x02\x00" + p.encode_frame(p.Report(), 4), 7)
    (report,) = frames_of(board.tick(100, sensors))
    assert list(board.outputs_us) == [1500] * 12  # each channel's first pulse has ended
    assert report.msg.rx_errors == 2 and report.msg.last_rx_seq == 3


def test_watchdog_to_the_millisecond(cal):
    board = VirtualBoard(cal)
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(300), 1), 1000)
    board.receive(p.encode_frame(p.Heartbeat(), 2), 1100)
    # at the safe stance the reach is the lead alone (a period + 10 ms): it trips 30 ms early
    assert board.watchdog_reach_ms() == 30
    board.tick(1370, sensors)
    assert board.state == p.BoardState.ARMED  # 270 ms since the last frame: not yet
    board.tick(1371, sensors)
    assert board.state == p.BoardState.SAFE_STANCE and board.flags & p.ReportFlag.WATCHDOG
    board.receive(p.encode_frame(p.Pose([1800] * 12), 3), 1402)
    assert list(board.targets_us) == [1500] * 12  # disarmed until re-armed
    board.receive(p.encode_frame(p.Arm(), 4), 1403)
    assert board.state == p.BoardState.ARMED and not board.flags & p.ReportFlag.WATCHDOG


# -- faults -------------------------------------------------------------------------------------


def _frames(n):
    return b"".join(p.encode_frame(p.Heartbeat(), s) for s in range(n))


def test_faults_drop_corrupt_and_stall(cal):
    lost = FaultyChannel(LinkFaults(drop=1.0), np.random.default_rng(0))
    lost.push(_frames(10), 0.0)
    assert lost.pull(0.0) == b"" and lost.dropped == 10

    bent = FaultyChannel(LinkFaults(corrupt=1.0), np.random.default_rng(0))
    bent.push(_frames(50), 0.0)
    decoder = p.FrameDecoder()
    decoder.feed(bent.pull(0.0))
    assert bent.corrupted == 50 and decoder.stats.frames == 0 and decoder.stats.bad >= 50

    stalled = FaultyChannel(LinkFaults(delay=1.0, delay_s=0.2), np.random.default_rng(0))
    stalled.push(_frames(1), 0.0)
    stalled.push(_frames(2)[7:], 0.1)  # a second frame behind it waits too
    assert stalled.pull(0.1) == b"" and stalled.pull(0.199) == b""
    assert len(p.FrameDecoder().feed(stalled.pull(0.2))) == 2  # in order, none lost

    def survivors(seed):
        channel = FaultyChannel(LinkFaults(drop=0.3, seed=seed), np.random.default_rng(seed))
        channel.push(_frames(100), 0.0)
        return [f.seq for f in p.FrameDecoder().feed(channel.pull(0.0))]

    assert survivors(1) == survivors(1) != survivors(2)  # seeded
    assert 55 <= len(survivors(1)) <= 85


def test_pty_passes_every_byte_value_unchanged():
    import serial

    pty = PtyTransport()
    port = serial.Serial(pty.path, timeout=1)
    try:
        data = bytes(range(256)) * 4
        port.write(data)
        got = b""
        deadline = time.monotonic() + 2
        while len(got) < len(data) and time.monotonic() < deadline:
            select.select([pty.master], [], [], 0.1)
            got += pty.read_available()
        assert got == data  # no echo, no CR/LF translation, no signals from 0x03
        pty.write(data)
        assert port.read(len(data)) == data
    finally:
        port.close()
        pty.close()


# -- run-robot against the virtual robot in one process -----------------------------------------


def _config(steps):
    cfg = load_config()
    return cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"recall_steps": steps})})


def _walked(robot):
    path = robot.body.robot.path.copy()
    path[:, 0] -= robot.first_arm_s
    return path[path[:, 0] >= 0]


@pytest.fixture(scope="module")
def reference():
    """`hexgait simulate` of the default config for 24 recalls."""
    result = run_episode(_config(24))
    return result.path[result.path[:, 0] >= 0]


def test_lockstep_walks_like_simulate(cal, reference, tmp_path):
    cfg = _config(24)
    robot = sim_virtual_robot(cfg, cal)
    ls = Lockstep(robot)
    out = run_robot(cfg, HardwareSettings(), cal, "lockstep", out_dir=tmp_path,
                    transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep, echo=lambda _: None)
    summary = read_manifest(out)["summary"]
    assert summary["recall_steps"] == 24 and summary["disarmed_confirmed"] is True
    walked = _walked(robot)
    s = path_summary(walked)
    assert s["final_x_m"] < -0.4 and abs(s["final_y_m"]) < 0.1  # straight on towards the box
    assert path_distance(reference, walked).mean_m < 0.03
    assert not robot.body.robot.collided and not robot.body.robot.fell


def test_lockstep_with_link_faults_still_walks(cal, tmp_path):
    cfg = _config(20)
    faults = LinkFaults(drop=0.05, corrupt=0.03, delay=0.01, delay_s=0.1, seed=3)
    robot = sim_virtual_robot(cfg, cal, faults)
    ls = Lockstep(robot)
    out = run_robot(cfg, HardwareSettings(), cal, "lockstep", out_dir=tmp_path,
                    transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep, echo=lambda _: None)
    manifest = read_manifest(out)
    assert manifest["status"] == COMPLETED
    summary = manifest["summary"]
    stats = robot.stats()
    assert stats["to_pc"]["dropped"] > 5 and stats["to_pc"]["corrupted"] > 5
    assert stats["to_board"]["dropped"] > 5 and stats["to_board"]["corrupted"] > 5
    # every corrupted frame was caught, on both sides, and the PC saw the gaps
    assert summary["decoder"]["bad"] >= stats["to_pc"]["corrupted"]
    assert stats["board_decoder"]["bad"] >= stats["to_board"]["corrupted"]
    assert summary["link"]["frames_lost"] >= stats["to_pc"]["dropped"]
    assert summary["board_rx_errors"] >= 1
    assert path_summary(_walked(robot))["final_x_m"] < -0.3


def test_socket_url_against_a_served_robot(cal, tmp_path):
    tcp = TcpTransport("127.0.0.1", 0)
    robot = VirtualRobot(VirtualBoard(cal), KinematicBody(cal))
    stop = threading.Event()
    server = threading.Thread(target=serve, args=(robot, tcp), kwargs={"stop": stop.is_set},
                              daemon=True)
    server.start()
    try:
        cfg = _config(3)
        out = run_robot(cfg, HardwareSettings(), cal, tcp.path, out_dir=tmp_path,
                        echo=lambda _: None)
    finally:
        stop.set()
        server.join(5)
        tcp.close()
    manifest = read_manifest(out)
    assert manifest["status"] == COMPLETED and manifest["summary"]["recall_steps"] == 3
    assert manifest["port"].startswith("socket://127.0.0.1:")
    assert robot.board.state == p.BoardState.SAFE_STANCE


def test_open_port_accepts_pyserial_urls():
    transport = open_port("loop://", 57600)
    try:
        transport.write(b"\x01\x02\x00")
        assert transport.read_available() == b"\x01\x02\x00"  # loop:// echoes
    finally:
        transport.close()


# -- end to end: two processes over a real pty --------------------------------------------------


def _read_line(proc, timeout):
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    assert ready, "the virtual robot printed nothing"
    return proc.stdout.readline()


def test_end_to_end_over_a_real_pty(cal, reference, tmp_path):
    link = tmp_path / "robot"
    robot_proc = subprocess.Popen(
        [*HEXGAIT, "virtual-robot", "--link", str(link), "--sessions", "1", "--out",
         str(tmp_path / "vr")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        cwd=REPO)
    try:
        first = _read_line(robot_proc, 30)
        assert first.startswith("virtual robot: serving on /dev/pts/"), first
        device = first.split()[4]
        assert link.is_symlink() and os.readlink(link) == device
        pc = subprocess.run([*HEXGAIT, "run-robot", "--port", str(link), "--steps", "24",
                             "--out", str(tmp_path / "rr")], capture_output=True, text=True,
                            cwd=REPO, timeout=60)
        assert pc.returncode == 0, pc.stderr
        assert "disarmed to the safe stance: confirmed" in pc.stdout
        robot_out, robot_err = robot_proc.communicate(timeout=30)
    finally:
        if robot_proc.poll() is None:
            robot_proc.kill()
            robot_proc.communicate()
    assert robot_proc.returncode == 0, robot_err
    assert "stopped: 1 session(s) ended" in robot_out
    assert not link.exists()  # the symlink goes with the robot

    (pc_run,) = (tmp_path / "rr").iterdir()
    pc_manifest = read_manifest(pc_run)
    assert pc_manifest["status"] == COMPLETED
    rows = list(csv.DictReader((pc_run / "trajectory.csv").open()))
    assert len(rows) == 24
    assert [r["pattern"] for r in rows[:8]] == ["F1", "F2", "F3", "F4"] * 2
    assert pc_manifest["summary"]["decoder"]["bad"] == 0

    (robot_run,) = (tmp_path / "vr").iterdir()
    robot_manifest = read_manifest(robot_run)
    assert robot_manifest["status"] == COMPLETED
    summary = robot_manifest["summary"]
    assert summary["board_decoder"]["bad"] == 0
    assert summary["board_decoder"]["frames"] == pc_manifest["summary"]["link"]["tx_frames"]
    from hexgait.gait.paths import path_from_file  # path.csv's yaw is in degrees

    path = path_from_file(np.loadtxt(robot_run / "path.csv", delimiter=",", skiprows=1))
    walked = path[path[:, 0] >= 0]
    s = path_summary(walked)
    # it walks as in `hexgait simulate`: straight on towards the box, on the simulated line
    assert s["final_x_m"] < -0.4 and abs(s["final_y_m"]) < 0.1
    assert not summary["collided"] and not summary["fell"]
    assert path_distance(reference, walked).mean_m < 0.04
    yaw = walked[walked[:, 0] < 5.0, 3]
    assert np.all(np.abs(np.remainder(yaw - math.pi + math.pi, 2 * math.pi) - math.pi)
                  < math.radians(15))
    events = list(csv.DictReader((robot_run / "events.csv").open()))
    assert [e["event"] for e in events][:2] == ["hello", "arm"]
    assert (robot_run / "trajectory.png").is_file()
    json.dumps(summary)  # the manifest's summary is plain data
    # both folders have the gait diagram; the PC's has the recalls' leg-level records, the
    # robot's the full state at the path samples, on the clock of path.csv
    for folder in (pc_run, robot_run):
        assert (folder / "gait.png").stat().st_size > 5_000, folder
    joints = list(csv.DictReader((pc_run / "joints.csv").open()))
    assert len(joints) == 24
    assert [j["step"] for j in joints] == [r["step"] for r in rows]
    motion = np.load(robot_run / "motion.npz")
    np.testing.assert_allclose(motion["t"], path[:, 0], atol=1e-6)
    assert motion["qpos"].shape == (len(path), 19)
    np.testing.assert_allclose(motion["qpos"][:, :2], path[:, 1:3], atol=0.05)
    # the gaits of the commanded poses switch to turning once, as the PC's recalls do
    from hexgait.gait.switching import gait_switches, turning_gaits
    from hexgait.study.rundata.motion import commanded_gaits

    config = default_config()
    _, gaits = commanded_gaits(config, motion)
    assert gaits[0] == "forward"
    turning = turning_gaits(config.gaits, config.layout)
    assert (gait_switches(gaits, turning).count
            == gait_switches([r["gait"] for r in rows], turning).count)
    # compare-runs puts a simulate run, this virtual robot and its PC's run side by side
    from hexgait.study.experiments.simulate import simulate
    from hexgait.study.views.compare_runs import compare_runs

    cfg_file = tmp_path / "short.yaml"
    cfg_file.write_text("simulation: {recall_steps: 24}\n")
    sim = simulate(load_config(cfg_file), tmp_path / "sim", echo=lambda *_: None)
    folder = compare_runs([sim, robot_run, pc_run], tmp_path / "cmp", echo=lambda *_: None)
    deviations = list(csv.DictReader((folder / "deviations.csv").open()))
    assert [d["run"] for d in deviations] == [sim.name, robot_run.name, pc_run.name]
    # the virtual robot walks the simulated line (as above, against the whole basic motion)
    assert float(deviations[1]["path_distance_mean_m"]) < 0.04
    assert deviations[2]["note"] == "no torso path to compare"  # the PC cannot know it
    assert {"trajectories.png", "gait.png", "similarity.png"} <= {p.name for p in
                                                                 folder.iterdir()}


def test_the_uart_byte_time_delays_a_frame_until_its_last_byte(cal):
    """`uart_byte_ms`: a frame is taken when its last byte has crossed the line."""
    byte_ms = 10 * 1000 / HardwareSettings().baud  # start, 8 data, stop bits
    board = VirtualBoard(cal, uart_byte_ms=byte_ms)
    hello = p.encode_frame(p.Hello(), 0)
    assert board.receive(hello, 0) == b""
    assert not board.hello_done
    board.tick(math.floor(len(hello) * byte_ms), sensors)
    assert not board.hello_done
    (ack,) = frames_of(board.tick(math.ceil(len(hello) * byte_ms), sensors))
    assert board.hello_done and isinstance(ack.msg, p.HelloAck)
    assert board.events[0][0] == pytest.approx(len(hello) * byte_ms)


# -- the Python board as the firmware meets the world (VirtualBoard.like_firmware) ------------


class _Inputs:
    """A body for `VirtualBoard.step`: steps of `dt`, inputs from `inputs(t_ms)`."""

    def __init__(self, dt: float = 0.01, inputs=lambda t_ms: (0, 1.0)) -> None:
        self.dt, self.time, self.inputs = dt, 0.0, inputs

    def read_inputs(self):
        return self.inputs(round(self.time * 1000))

    def read_sensors(self):  # not used by like_firmware
        raise AssertionError("like_firmware reads the inputs, not read_sensors")


def _armed_like_firmware(cal, body=None, **options):
    board = VirtualBoard.like_firmware(cal, **options)
    body = body or _Inputs()
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(), 1), 0)
    _run(board, body, 0, 200)
    return board, body


def _run(board, body, start_ms, end_ms):
    """Step the board from start_ms to end_ms; the frames it sent, decoded."""
    sent = []
    body.time = start_ms / 1000
    while body.time * 1000 < end_ms - 1e-6:
        sent += [f.msg for f in frames_of(board.step(round(body.time * 1000), body))]
        body.time += body.dt
    return sent


def test_like_firmware_takes_a_frame_when_its_last_byte_is_in_and_decoded(cal):
    """A POSE crosses the line a byte at a time (10 bits at 57600 baud); its targets are the
    pulse generator's FIRMWARE_DECODE_MS after the last byte: a channel whose slot comes
    between the last byte and the end of the decoding takes the old target one more period."""
    from hexgait.hardware.virtual.board import FIRMWARE_DECODE_MS, LINE_BYTE_MS

    frame = p.encode_frame(p.Pose([1700] * 12), 2)
    first_step_ms = {}
    for decode in (FIRMWARE_DECODE_MS, 0.0):
        board, body = _armed_like_firmware(cal, _Inputs(dt=0.001), decode_ms=decode)
        slot = board.slot_ms[0] + 20 * 10  # channel 0's slot at 214.4 ms
        at = slot - 0.1 - len(frame) * LINE_BYTE_MS  # the last byte 0.1 ms before it
        board.receive(frame, at)
        steps = []
        body.time = 0.2
        while body.time < 0.26:
            board.step(round(body.time * 1000), body)
            steps.append((round(body.time * 1000), board._slew_out[0]))
            body.time += body.dt
        assert board.last_valid_rx_ms == pytest.approx(slot - 0.1)
        first_step_ms[decode] = next(ms for ms, out in steps if out != 1500)
    # decoded in 0.26 ms, the frame misses the slot 0.1 ms after its last byte: a period later
    assert first_step_ms[0.0] == math.ceil(board.slot_ms[0] + 200)
    assert first_step_ms[FIRMWARE_DECODE_MS] == first_step_ms[0.0] + 20


def test_like_firmware_debounces_touch_and_filters_the_distance(cal):
    """Reports carry the debounced switches (a new level after 3 equal 1 ms samples) and
    the median of the last 5 distance samples (one every 2 ms), converted as simavr's ADC:
    floor(mV * 1023 / 5000)."""
    board, body = _armed_like_firmware(cal, _Inputs(dt=0.001, inputs=lambda t: (0b000101, 2.0)))
    reports = _run(board, body, 200, 260)
    assert reports and reports[-1].touch == 0b000101
    assert reports[-1].distance_adc == 2000 * 1023 // 5000

    def flicker(t_ms):
        # L1 closes for 2 ms of every 10 (never 3 in a row); the distance spikes to 3 V for
        # 2 ms of every 10 (one sample of the 5 in the median)
        on = t_ms % 10 < 2
        return (0b000001 if on else 0), (3.0 if on else 1.0)

    board, body = _armed_like_firmware(cal, _Inputs(dt=0.001, inputs=flicker))
    reports = _run(board, body, 200, 400)
    assert len(reports) >= 9
    assert {r.touch for r in reports} == {0}
    assert {r.distance_adc for r in reports} == {1000 * 1023 // 5000}


def test_like_firmware_shows_the_pins_pulse_by_pulse_from_power_up(cal):
    """The body sees the safe stance once every channel's first pulse has ended (the
    emulated ELF's first pulse is at 34.4 ms), not at the ARM."""
    board = VirtualBoard.like_firmware(cal)
    body = _Inputs()
    board.receive(p.encode_frame(p.Hello(), 0) + p.encode_frame(p.Arm(), 1), 0)
    seen = None
    for ms in range(0, 100, 10):
        board.step(ms, body)
        if board.outputs_us is not None and seen is None:
            seen = ms
    last_end = max(board.slot_ms) + 1.5  # the last channel's first safe pulse ends
    assert seen == 10 * math.ceil(last_end / 10)
    assert list(board.outputs_us) == [1500] * 12
