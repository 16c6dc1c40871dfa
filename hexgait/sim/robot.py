"""`SimRobot`: the `Robot` of the simulation, a `BatchWorld` of one episode."""

from __future__ import annotations

import mujoco
import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.patterns import RobotState
from hexgait.gait.robot import TorsoPose
from hexgait.sim.world import BatchWorld, EpisodeSpec


class SimRobot:
    """The `Robot` of the simulation: a `BatchWorld` of one episode, so that a robot run
    alone does exactly what it does in a batch."""

    def __init__(self, config: ExperimentConfig, spec: EpisodeSpec | None = None,
                 model: mujoco.MjModel | None = None, keep_motion: bool = False):
        spec = spec or EpisodeSpec(seed=config.seed,
                                   randomize=config.randomization.in_simulate)
        self.world = BatchWorld(config, [spec], nthread=1,
                                model=model, keep_motion=keep_motion)

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: mujoco.MjModel | None = None,
                    keep_motion: bool = False) -> SimRobot:
        """`keep_motion`: also keep the full qpos, touch switches and servo targets at the
        path samples (`motion`), for replay and video."""
        return cls(config, model=model, keep_motion=keep_motion)

    # -- Robot interface ------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.world.time

    def sense(self) -> RobotState:
        w = self.world
        return RobotState(w.joint_angles()[0], w.touch[0].copy(), float(w.sense_distance()[0]))

    def command(self, angles_rad: np.ndarray) -> None:
        self.world.command(np.asarray(angles_rad, dtype=float)[None], np.array([0]))

    def wait(self, seconds: float) -> None:
        """Let the servos move for `seconds`, rounded to whole control chunks (timing_check
        reports a config whose phase is not a whole number of them)."""
        w = self.world
        w.wait(seconds)
        if w.unstable[0]:
            raise FloatingPointError("physics went unstable (non-finite state)")

    def torso_pose(self) -> TorsoPose:
        x, y, z, yaw, tilt = self.world.torso_poses()[0]
        return TorsoPose(float(x), float(y), float(yaw), float(z), float(tilt))

    # -- what the run records ---------------------------------------------------------------------
    @property
    def fault_rng(self) -> np.random.Generator:
        return self.world.fault_rng[0]

    @property
    def path(self) -> np.ndarray:
        return self.world.path(0)

    @property
    def qpos(self) -> np.ndarray:
        return self.world.qpos[0].copy()

    @property
    def motion(self) -> dict[str, np.ndarray] | None:
        return self.world.motion_arrays(0)

    @property
    def has_obstacles(self) -> bool:
        return bool(self.world.obstacles)

    @property
    def min_clearance(self) -> float:
        return float(self.world.min_clearance[0])

    @property
    def collided(self) -> bool:
        return bool(self.world.collided[0])

    @property
    def fell(self) -> bool:
        return bool(self.world.fell[0])

    @property
    def unstable(self) -> bool:
        return bool(self.world.unstable[0])

    @property
    def physics_steps(self) -> int:
        return self.world.physics_steps

