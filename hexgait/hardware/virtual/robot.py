"""`VirtualRobot`: the board and its body on the body's clock, with a faulty link on both
sides; `Lockstep` runs it and the PC side in one process on one simulated clock. The board is
a `Board`: the Python model of the firmware (`VirtualBoard`, the default) or the firmware ELF
itself on an emulated ATmega2560 (`hexgait.hardware.virtual.firmware.FirmwareBoard`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.hardware.calibration import Calibration
from hexgait.hardware.link import PipeEnd, pipe_pair
from hexgait.hardware.virtual.board import VirtualBoard
from hexgait.hardware.virtual.bodies import Body, SimBody
from hexgait.hardware.virtual.faults import FaultyChannel, LinkFaults


class Board(Protocol):
    """What `VirtualRobot` runs on the body's clock (the one seam between the loop and a
    board): bytes in at a time, one body step of the board at a time, the servo pulses it
    drives the body with."""

    #: the pulse widths (us) the body follows over the next step; None: relaxed (or none yet)
    outputs_us: np.ndarray | None
    sessions_ended: int  # times the board left ARMED
    events: list[tuple[int, str, str]]  # (board ms, what, detail)

    @property
    def first_arm_ms(self) -> int | float | None: ...

    def receive(self, data: bytes, now_ms: int) -> bytes:
        """Bytes from the PC at board time now_ms; returns bytes to answer at once."""
        ...

    def step(self, now_ms: int, body: Body) -> bytes:
        """The board over the body's next step (its watchdog, pulses, sensors from `body`,
        reports); returns the bytes it sends; `outputs_us` is then what the body follows."""
        ...

    def stats(self) -> dict[str, Any]: ...

    def close(self) -> None: ...


@dataclass
class VirtualRobot:
    """The board and its body on the body's clock, with a faulty link on both sides."""

    board: Board
    body: Body
    faults: LinkFaults = field(default_factory=LinkFaults)
    first_arm_s: float | None = None
    to_board: FaultyChannel = field(init=False)
    to_pc: FaultyChannel = field(init=False)
    silenced_bytes: int = 0

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.faults.seed)
        self.to_board = FaultyChannel(self.faults, np.random.default_rng(rng.integers(2**32)))
        self.to_pc = FaultyChannel(self.faults, np.random.default_rng(rng.integers(2**32)))

    @property
    def time(self) -> float:
        return self.body.time

    def _since_arm(self) -> float:
        return -math.inf if self.first_arm_s is None else self.time - self.first_arm_s

    def receive(self, data: bytes) -> None:
        """Bytes from the PC, at the current time."""
        if not data:
            return
        deaf = self.faults.deaf_after_s
        if deaf is not None and self._since_arm() >= deaf:
            return
        self.to_board.push(data, self.time)

    def advance_to(self, t: float) -> bytes:
        """Run the board and the body to time t (whole physics steps); returns the bytes that
        reach the PC by then."""
        board, body = self.board, self.body
        while body.time + 0.5 * body.dt <= t:
            now_ms = round(body.time * 1000)
            incoming = self.to_board.pull(body.time)
            if incoming:
                self.to_pc.push(board.receive(incoming, now_ms), body.time)
            self.to_pc.push(board.step(now_ms, body), body.time)
            if self.first_arm_s is None and board.first_arm_ms is not None:
                self.first_arm_s = board.first_arm_ms / 1000.0
            body.set_pulses(board.outputs_us)
            body.step()
        out = self.to_pc.pull(body.time)
        silence = self.faults.silence_after_s
        if out and silence is not None and self._since_arm() >= silence:
            self.silenced_bytes += len(out)
            return b""
        return out

    def stats(self) -> dict[str, Any]:
        return {**self.board.stats(),
                "to_board": self.to_board.as_dict(), "to_pc": self.to_pc.as_dict(),
                "silenced_bytes": self.silenced_bytes}

    def close(self) -> None:
        self.board.close()



@dataclass
class Lockstep:
    """The PC side and a virtual robot in one process on one simulated clock: the PC's
    `sleep` runs the robot forward. Fast and deterministic, for tests.

    Options that make the PC's input slow, as a real one can be: `pc_read_max` (bytes per
    read, as a pty gives 4096), `to_pc_bytes_per_s` (the bytes reach the PC at this rate: a
    UART, or the pace at which the PC decodes and logs frames) with a buffer of
    `to_pc_buffer_bytes` in front of it (None: unbounded; when full, newer bytes are lost)."""

    robot: VirtualRobot
    pc_read_max: int | None = None
    to_pc_bytes_per_s: float | None = None
    to_pc_buffer_bytes: int | None = None
    overflow_bytes: int = 0
    pc_end: PipeEnd = field(init=False)
    _robot_end: PipeEnd = field(init=False)
    t: float = field(init=False)
    _backlog: bytearray = field(default_factory=bytearray)
    _budget: float = 0.0

    def __post_init__(self) -> None:
        self.pc_end, self._robot_end = pipe_pair()
        self.pc_end.max_read = self.pc_read_max
        self.t = self.robot.time

    def clock(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.robot.receive(self._robot_end.read_available())
        dt = max(seconds, 0.0)
        self.t += dt
        out = self.robot.advance_to(self.t)
        if self.to_pc_bytes_per_s is None:
            if out:
                self._robot_end.write(out)
            return
        room = (len(out) if self.to_pc_buffer_bytes is None
                else max(0, self.to_pc_buffer_bytes - len(self._backlog)))
        self._backlog += out[:room]
        self.overflow_bytes += len(out) - min(room, len(out))
        self._budget = min(self._budget + dt * self.to_pc_bytes_per_s, len(self._backlog))
        n = int(self._budget)
        if n:
            self._robot_end.write(bytes(self._backlog[:n]))
            del self._backlog[:n]
            self._budget -= n


def sim_virtual_robot(config: ExperimentConfig, calibration: Calibration,
                      faults: LinkFaults | None = None, board: Board | None = None,
                      **board_options: Any) -> VirtualRobot:
    """A virtual robot on the MuJoCo simulation of `config` (world, start pose, sensors);
    `board` (default: `VirtualBoard.like_firmware` with `board_options`) on that body."""
    body = SimBody.from_config(config, calibration)
    if board is None:
        board = VirtualBoard.like_firmware(calibration, **board_options)
    elif board_options:
        raise ValueError(f"board options {sorted(board_options)} are for the Python board")
    return VirtualRobot(board, body, faults or LinkFaults())

