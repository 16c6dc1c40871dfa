"""The emulated board's pty bridge (firmware/harness/hexgait_sim.c) delivers every byte the PC
writes, however fast it writes them.

simavr 1.6's stock bridge (libsimavrparts' uart_pty) stopped moving PC-to-board bytes once
its 512-byte buffer filled while the board was silent: its thread went back to select() on
a timeout before moving the rest of the buffer, and only a byte from the board woke it. The
firmware then looked wedged. Here: a HELLO (reports once a second, so the board stays silent
after its HELLO_ACK) and 600 HEARTBEATs, written to the pty in 512-byte bursts, all at once.
At the link's byte rate they take ~0.75 s of emulated time, so by the board's first REPORT
(1 s after the HELLO) the firmware must have received every byte and every frame: counted
by the harness's UART log (rx.csv: the bytes the emulated UART raised a receive interrupt
for) and by the firmware itself (the REPORT's last_rx_seq and rx_errors). The bytes still
enter the UART no faster than the link's byte rate, as on a wire."""

from __future__ import annotations

import csv
import itertools
import sys
import time
from pathlib import Path

import serial

# the one place this file names the protocol module (it may move to hexgait.hardware.protocol)
from hexgait.hardware import protocol as p

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware" / "harness"))
import emulator as em  # noqa: E402

HEARTBEATS = 600
BURST = 512
BYTE_CYCLES = em.F_CPU * 10 // 57600  # the harness's pace: the link's baud (hexgait_config.h)
REPORT_PERIOD_MS = 1000  # the longest: the board is silent between its HELLO_ACK and REPORT


def rx_log(log_dir: Path) -> list[tuple[int, int]]:
    """(fed, delivered) cycles of each byte put on the firmware's RX line (rx.csv)."""
    with (log_dir / "rx.csv").open() as handle:
        return [(int(row["fed"]), int(row["delivered"])) for row in csv.DictReader(handle)]


def test_burst_of_frames_reaches_the_firmware(build, tmp_path):
    data = b"\x00" + p.encode_frame(p.Hello(p.PROTOCOL_VERSION, REPORT_PERIOD_MS), 0)
    data += b"".join(p.encode_frame(p.Heartbeat(), seq) for seq in range(1, HEARTBEATS + 1))
    log = tmp_path / "board"
    emu = em.EmulatedBoard(build / "hexgait_sim", build / "avr" / "hexgait_bridge.elf", log)
    with emu:
        port = serial.Serial(emu.pty, 57600, timeout=0)
        try:
            port.reset_input_buffer()
            started = time.monotonic()
            for at in range(0, len(data), BURST):
                port.write(data[at:at + BURST])
                port.flush()
            decoder = p.FrameDecoder(accept=p.BOARD_TYPES)
            frames: list[p.Frame] = []
            deadline = time.monotonic() + 5.0
            while not any(isinstance(f.msg, p.Report) for f in frames):
                assert time.monotonic() < deadline, f"no REPORT; got {frames}"
                frames += decoder.feed(port.read(65536))
                time.sleep(0.005)
            wall = time.monotonic() - started
        finally:
            port.close()
        emu.sync()
        stop = emu.stop()
    tx = em.read_tx(log)
    report_at, report = next((c, f.msg) for c, f in tx if isinstance(f.msg, p.Report))
    fed = rx_log(log)
    received = sum(1 for _, delivered in fed if delivered <= report_at)
    # no faster than a wire: one byte (10 bits) per byte time at the link's baud
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(fed)]
    rx = em.read_rx(log)
    valid = [r for r in rx.frames if r.frame is not None and r.cycle <= report_at]
    print(f"\nburst: {len(data)} bytes ({HEARTBEATS + 1} frames) sent; by the first REPORT "
          f"({report_at / em.F_CPU:.3f} s emulated, {wall:.2f} s wall) the ELF received "
          f"{received} bytes, {len(valid)} valid frames; REPORT last_rx_seq="
          f"{report.last_rx_seq} rx_errors={report.rx_errors}; in all {rx.bytes} bytes, "
          f"fed {min(gaps)}-{max(gaps)} cycles apart, the last at "
          f"{fed[-1][0] / em.F_CPU:.3f} s")
    assert any(isinstance(f.msg, p.HelloAck) for f in frames)
    assert received == len(data), f"{received} of {len(data)} bytes reached the firmware"
    assert len(valid) == HEARTBEATS + 1 and rx.stats.bad == 0
    assert report.last_rx_seq == HEARTBEATS and report.rx_errors == 0
    assert min(gaps) >= BYTE_CYCLES - 16
    # the harness's own count: every byte read from the pty went into the UART
    assert int(stop["pty_in"]) == int(stop["uart_in"]) == len(data), stop
