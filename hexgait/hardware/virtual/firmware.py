"""`FirmwareBoard`: the robot's own firmware in the loop. The ELF that would be flashed runs
on simavr's ATmega2560 (firmware/harness/hexgait_sim.c in `--lockstep` mode) as the `Board`
of a `VirtualRobot`, in place of the Python model `VirtualBoard`:

- emulated time is locked to the body's: each body step (a control chunk, 10 ms at the
  defaults) the emulator runs exactly the cycles of that step (16 MHz: 160 000) with the
  inputs the body had at its start, while the body runs the same step with the pulses that
  were on the pins at its start (a one-step exchange both ways, as `VirtualBoard` has);
- the 12 servo pulses measured on the firmware's pins (the last complete pulse of each
  channel, to the cycle) are the servo targets, through the inverse calibration
  (`SimBody.set_pulses`); a channel sending the 50 us free pulse holds its last position;
- the body's touch switches drive the touch pins (the firmware debounces them), the
  GP2Y0A21YK's output voltage (`SimBody.read_inputs`) is put on the ADC pin (the firmware
  samples and filters it);
- the bytes of the radio UART come and go through the emulator's standard input and output,
  fed into the UART at the link's byte rate; `VirtualRobot` puts them on the pty.

What the board does is seen from outside, as the PC would see it: its state from its
REPORTs, its events from the frames as they reached its UART (the emulator says at which
cycle each frame's delimiter arrived) and the state changes it reported. The emulator logs
every pulse and UART byte in `log_dir` (pulses.csv, rx.csv, tx.csv, events.csv: cycles at
16 MHz, firmware/harness/emulator.py reads them)."""

from __future__ import annotations

import contextlib
import subprocess
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import Calibration
from hexgait.names import JOINTS

F_CPU = 16_000_000
#: a pulse narrower than this is the free pulse of a relaxed channel, not a position
POSITION_MIN_US = 300.0
#: the emulated ADC's reference (the harness sets AVCC = AREF = 5000 mV)
AVCC_MV = 5000
EM_AVR = 83  # the ELF header's e_machine of an AVR program
#: bytes handed to the emulator's UART queue at most (it holds 65536), per `rx` command
RX_QUEUE_BYTES, RX_CHUNK_BYTES = 16384, 2048


class FirmwareError(RuntimeError):
    """The emulated board cannot start, or stopped (a one-line message)."""


def default_build_dir() -> Path:
    """firmware/build of the checkout (`make -C firmware` writes it)."""
    return Path(__file__).resolve().parents[3] / "firmware" / "build"


def firmware_files(elf: Path | None = None, harness: Path | None = None
                   ) -> tuple[Path, Path]:
    """The ELF and the emulator (default: firmware/build/avr/hexgait_bridge.elf and
    firmware/build/hexgait_sim); FirmwareError naming the missing one and the option that
    gives it."""
    build = default_build_dir()
    elf = Path(elf) if elf is not None else build / "avr" / "hexgait_bridge.elf"
    harness = Path(harness) if harness is not None else build / "hexgait_sim"
    for path, option in ((elf, "--elf"), (harness, "--harness")):
        if not path.is_file():
            raise FirmwareError(f"{option} {path}: no such file (build it: make -C firmware; "
                                "docs/hardware.md section 2)")
    with elf.open("rb") as handle:
        head = handle.read(20)
    if head[:4] != b"\x7fELF":
        raise FirmwareError(f"--elf {elf}: not an ELF file")
    machine = int.from_bytes(head[18:20], "little" if head[5:6] == b"\x01" else "big")
    if machine != EM_AVR:
        raise FirmwareError(f"--elf {elf}: an ELF for another machine (e_machine {machine}), "
                            "not for the AVR")
    return elf, harness


class Emulator:
    """One `hexgait_sim --lockstep` process: commands in, answers out."""

    def __init__(self, harness: Path, elf: Path, log_dir: Path | None, uart: int = 1) -> None:
        cmd = [str(harness), str(elf), "--lockstep", "--uart", str(uart)]
        if log_dir is not None:
            Path(log_dir).mkdir(parents=True, exist_ok=True)
            cmd += ["--log", str(log_dir)]
        try:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE, text=True, bufsize=1 << 16)
        except OSError as exc:
            raise FirmwareError(f"--harness {harness}: cannot run it ({exc.strerror or exc})"
                                ) from None
        self.wall_s = 0.0  # spent waiting for the emulator
        self.exit: dict[str, str] = {}
        self.output: list[str] = []  # anything but answers (simavr's own lines)
        self._answer("pty")

    @property
    def _stdin(self) -> IO[str]:
        assert self.proc.stdin is not None
        return self.proc.stdin

    def _answer(self, kind: str) -> str:
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            if not line:
                self.proc.wait(5)
                err = (self.proc.stderr.read() if self.proc.stderr else "").strip()
                tail = (err or " ".join(self.output[-3:])).splitlines()[-1:] or [""]
                code = self.proc.returncode
                how = f"killed by signal {-code}" if code < 0 else f"exit {code}"
                raise FirmwareError(f"the emulated board stopped ({how})"
                                    + (f": {tail[0]}" if tail[0] else ""))
            if not line.startswith("@ "):
                self.output.append(line.rstrip("\n"))
                continue
            if line.startswith("@ error"):
                raise FirmwareError(f"the emulated board: {line[2:].strip()}")
            if line.startswith(f"@ {kind}"):
                return line[2:].rstrip("\n")

    def run(self, commands: list[str]) -> str:
        """Send the commands (the last one a `run`); returns the `run` answer."""
        t = time.perf_counter()
        try:
            self._stdin.write("".join(c + "\n" for c in commands))
            self._stdin.flush()
        except (BrokenPipeError, OSError):
            self._answer("never")  # raises with the reason
        for c in commands[:-1]:
            self._answer(c.split(" ", 1)[0])
        answer = self._answer("run")
        self.wall_s += time.perf_counter() - t
        return answer

    def close(self) -> dict[str, str]:
        if self.proc.poll() is None:
            with contextlib.suppress(BrokenPipeError, OSError):
                self._stdin.write("quit\n")
                self._stdin.flush()
            try:
                out, _ = self.proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                out, _ = self.proc.communicate()
            for line in out.splitlines():
                if line.startswith("@ exit"):
                    self.exit = dict(kv.split("=", 1) for kv in line.split()[2:] if "=" in kv)
        return self.exit


@dataclass
class _Fed:
    """A frame (or a bad one, or an empty one) fed to the UART, until its delimiter
    arrives."""

    frame: p.Frame | None
    bad: bool = False


@dataclass
class FirmwareBoard:
    """The firmware ELF on an emulated ATmega2560 as the `Board` of a `VirtualRobot`
    (module docstring). `start` it; `close` it (the run's logs are flushed then)."""

    calibration: Calibration
    emulator: Emulator
    log_dir: Path | None = None
    outputs_us: np.ndarray | None = None
    sessions_ended: int = 0
    events: list[tuple[int, str, str]] = field(default_factory=list)
    state: p.BoardState = p.BoardState.RELAXED
    flags: int = 0
    rx_errors: int = 0
    frames_sent: int = 0
    steps: int = 0
    cycle: int = 0
    report: p.Report | None = None
    decoder: p.FrameDecoder = field(default_factory=lambda: p.FrameDecoder(accept=p.PC_TYPES))
    _tx_decoder: p.FrameDecoder = field(
        default_factory=lambda: p.FrameDecoder(accept=p.BOARD_TYPES))
    _pending: bytearray = field(default_factory=bytearray)
    _partial: bytearray = field(default_factory=bytearray)
    _fed: deque[_Fed] = field(default_factory=deque)
    _positions: np.ndarray = field(default_factory=lambda: np.full(len(JOINTS), np.nan))
    _queued: int = 0  # bytes waiting in the emulator's queue after the last step
    _touch: int | None = None
    _mv: int | None = None
    _first_arm_ms: float | None = None
    _arms: list[float] = field(default_factory=list)  # arrivals of valid ARMs (board ms)
    _disarms: list[float] = field(default_factory=list)  # and of valid DISARMs
    _hellos: dict[int, tuple[float, p.Hello]] = field(default_factory=dict)
    _armed_at: float = 0.0
    _closed: bool = False

    @classmethod
    def start(cls, calibration: Calibration, elf: Path | None = None,
              harness: Path | None = None, log_dir: Path | None = None,
              uart: int | None = None) -> FirmwareBoard:
        """Power the emulated board up (at body time 0). `uart`: the radio's UART the ELF
        was built for (default the calibration's board.yaml `link_uart`)."""
        elf, harness = firmware_files(elf, harness)
        emulator = Emulator(harness, elf, log_dir,
                            calibration.board.link_uart if uart is None else uart)
        return cls(calibration, emulator, log_dir)

    # -- the Board seam ----------------------------------------------------------------
    @property
    def first_arm_ms(self) -> float | None:
        return self._first_arm_ms

    def receive(self, data: bytes, now_ms: int) -> bytes:
        """Queued for the UART; it reaches it from the current cycle on, at the byte rate."""
        self._pending += data
        return b""

    def step(self, now_ms: int, body: Any) -> bytes:
        """Emulate the body's next step: the outputs are the pulses on the pins now, the
        inputs the body's now; returns the bytes the firmware sent over the step."""
        self.outputs_us = (None if np.isnan(self._positions).any()
                           else self._positions.copy())
        touch, volts = body.read_inputs()
        commands = []
        if touch != self._touch:
            commands.append(f"touch {touch}")
            self._touch = touch
        mv = int(min(max(round(volts * 1000.0), 0), AVCC_MV))
        if mv != self._mv:
            commands.append(f"mv {mv}")
            self._mv = mv
        # what the emulator's queue has room for (the rest waits here, as in a pty: a PC
        # writing faster than the line is delayed, never dropped), in command-sized pieces
        room = max(0, RX_QUEUE_BYTES - self._queued)
        send = bytes(self._pending[:room])
        del self._pending[:len(send)]
        for at in range(0, len(send), RX_CHUNK_BYTES):
            commands.append("rx " + send[at:at + RX_CHUNK_BYTES].hex())
        self._split_fed(send)
        target = round((body.time + body.dt) * F_CPU)
        commands.append(f"run {max(target, self.cycle)}")
        _, cycle, tx, widths, delimiters, queued = self.emulator.run(commands).split(" ")
        self.cycle = int(cycle)
        self._queued = int(queued)
        self.steps += 1
        for c in ([] if delimiters == "-" else delimiters.split(",")):
            self._arrived(int(c) * 1000.0 / F_CPU)
        w = np.array([int(v) for v in widths.split(",")], dtype=float) * 1e6 / F_CPU
        position = w >= POSITION_MIN_US
        self._positions[position] = w[position]
        out = b"" if tx == "-" else bytes.fromhex(tx)
        for frame in self._tx_decoder.feed(out):
            self._sent(frame)
        return out

    def stats(self) -> dict[str, Any]:
        return {"board": "firmware", "board_decoder": self.decoder.stats.as_dict(),
                "board_frames_sent": self.frames_sent, "sessions_ended": self.sessions_ended,
                "firmware": self.timing()}

    def timing(self) -> dict[str, Any]:
        """Emulated time and what it cost: the real-time factor of the emulator alone."""
        emulated = self.cycle / F_CPU
        wall = self.emulator.wall_s
        return {"cycles": self.cycle, "emulated_s": round(emulated, 3),
                "steps": self.steps, "cycles_per_step": round(self.cycle / self.steps)
                if self.steps else None,
                "emulator_wall_s": round(wall, 3),
                "emulator_real_time_factor": round(emulated / wall, 2) if wall else None,
                "board_rx_errors": self.rx_errors}

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.emulator.close()

    # -- what the board did, from outside --------------------------------------------------
    def _split_fed(self, data: bytes) -> None:
        """The fed bytes, frame by frame (each ends at a delimiter), decoded as the board
        decodes them, waiting for their delimiter's arrival."""
        self._partial += data
        while (end := self._partial.find(0)) >= 0:
            chunk = bytes(self._partial[:end + 1])
            del self._partial[:end + 1]
            bad = self.decoder.stats.bad
            frames = self.decoder.feed(chunk)
            self._fed.append(_Fed(frames[0] if frames else None, self.decoder.stats.bad > bad))

    def _arrived(self, ms: float) -> None:
        """A frame's delimiter reached the UART at board time `ms`: the firmware acts on it
        now (it reads the UART every loop, microseconds)."""
        if not self._fed:
            return
        fed = self._fed.popleft()
        frame = fed.frame
        if frame is None:
            return
        msg = frame.msg
        if isinstance(msg, p.Hello):
            self._hellos[frame.seq] = (ms, msg)
        elif isinstance(msg, p.Arm):
            self._arms.append(ms)
        elif isinstance(msg, p.Disarm):
            self._disarms.append(ms)
            self._event(ms, "disarm", p.DisarmMode(msg.mode).name)

    def _sent(self, frame: p.Frame) -> None:
        self.frames_sent += 1
        msg = frame.msg
        if isinstance(msg, p.HelloAck):
            at, hello = self._hellos.get(msg.echo_seq, (self.cycle * 1000.0 / F_CPU, None))
            if hello is not None and hello.protocol_version != msg.protocol_version:
                self._event(at, "hello_refused", f"version {hello.protocol_version}")
            else:
                period = hello.report_period_ms if hello is not None else "?"
                self._event(at, "hello", f"report_period_ms={period}")
            return
        if not isinstance(msg, p.Report):
            return
        self.report = msg
        self.rx_errors = msg.rx_errors
        state = p.BoardState(msg.state)
        # the frame that changed the state: the latest of its kind that arrived before the
        # report was made (board_ms is whole milliseconds: within the same one counts)
        made = float(msg.board_ms) + 1.0
        if state == p.BoardState.ARMED and self.state != p.BoardState.ARMED:
            at = max((t for t in self._arms if t <= made), default=float(msg.board_ms))
            if self._first_arm_ms is None:
                self._first_arm_ms = at
            self._armed_at = at
            self._event(at, "arm", "")
        elif state != p.BoardState.ARMED and self.state == p.BoardState.ARMED:
            self.sessions_ended += 1
            disarm = max((t for t in self._disarms if t <= made), default=None)
            if msg.flags & p.ReportFlag.WATCHDOG:
                self._event(float(msg.board_ms), "disarmed", "watchdog")
            elif disarm is not None and disarm >= self._armed_at:
                self._event(disarm, "disarmed", "disarm")
            else:
                self._event(float(msg.board_ms), "disarmed", "new session")
        self.state, self.flags = state, msg.flags

    def _event(self, ms: float, what: str, detail: str) -> None:
        self.events.append((round(ms), what, detail))
        self.events.sort(key=lambda e: e[0])
