"""The `Robot` interface that the controller loop drives: the simulated robot implements it
now, the hardware robot (over the serial link) plugs into the same loop."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from hexgait.gait.patterns import RobotState


@dataclass(frozen=True)
class TorsoPose:
    """Where the torso is, when the robot can know it (simulation ground truth)."""

    x: float
    y: float
    yaw: float  # rad, world frame, 0 = facing +x
    z: float = float("nan")
    tilt: float = float("nan")  # rad between the torso's up axis and the world's


@runtime_checkable
class Robot(Protocol):
    """What the controller needs from a robot."""

    @property
    def time(self) -> float:
        """Seconds since the run started (simulated or wall clock)."""
        ...

    def sense(self) -> RobotState:
        """Joint angles (rad), touch states, distance ahead (m; inf beyond the sensor)."""
        ...

    def command(self, angles_rad: np.ndarray) -> None:
        """New joint targets (rad, `names.JOINTS` order); nan: hold that joint. The robot
        clamps them to its joint limits and moves at no more than its servo speed."""
        ...

    def wait(self, seconds: float) -> None:
        """Let the servos move for `seconds`."""
        ...

    def torso_pose(self) -> TorsoPose | None:
        """Ground-truth torso pose, or None when the robot cannot know it."""
        ...
