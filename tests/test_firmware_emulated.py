"""End to end on an emulated board: the firmware ELF that would be flashed (built here with
Debian's avr toolchain and arduino-mk) runs on simavr's ATmega2560 at 16 MHz behind a pty
(firmware/harness/hexgait_sim.c), and the PC side talks to it as to a robot.

- `hexgait run-robot` completes its handshake and 20 gait steps; every pulse on every servo
  pin is the board's model of the commanded pulse (slew included) within 10 us; the touch
  and distance inputs come back in the reports;
- pulse widths and the time from a POSE frame's last byte to the new widths on the pins;
- the watchdog: safe stance on the pins within 300 ms of emulated time after the last valid
  frame (from a near and a far pose: it trips early by the slew), stays there until
  re-armed, configurable;
- garbage on the line never wedges it; the radio on UART0 (a build option) works too.

All times are emulated (CPU cycles / 16 MHz). The measured numbers are printed (pytest -s)
and written to firmware-metrics.json in the test's temporary folder."""

from __future__ import annotations

import csv
import itertools
import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import load_calibration

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "harness"))
import emulator as em  # noqa: E402

TOL_US = 10.0
MS = em.F_CPU // 1000


@pytest.fixture(scope="module")
def cal():
    return load_calibration()


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    found: dict[str, object] = {}
    yield found
    path = tmp_path_factory.getbasetemp() / "firmware-metrics.json"
    path.write_text(json.dumps(found, indent=1))
    print(f"\nfirmware metrics ({path}):\n" + json.dumps(found, indent=1))


def board(build: Path, log: Path, **kw) -> em.EmulatedBoard:
    return em.EmulatedBoard(build / "hexgait_sim", build / "avr" / "hexgait_bridge.elf", log,
                            **kw)


class Pc:
    """A minimal PC end on the pty: numbered frames out, the board's frames in."""

    def __init__(self, path: str) -> None:
        self.port = serial.Serial(path, 57600, timeout=0)
        self.port.reset_input_buffer()
        self.seq = 0
        self.decoder = p.FrameDecoder(accept=p.BOARD_TYPES)
        self.frames: list[p.Frame] = []

    def send(self, msg: p.Message, seq: int | None = None) -> int:
        s = self.seq if seq is None else seq
        self.port.write(p.encode_frame(msg, s))
        self.seq = (s + 1) & 0xFFFF
        return s

    def raw(self, data: bytes) -> None:
        self.port.write(data)

    def poll(self) -> list[p.Frame]:
        new = self.decoder.feed(self.port.read(65536))
        self.frames += new
        return new

    def reports(self) -> list[p.Report]:
        return [f.msg for f in self.frames if isinstance(f.msg, p.Report)]

    def wait(self, seconds: float, every: p.Message | None = None, period: float = 0.02
             ) -> None:
        """Sleep while reading; with `every`, send it each period (a PC's stream)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if every is not None:
                self.send(every)
            self.poll()
            time.sleep(period if every is not None else 0.005)

    def handshake(self) -> p.HelloAck:
        self.raw(b"\x00")
        for _ in range(5):
            seq = self.send(p.Hello(p.PROTOCOL_VERSION, 20))
            self.wait(0.3)
            acks = [f.msg for f in self.frames
                    if isinstance(f.msg, p.HelloAck) and f.msg.echo_seq == seq]
            if acks:
                return acks[-1]
        raise AssertionError("no HELLO_ACK")

    def close(self) -> None:
        self.port.close()


def last_report(pc: Pc) -> p.Report:
    pc.wait(0.1)
    return pc.reports()[-1]


# -- run-robot ----------------------------------------------------------------------------------


def armed_reports(emu: em.EmulatedBoard) -> int:
    """REPORTs the board has sent so far that say ARMED."""
    emu.sync()
    return sum(1 for _, f in em.read_tx(emu.log_dir)
               if isinstance(f.msg, p.Report) and f.msg.state == p.BoardState.ARMED)


def test_run_robot_walks_the_emulated_board(build, cal, tmp_path, metrics):
    log = tmp_path / "board"
    emu = board(build, log)
    pty = emu.start()
    emu.touch(0b111111)  # standing on six feet
    emu.adc(100)  # nothing in range
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # The emulator keeps real time only if the host gives it the CPU: on a busy CI host
    # (run-robot's start-up compiles its kernels) it can fall behind for a moment. The PC's
    # own timeouts get room for that, and the PC runs at a lower priority than the board.
    hardware = tmp_path / "hardware.yaml"
    hardware.write_text("link_timeout_s: 2.0\nhandshake_timeout_s: 1.0\nhandshake_tries: 5\n"
                        "arm_timeout_s: 3.0\n")
    cmd = [sys.executable, "-m", "hexgait.cli", "run-robot", "--port", pty, "--steps", "20",
           "--hardware", str(hardware), "--out", str(tmp_path / "runs")]
    started = time.monotonic()
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           env=env, cwd=ROOT, preexec_fn=lambda: os.nice(5))
    try:
        # once it has walked for a second, change the inputs: they must show in the reports
        deadline = time.monotonic() + 120
        while armed_reports(emu) < 50:
            assert run.poll() is None, run.communicate()[0]
            assert time.monotonic() < deadline, "run-robot never armed the board"
            time.sleep(0.25)
        touch_at = emu.touch(0b101010)
        adc_at = emu.adc(250)
        output, _ = run.communicate(timeout=150)
    finally:
        if run.poll() is None:
            run.kill()
        stop = emu.stop()
    wall = time.monotonic() - started
    assert run.returncode == 0, output
    assert "ran 20 recalls" in output and "disarmed to the safe stance: confirmed" in output

    (folder,) = (tmp_path / "runs").glob("run-robot-*")
    summary = json.loads((folder / "manifest.json").read_text())["summary"]
    assert summary["recall_steps"] == 20 and summary["ended_by"] == "completed"
    assert summary["disarmed_confirmed"] is True
    assert summary["decoder"]["bad"] == 0 and summary["board_rx_errors"] == 0

    with (folder / "sensors.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    touches = {r["touch"] for r in rows}
    adcs = {int(r["distance_adc"]) for r in rows}
    assert "111111" in touches and "010101" in touches, touches  # bit i = LEGS[i]
    assert 100 in adcs and 250 in adcs, adcs

    # the emulated time between an input change and its first report
    tx = em.read_tx(log)
    first_touch = next(c for c, f in tx if isinstance(f.msg, p.Report) and c > touch_at
                       and f.msg.touch == 0b101010)
    first_adc = next(c for c, f in tx if isinstance(f.msg, p.Report) and c > adc_at
                     and f.msg.distance_adc == 250)

    rx = em.read_rx(log)
    assert rx.stats.bad == 0
    changes = em.replay_targets(rx, cal)
    armed = [c.cycle for c in changes if c.kind == "ARM"]
    assert armed, "the board was never armed"
    check = em.check_pulses(em.read_pulses(log), changes, [int(v) for v in cal.safe_pulses_us],
                            76)
    poses = sum(1 for r in rx.frames if r.frame is not None and r.frame.type == p.MsgType.POSE)
    metrics["run_robot"] = {
        "recall_steps": summary["recall_steps"], "wall_s": round(wall, 2),
        "frames_to_board": len(rx.frames), "poses": poses,
        "pulses_checked": check.checked, "pulses_settled": check.settled,
        "max_pulse_error_us": round(check.max_error_us, 2),
        "worst_pulse": check.worst,
        "pose_to_pulse_end_ms_max": round(max(check.latencies_end_ms, default=0.0), 2),
        "touch_to_report_ms": round((first_touch - touch_at) / MS, 2),
        "adc_to_report_ms": round((first_adc - adc_at) / MS, 2),
        "emulator_max_lag_ms": float(stop.get("max_lag_ms", "nan")),
        "emulated_s": round(int(stop.get("cycles", 0)) / em.F_CPU, 2),
    }
    assert check.checked > 12 * 50 * 5  # every channel, every period of the walk
    assert check.max_error_us <= TOL_US, check.worst
    assert first_touch - touch_at < 50 * MS and first_adc - adc_at < 50 * MS


# -- pulses and latency -------------------------------------------------------------------------


def test_pulse_widths_and_latency(build, cal, tmp_path, metrics):
    """Relaxed free pulses before the ARM; then POSEs at random moments (each within the
    slew of the last, so its first pulse shows it whole) and a clamped one."""
    rng = random.Random(6)
    log = tmp_path / "board"
    lo, hi = (list(map(int, a)) for a in cal.pulse_limits_us)
    with board(build, log) as emu:
        pc = Pc(emu.pty)
        try:
            assert pc.handshake().calibration_crc == cal.crc
            pc.wait(0.2)
            pc.send(p.Arm(300))
            pc.wait(0.2, every=p.Heartbeat())
            pose = [int(v) for v in cal.safe_pulses_us]
            for _ in range(120):
                pose = [min(hi[i], max(lo[i], v + rng.choice((-1, 1)) * rng.randint(25, 70)))
                        for i, v in enumerate(pose)]
                pc.send(p.Pose(pose))
                pc.wait(rng.uniform(0.021, 0.045))
            clamped = [0, 65535, 500, 2500, 1049, 1951] * 2
            for _ in range(40):  # long enough to slew all the way
                pc.send(p.Pose(clamped))
                pc.wait(0.02)
            report = last_report(pc)
            assert report.state == p.BoardState.ARMED and report.flags & p.ReportFlag.CLAMPED
            pc.send(p.Disarm(p.DisarmMode.RELAX))
            pc.wait(0.2)
            assert last_report(pc).state == p.BoardState.RELAXED
        finally:
            pc.close()
    rx = em.read_rx(log)
    changes = em.replay_targets(rx, cal)
    pulses = em.read_pulses(log)
    check = em.check_pulses(pulses, changes, [int(v) for v in cal.safe_pulses_us], 76)
    assert check.max_error_us <= TOL_US, check.worst
    assert check.checked > 12 * 50 * 4

    arm = next(c.cycle for c in changes if c.kind == "ARM")
    # before the ARM: the KRS free pulse on every channel, every 20 ms
    for ch in range(12):
        before = [q for q in pulses[ch] if q.rise < arm - 30 * MS]
        assert len(before) >= 10
        assert all(abs(q.width_us - p.FREE_PULSE_US) <= 2 for q in before)
        gaps = [(b.rise - a.rise) / MS for a, b in itertools.pairwise(before)]
        assert all(abs(g - 20.0) < 0.05 for g in gaps), gaps
    # the clamped pose, settled on the pins
    end = changes[-1].cycle  # the DISARM
    for ch in range(12):
        last = [q for q in pulses[ch] if end - 100 * MS < q.rise < end - 5 * MS]
        assert last and all(abs(q.width_us - min(hi[ch], max(lo[ch], clamped[ch]))) <= TOL_US
                            for q in last)
    # relaxed again after DISARM(RELAX)
    assert all(abs(q.width_us - p.FREE_PULSE_US) <= 2
               for ch in range(12) for q in pulses[ch] if q.rise > end + 25 * MS)

    lat = sorted(check.latencies_end_ms)
    assert len(lat) > 12 * 100
    metrics["pulses"] = {
        "pulses_checked": check.checked, "max_pulse_error_us": round(check.max_error_us, 2),
        "mean_pulse_error_us": round(sum(check.errors_us) / len(check.errors_us), 3),
        "latency_samples": len(lat),
        "latency_to_pulse_end_ms": {"median": round(lat[len(lat) // 2], 2),
                                    "max": round(lat[-1], 2)},
        "latency_to_pulse_start_ms": {"max": round(max(check.latencies_rise_ms), 2)},
    }
    # a channel takes its new width at its next pulse: within one servo period (20 ms),
    # plus that pulse itself (at most 2.5 ms) and the frame's decoding
    assert lat[-1] <= 20.0 + 2.5 + 1.0


# -- watchdog -----------------------------------------------------------------------------------


def safe_train_end(pulses: dict[int, list[em.Pulse]], after: int, safe: list[int]) -> int:
    """The cycle by which every channel has sent a safe-stance pulse after `after`."""
    ends = []
    for ch, train in pulses.items():
        q = next(q for q in train if q.rise > after and abs(q.width_us - safe[ch]) <= TOL_US)
        ends.append(q.end)
    return max(ends)


def moved_train_end(pulses: dict[int, list[em.Pulse]], after: int, held: list[int]) -> int:
    """The cycle by which every channel has sent a pulse that left `held` towards the
    safe stance, after `after`."""
    return max(next(q for q in train if q.rise > after
                    and abs(q.width_us - held[ch]) > TOL_US).end
               for ch, train in pulses.items())


def last_valid(rx: em.RxLog, before: int | None = None) -> int:
    return max(r.cycle for r in rx.frames if r.frame is not None
               and (before is None or r.cycle < before))


def test_watchdog_safe_stance(build, cal, tmp_path, metrics):
    safe = [int(v) for v in cal.safe_pulses_us]
    near = [s + (50 if i % 2 else -50) for i, s in enumerate(safe)]  # one slew step away
    far = [s + 300 for s in safe]
    log = tmp_path / "board"
    marks = {}
    with board(build, log) as emu:
        pc = Pc(emu.pty)
        try:
            pc.handshake()
            # 1. armed near the safe stance; the PC goes silent
            pc.send(p.Arm(300))
            pc.wait(0.3, every=p.Pose(near))
            marks["silent1"] = emu.cycle()
            pc.wait(0.8)
            r = last_report(pc)
            assert r.state == p.BoardState.SAFE_STANCE and r.flags & p.ReportFlag.WATCHDOG
            # 2. poses and heartbeats do not re-arm it
            marks["ignored"] = emu.cycle()
            pc.wait(0.3, every=p.Pose(far))
            pc.wait(0.1, every=p.Heartbeat())
            r = last_report(pc)
            assert r.state == p.BoardState.SAFE_STANCE and r.flags & p.ReportFlag.WATCHDOG
            marks["rearm"] = emu.cycle()
            # 3. an ARM does; far from the safe stance this time, then silence
            pc.send(p.Arm(0))  # 0: the default, 300 ms
            pc.wait(0.5, every=p.Pose(far))
            r = last_report(pc)
            assert r.state == p.BoardState.ARMED and not r.flags & p.ReportFlag.WATCHDOG
            marks["silent2"] = emu.cycle()
            pc.wait(0.8)
            assert last_report(pc).state == p.BoardState.SAFE_STANCE
            # 4. another watchdog period: 150 ms
            pc.send(p.Arm(150))
            pc.wait(0.3, every=p.Pose(near))
            marks["silent3"] = emu.cycle()
            pc.wait(0.5)
            assert last_report(pc).state == p.BoardState.SAFE_STANCE
        finally:
            pc.close()
    rx = em.read_rx(log)
    pulses = em.read_pulses(log)

    t1 = last_valid(rx, marks["ignored"])
    safe1 = safe_train_end(pulses, t1, safe)
    # the pose was held up to the trip: the watchdog did not fire long before 300 ms
    held_until = min(max(q.end for q in train if q.rise < safe1 - 20 * MS
                         and abs(q.width_us - near[ch]) <= TOL_US)
                     for ch, train in pulses.items())
    # ignored while tripped: the pins stayed at the safe stance
    for ch, train in pulses.items():
        assert all(abs(q.width_us - safe[ch]) <= TOL_US for q in train
                   if marks["ignored"] < q.rise < marks["rearm"])
    arm150 = next(r.cycle for r in rx.frames if r.frame is not None
                  and isinstance(r.frame.msg, p.Arm) and r.frame.msg.watchdog_ms == 150)
    t2 = last_valid(rx, arm150)
    moved2 = moved_train_end(pulses, t2, far)
    safe2 = safe_train_end(pulses, t2, safe)
    t3 = last_valid(rx)
    safe3 = safe_train_end(pulses, t3, safe)
    result = {
        "watchdog_300ms": {"last_frame_to_safe_stance_ms": round((safe1 - t1) / MS, 2),
                           "pose_held_for_ms": round((held_until - t1) / MS, 2)},
        "watchdog_300ms_far": {"last_frame_to_first_move_ms": round((moved2 - t2) / MS, 2),
                               "last_frame_to_safe_stance_ms": round((safe2 - t2) / MS, 2)},
        "watchdog_150ms": {"last_frame_to_safe_stance_ms": round((safe3 - t3) / MS, 2)},
    }
    metrics["watchdog"] = result
    assert safe1 - t1 <= 300 * MS
    assert held_until - t1 >= 200 * MS  # it did not trip at the first missing frame
    assert moved2 - t2 <= 300 * MS
    # 300 us away: four slew steps of 76 us, one per period, and the watchdog trips earlier
    # by them (its reach), so the safe stance is on the pins by the deadline from here too
    assert safe2 - t2 <= 300 * MS
    assert safe2 - moved2 >= 2.5 * 20 * MS  # the slew took its 3 more periods: not one jump
    assert safe3 - t3 <= 150 * MS


# -- garbage ------------------------------------------------------------------------------------


def test_garbage_never_wedges_it(build, cal, tmp_path, metrics):
    rng = random.Random(42)
    log = tmp_path / "board"
    with board(build, log) as emu:
        pc = Pc(emu.pty)
        try:
            pc.handshake()
            pc.send(p.Arm(300))
            pose = [int(v) for v in cal.safe_pulses_us]
            for _ in range(150):
                kind = rng.randrange(6)
                if kind == 0:
                    pc.raw(bytes(rng.randrange(256) for _ in range(rng.randint(1, 40))))
                elif kind == 1:  # a long run without a delimiter
                    pc.raw(bytes(rng.randrange(1, 256) for _ in range(rng.randint(65, 300))))
                elif kind == 2:  # a frame with a bit flipped
                    data = bytearray(p.encode_frame(p.Pose(pose), pc.seq))
                    pc.seq += 1
                    data[rng.randrange(len(data) - 1)] ^= 1 << rng.randrange(8)
                    pc.raw(bytes(data))
                elif kind == 3:  # a frame cut short
                    data = p.encode_frame(p.Pose(pose), pc.seq)
                    pc.seq += 1
                    pc.raw(data[:rng.randrange(1, len(data) - 1)])
                elif kind == 4:  # zeros
                    pc.raw(b"\x00" * rng.randint(1, 5))
                if rng.random() < 0.7:
                    pc.raw(b"\x00")  # as after a lost frame, the next delimiter resyncs
                pose = [v + rng.randint(-5, 5) for v in pose]
                pc.send(p.Pose(pose))
                pc.wait(0.02)
            # a burst at the full line rate: 4 KiB of noise at once
            pc.raw(bytes(rng.randrange(256) for _ in range(4096)))
            pc.wait(1.0)
            # not wedged: a new session, and poses move the pins again
            ack = pc.handshake()
            assert ack.servo_count == 12
            pc.send(p.Arm(300))
            final = [1300 + 30 * i for i in range(12)]
            pc.wait(0.5, every=p.Pose(final))
            r = last_report(pc)
            assert r.state == p.BoardState.ARMED and r.rx_errors > 0
        finally:
            pc.close()
        stop = emu.stop()
    assert stop.get("state") != "1"  # simavr's cpu_Crashed is not 2 (running/done)
    rx = em.read_rx(log)
    # the board counted exactly the bad frames of the bytes that reached it
    assert r.rx_errors == min(rx.stats.bad, 0xFFFF)
    pulses = em.read_pulses(log)
    end = rx.frames[-1].cycle
    for ch in range(12):
        tail = [q for q in pulses[ch] if end - 150 * MS < q.rise < end]
        assert tail and all(abs(q.width_us - final[ch]) <= TOL_US for q in tail)
    metrics["garbage"] = {"bytes_to_board": rx.bytes, "bad_frames": rx.stats.bad,
                          "board_rx_errors": r.rx_errors,
                          "valid_frames": sum(1 for f in rx.frames if f.frame is not None)}


# -- build options ------------------------------------------------------------------------------


def test_build_options_uart0_and_no_relaxed_pulses(build, cal, tmp_path_factory, tmp_path,
                                                    metrics):
    """Built with LINK_SERIAL=0 the firmware talks on Serial (USART0, the USB pins); with
    RELAXED_PULSE_US=0 it sends no pulse at all until it is armed."""
    out = tmp_path_factory.mktemp("firmware-options")
    em.build(out, "firmware", link_serial=0, relaxed_pulse_us=0)
    log = tmp_path / "board"
    emu = em.EmulatedBoard(build / "hexgait_sim", out / "avr" / "hexgait_bridge.elf", log,
                           uart=0)
    with emu:
        pc = Pc(emu.pty)
        try:
            assert pc.handshake().protocol_version == p.PROTOCOL_VERSION
            pc.wait(0.3)
            assert pc.reports() and pc.reports()[-1].state == p.BoardState.RELAXED
            pc.send(p.Arm(300))
            pc.wait(0.3, every=p.Heartbeat())
            assert last_report(pc).state == p.BoardState.ARMED
        finally:
            pc.close()
    rx = em.read_rx(log)
    arm = next(r.cycle for r in rx.frames if r.frame is not None
               and isinstance(r.frame.msg, p.Arm))
    pulses = em.read_pulses(log)
    safe = [int(v) for v in cal.safe_pulses_us]
    for ch in range(12):
        assert all(q.rise > arm for q in pulses.get(ch, [])), "a pulse before the ARM"
        armed = [q for q in pulses.get(ch, []) if q.rise > arm]
        assert len(armed) >= 10 and all(abs(q.width_us - safe[ch]) <= TOL_US for q in armed)
        gaps = [(b.rise - a.rise) / MS for a, b in itertools.pairwise(armed)]
        assert all(abs(g - 20.0) < 0.05 for g in gaps), gaps
    sizes = {"default": em.avr_size(build / "avr" / "hexgait_bridge.elf"),
             "uart0_no_relaxed_pulses": em.avr_size(out / "avr" / "hexgait_bridge.elf")}
    metrics["size_bytes"] = sizes
    assert sizes["default"]["flash"] < 256 * 1024 - 8 * 1024  # below the bootloader
    assert sizes["default"]["ram"] < 8 * 1024 - 2 * 1024  # leaves room for the stack


def test_servo_jog_for_calibration(build, cal, tmp_path):
    """scripts/servo_jog.py (the calibration procedure's tool) moves one servo, holds the
    others at the safe stance, and leaves the board disarmed to the safe stance."""
    log = tmp_path / "board"
    with board(build, log) as emu:
        done = subprocess.run([sys.executable, str(ROOT / "scripts" / "servo_jog.py"), "--port",
                               emu.pty, "--joint", "R2_lift", "--us", "1720", "--hold", "0.8"],
                              capture_output=True, text=True, timeout=60, cwd=ROOT)
        time.sleep(0.2)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "disarmed: safe stance" in done.stdout
    pulses = em.read_pulses(log)
    rx = em.read_rx(log)
    disarm = next(r.cycle for r in rx.frames if r.frame is not None
                  and isinstance(r.frame.msg, p.Disarm))
    ch = 9  # R2_lift
    held = [q for q in pulses[ch] if disarm - 200 * MS < q.rise < disarm]
    assert held and all(abs(q.width_us - 1720) <= TOL_US for q in held)
    for other in range(12):
        if other != ch:
            assert all(abs(q.width_us - 1500) <= TOL_US for q in pulses[other]
                       if disarm - 500 * MS < q.rise < disarm)
    after = [q for q in pulses[ch] if q.rise > disarm + 150 * MS]
    assert after and all(abs(q.width_us - 1500) <= TOL_US for q in after)
