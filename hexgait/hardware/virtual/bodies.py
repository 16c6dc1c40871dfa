"""What the virtual board drives and reads: `SimBody` (the MuJoCo `SimRobot`: pulses -> angles
through the inverse calibration, touch switches, the distance sensor's raw ADC value) and
`KinematicBody` (no physics; fast protocol tests). The only module outside `hexgait.sim` that
imports the simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.hardware.calibration import Calibration
from hexgait.names import JOINTS

if TYPE_CHECKING:
    from hexgait.sim.robot import SimRobot


class Body(Protocol):
    """What the board drives and reads: `set_pulses` the servo pulses (None: relaxed),
    `read_sensors` the touch bits and the distance sensor's ADC value (what the Python
    board reports), `read_inputs` the touch bits and the sensor's output voltage (what a
    firmware board's pins see)."""

    time: float
    dt: float

    def set_pulses(self, pulses_us: np.ndarray | None) -> None: ...

    def step(self) -> None: ...

    def read_sensors(self) -> tuple[int, int]: ...

    def read_inputs(self) -> tuple[int, float]: ...


def touch_bits(states: np.ndarray) -> int:
    return int(sum(1 << i for i, s in enumerate(states) if s))


@dataclass
class KinematicBody:
    """No physics: the joints are where they were told to be; a foot touches when its lift
    angle is below `touch_below_deg`; the distance ADC value is fixed. For protocol tests."""

    calibration: Calibration
    adc: int = 100
    touch_below_deg: float = 12.5
    dt: float = 0.002
    time: float = 0.0
    angles: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))
    relaxed: bool = True

    def set_pulses(self, pulses_us: np.ndarray | None) -> None:
        self.relaxed = pulses_us is None
        if pulses_us is not None:
            self.angles = self.calibration.angles_rad(pulses_us)

    def step(self) -> None:
        self.time += self.dt

    def read_sensors(self) -> tuple[int, int]:
        lifts = np.degrees(self.angles[1::2])
        return touch_bits(lifts < self.touch_below_deg), self.adc

    def read_inputs(self) -> tuple[int, float]:
        """The fixed ADC value as the voltage in the middle of its step (5 V reference)."""
        touch, adc = self.read_sensors()
        return touch, (adc + 0.5) * 5.0 / 1023.0


class SimBody:
    """The MuJoCo robot of `hexgait.sim` under the board: the pulse outputs go through the
    inverse calibration to `SimRobot.command` (which keeps its servo speed limit); the body
    steps one control chunk (timestep * control_substeps) at a time.

    Differences from the real robot, on purpose: the virtual robot is powered on standing
    in the config's start pose (as `hexgait simulate` starts), and RELAXED servos hold their
    last target (the simulated servos cannot go limp); the board still reports RELAXED."""

    def __init__(self, robot: SimRobot, calibration: Calibration) -> None:
        self.robot = robot
        self.calibration = calibration
        world = robot.world
        self.dt = float(world.dt * world.substeps)

    @classmethod
    def from_config(cls, config: ExperimentConfig, calibration: Calibration,
                    keep_motion: bool = True) -> SimBody:
        """The MuJoCo robot of `config` (world, start pose, sensors) under the board;
        `keep_motion`: keep the full state at the path samples (the run folder's
        motion.npz, for replay and video)."""
        from hexgait.sim.robot import SimRobot  # the one import of the simulation here

        return cls(SimRobot.from_config(config, keep_motion=keep_motion), calibration)

    @property
    def time(self) -> float:
        return float(self.robot.time)

    def set_pulses(self, pulses_us: np.ndarray | None) -> None:
        if pulses_us is not None:
            self.robot.command(self.calibration.angles_rad(pulses_us))

    def step(self) -> None:
        self.robot.wait(self.dt)

    def read_sensors(self) -> tuple[int, int]:
        world = self.robot.world
        return touch_bits(world.touch[0]), int(world.distance_adc()[0])

    def read_inputs(self) -> tuple[int, float]:
        """The touch switches and the GP2Y0A21YK's output voltage (the same sensor model,
        noise stream and 38 ms update as `read_sensors`, before the ADC)."""
        world = self.robot.world
        return touch_bits(world.touch[0]), float(world.distance_volts()[0])
