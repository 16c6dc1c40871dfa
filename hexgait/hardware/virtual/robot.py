"""`VirtualRobot`: the board and its body on the body's clock, with a faulty link on both
sides; `Lockstep` runs it and the PC side in one process on one simulated clock."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import Calibration
from hexgait.hardware.link import PipeEnd, pipe_pair
from hexgait.hardware.virtual.board import VirtualBoard
from hexgait.hardware.virtual.bodies import Body, SimBody
from hexgait.hardware.virtual.faults import FaultyChannel, LinkFaults


@dataclass
class VirtualRobot:
    """The board and its body on the body's clock, with a faulty link on both sides."""

    board: VirtualBoard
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
                if self.first_arm_s is None and board.state == p.BoardState.ARMED:
                    self.first_arm_s = body.time
            self.to_pc.push(board.tick(now_ms, body.read_sensors), body.time)
            body.set_pulses(None if board.outputs_us is None else board.outputs_us)
            body.step()
        out = self.to_pc.pull(body.time)
        silence = self.faults.silence_after_s
        if out and silence is not None and self._since_arm() >= silence:
            self.silenced_bytes += len(out)
            return b""
        return out

    def stats(self) -> dict[str, Any]:
        return {"board_decoder": self.board.decoder.stats.as_dict(),
                "board_frames_sent": self.board.frames_sent,
                "to_board": self.to_board.as_dict(), "to_pc": self.to_pc.as_dict(),
                "silenced_bytes": self.silenced_bytes,
                "sessions_ended": self.board.sessions_ended}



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
                      faults: LinkFaults | None = None, **board_options: Any) -> VirtualRobot:
    """A virtual robot on the MuJoCo simulation of `config` (world, start pose, sensors)."""
    body = SimBody.from_config(config, calibration)
    return VirtualRobot(VirtualBoard(calibration, **board_options), body,
                        faults or LinkFaults())

