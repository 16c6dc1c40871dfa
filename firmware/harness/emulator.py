"""Drive the emulated board (hexgait_sim: the firmware ELF on simavr) from Python, and read
its logs. Used by tests/test_firmware_emulated.py; also a command line for rehearsing:

    make -C firmware                                     # firmware, harness, host library
    python firmware/harness/emulator.py                  # prints the pty; Ctrl-C stops
    hexgait run-robot --port <that pty>                  # in another terminal

All times in the logs are emulated: CPU cycles of the 16 MHz ATmega2560.
"""

from __future__ import annotations

import argparse
import bisect
import contextlib
import csv
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIRMWARE = HERE.parent
ROOT = FIRMWARE.parent
sys.path.insert(0, str(ROOT))

from hexgait.hardware import protocol as p  # noqa: E402

F_CPU = 16_000_000
DEFAULT_BUILD = FIRMWARE / "build"
TOOLS = {"avr-gcc": "gcc-avr", "avr-size": "binutils-avr", "pkg-config": "pkg-config"}
FILES = {"/usr/share/arduino/Arduino.mk": "arduino-mk",
         "/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h": "arduino-core-avr",
         "/usr/lib/avr/include/avr/io.h": "avr-libc",
         "/usr/include/simavr/sim_avr.h": "libsimavr-dev"}


def missing_tools() -> list[str]:
    """Debian packages the firmware build and the emulator need that are not installed."""
    out = [pkg for tool, pkg in TOOLS.items() if shutil.which(tool) is None]
    out += [pkg for path, pkg in FILES.items() if not Path(path).exists()]
    if shutil.which("pkg-config") and subprocess.run(
            ["pkg-config", "--exists", "simavr"]).returncode != 0:
        out.append("libsimavr-dev")
    return sorted(set(out))


def build(build_dir: Path, *targets: str, link_serial: int | None = None,
          relaxed_pulse_us: int | None = None, timeout: float = 600.0) -> None:
    """make -C firmware TARGETS BUILD=build_dir; raises with make's output on failure."""
    cmd = ["make", "-C", str(FIRMWARE), f"BUILD={build_dir}", *targets]
    if link_serial is not None:
        cmd.append(f"LINK_SERIAL={link_serial}")
    if relaxed_pulse_us is not None:
        cmd.append(f"RELAXED_PULSE_US={relaxed_pulse_us}")
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stdout[-4000:]}\n"
                           f"{done.stderr[-4000:]}")


def avr_size(elf: Path) -> dict[str, int]:
    """Flash (.text + .data) and static RAM (.data + .bss) of the firmware, in bytes."""
    done = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True,
                          check=True)
    sections = {}
    for line in done.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sections[parts[0]] = int(parts[1])
    return {"flash": sections.get(".text", 0) + sections.get(".data", 0),
            "ram": sections.get(".data", 0) + sections.get(".bss", 0) +
            sections.get(".noinit", 0)}


class EmulatedBoard:
    """One run of hexgait_sim: start() returns the pty to open as the robot's port."""

    def __init__(self, harness: Path, elf: Path, log_dir: Path, uart: int = 1,
                 speed: float = 1.0, link: Path | None = None) -> None:
        self.cmd = [str(harness), str(elf), "--uart", str(uart), "--log", str(log_dir),
                    "--speed", str(speed)]
        if link is not None:
            self.cmd += ["--link", str(link)]
        self.log_dir = Path(log_dir)
        self.proc: subprocess.Popen[str] | None = None
        self.pty = ""
        self.exit_line = ""
        self.output: list[str] = []
        self._answers: queue.Queue[str] = queue.Queue()

    def start(self, timeout: float = 10.0) -> str:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        # its own session: a Ctrl-C reaches this process, which then stops it cleanly
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1,
                                     start_new_session=True)
        threading.Thread(target=self._read, daemon=True).start()
        line = self._answer("pty", timeout)
        self.pty = line.split()[1]
        return self.pty

    def _read(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.output.append(line)
            if line.startswith("@ "):
                self._answers.put(line[2:])

    def _answer(self, kind: str, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"hexgait_sim: no '{kind}' answer; output:\n"
                                   + "\n".join(self.output[-20:]))
            try:
                line = self._answers.get(timeout=left)
            except queue.Empty:
                continue
            if line.startswith("exit"):
                self.exit_line = line
            if line.startswith(kind):
                return line
            if line.startswith(("error", "exit")):
                raise RuntimeError(f"hexgait_sim: {line}")

    def command(self, text: str, timeout: float = 5.0) -> int:
        """Send a command; returns the emulated cycle at which it took effect."""
        assert self.proc is not None and self.proc.stdin is not None
        self.proc.stdin.write(text + "\n")
        self.proc.stdin.flush()
        return int(self._answer(text.split()[0], timeout).split()[1])

    def touch(self, mask: int) -> int:
        return self.command(f"touch {mask}")

    def adc(self, value: int) -> int:
        return self.command(f"adc {value}")

    def cycle(self) -> int:
        return self.command("time")

    def sync(self) -> int:
        return self.command("sync")

    def stop(self, timeout: float = 10.0) -> dict[str, str]:
        """Stop the emulator; returns the fields of its exit line (cycles, max_lag_ms...)."""
        if self.proc is None:
            return {}
        with contextlib.suppress(BrokenPipeError, OSError, ValueError):
            self.proc.stdin.write("quit\n")  # type: ignore[union-attr]
            self.proc.stdin.flush()  # type: ignore[union-attr]
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout)
        time.sleep(0.05)
        if not self.exit_line:
            self.exit_line = next((ln[2:] for ln in reversed(self.output)
                                   if ln.startswith("@ exit")), "")
        self.proc = None
        return dict(kv.split("=", 1) for kv in self.exit_line.split()[1:] if "=" in kv)

    def __enter__(self) -> EmulatedBoard:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


# -- logs -------------------------------------------------------------------------------------


@dataclass
class Pulse:
    ch: int
    rise: int  # cycle
    width: int  # cycles

    @property
    def width_us(self) -> float:
        return self.width * 1e6 / F_CPU

    @property
    def end(self) -> int:
        return self.rise + self.width


def read_pulses(log_dir: Path) -> dict[int, list[Pulse]]:
    out: dict[int, list[Pulse]] = {}
    with (Path(log_dir) / "pulses.csv").open() as handle:
        for row in csv.DictReader(handle):
            pulse = Pulse(int(row["ch"]), int(row["rise"]), int(row["width"]))
            out.setdefault(pulse.ch, []).append(pulse)
    return out


@dataclass
class Received:
    """A frame the firmware received: the cycle its last byte (the delimiter) reached the
    UART, and the frame as the reference decoder reads it (None: a bad frame)."""

    cycle: int
    frame: p.Frame | None
    reason: str = ""


@dataclass
class RxLog:
    frames: list[Received] = field(default_factory=list)
    stats: p.DecodeStats = field(default_factory=p.DecodeStats)
    bytes: int = 0


def read_rx(log_dir: Path) -> RxLog:
    """The bytes that reached the firmware's UART (rx.csv), decoded by hexgait.hardware.protocol as
    the board must decode them."""
    log = RxLog()
    bad: list[str] = []
    decoder = p.FrameDecoder(accept=p.PC_TYPES, on_bad=lambda reason, raw: bad.append(reason))
    with (Path(log_dir) / "rx.csv").open() as handle:
        for row in csv.DictReader(handle):
            log.bytes += 1
            cycle = int(row["delivered"])
            for frame in decoder.feed(bytes([int(row["byte"])])):
                log.frames.append(Received(cycle, frame))
            while bad:
                log.frames.append(Received(cycle, None, bad.pop(0)))
    log.stats = decoder.stats
    return log


def read_tx(log_dir: Path) -> list[tuple[int, p.Frame]]:
    """Frames the firmware sent, with the cycle of their last byte."""
    decoder = p.FrameDecoder(accept=p.BOARD_TYPES)
    out = []
    with (Path(log_dir) / "tx.csv").open() as handle:
        for row in csv.DictReader(handle):
            for frame in decoder.feed(bytes([int(row["byte"])])):
                out.append((int(row["cycle"]), frame))
    return out


def first_at_or_after(pulses: list[Pulse], cycle: int) -> int:
    """Index of the first pulse rising at or after `cycle`."""
    return bisect.bisect_left([q.rise for q in pulses], cycle)


# -- what the pins should show ------------------------------------------------------------------


@dataclass(frozen=True)
class Targets:
    """The board's servo targets after a received frame (hexgait.hardware.virtual.board.VirtualBoard
    replaying the frames), from the cycle the frame's last byte arrived."""

    cycle: int
    targets: tuple[int, ...] | None  # None: relaxed (free pulses)
    seq: int = -1
    kind: str = "power-up"


def replay_targets(rx: RxLog, calibration) -> list[Targets]:
    """The target changes the received frames cause, as the reference board makes them
    (the watchdog is not replayed: tests that trip it look at the pins themselves)."""
    from hexgait.hardware.virtual.board import VirtualBoard

    board = VirtualBoard(calibration)
    out = [Targets(0, None)]
    for r in rx.frames:
        if r.frame is None:
            continue
        board.receive(p.encode_frame(r.frame.msg, r.frame.seq), r.cycle * 1000 // F_CPU)
        now = None if board.relaxed else tuple(int(v) for v in board.targets_us)
        if now != out[-1].targets:
            out.append(Targets(r.cycle, now, r.frame.seq, r.frame.type.name))
    return out


@dataclass
class PulseCheck:
    """Every pulse against the board's model: slew from the last output towards the target
    in effect when its width was computed (the ambiguous case, a frame that arrived just
    before the pulse, takes whichever of the two candidates the pulse matches)."""

    checked: int = 0
    max_error_us: float = 0.0
    errors_us: list[float] = field(default_factory=list)
    worst: tuple[int, int, float, float] | None = None  # ch, rise, width, expected
    settled: int = 0  # pulses at their target (not slewing)
    settled_max_error_us: float = 0.0
    # per target change and channel: from the frame's last byte to the end (the rise) of
    # the first pulse that shows it
    latencies_end_ms: list[float] = field(default_factory=list)
    latencies_rise_ms: list[float] = field(default_factory=list)


def check_pulses(pulses: dict[int, list[Pulse]], changes: list[Targets], safe_us: list[int],
                 slew_us: int, free_us: int = p.FREE_PULSE_US, since: int = 0,
                 until: int | None = None, window_ms: float = 5.0) -> PulseCheck:
    """`changes` from replay_targets; pulses rising in [since, until) are checked."""
    result = PulseCheck()
    window = int(window_ms * F_CPU / 1000)
    arrivals = [c.cycle for c in changes]
    for ch, train in sorted(pulses.items()):
        out: int | None = None  # the output before this pulse; None: relaxed
        used = 0  # index of the change the last pulse showed

        def width(k: int, base: int, ch: int = ch) -> float:
            t = changes[k].targets
            return free_us if t is None else base + max(-slew_us, min(slew_us, t[ch] - base))

        for q in train:
            base = safe_us[ch] if out is None else out
            definite = bisect.bisect_left(arrivals, q.rise - window) - 1
            last = bisect.bisect_left(arrivals, q.rise) - 1
            options = range(max(definite, used), last + 1)
            # the nearest candidate; of equal ones (a slew step can make two targets give the
            # same width) the newest
            k = min(options, key=lambda j: (round(abs(q.width_us - width(j, base)), 1), -j))
            expected = width(k, base)
            error = abs(q.width_us - expected)
            if k > used and all(abs(width(j, base) - expected) > 20 for j in options if j != k):
                # the first pulse to show change k, where no other target explains it
                result.latencies_end_ms.append((q.end - changes[k].cycle) * 1000 / F_CPU)
                result.latencies_rise_ms.append((q.rise - changes[k].cycle) * 1000 / F_CPU)
            used = k
            t = changes[k].targets
            out = None if t is None else int(expected)
            if q.rise < since or (until is not None and q.rise >= until):
                continue
            result.checked += 1
            result.errors_us.append(error)
            if error >= result.max_error_us:
                result.max_error_us = error
                result.worst = (ch, q.rise, q.width_us, expected)
            if t is not None and out == t[ch]:
                result.settled += 1
                result.settled_max_error_us = max(result.settled_max_error_us, error)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description="Run the firmware on an emulated "
                                                 "ATmega2560 behind a pty.")
    parser.add_argument("--build", type=Path, default=DEFAULT_BUILD,
                        help="make -C firmware BUILD=... output (default firmware/build)")
    parser.add_argument("--uart", type=int, default=1)
    parser.add_argument("--log", type=Path, default=Path("results/emulated-board"))
    parser.add_argument("--link", type=Path, default=None, help="symlink to the pty")
    parser.add_argument("--speed", type=float, default=1.0)
    args = parser.parse_args()
    harness, elf = args.build / "hexgait_sim", args.build / "avr" / "hexgait_bridge.elf"
    if not harness.exists() or not elf.exists():
        sys.exit(f"build first: make -C firmware BUILD={args.build}")
    board = EmulatedBoard(harness, elf, args.log, args.uart, args.speed, args.link)
    print(f"emulated board on {board.start()} (logs in {args.log}); Ctrl-C stops",
          flush=True)
    try:
        while board.proc is not None and board.proc.poll() is None:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    print(board.stop())


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
