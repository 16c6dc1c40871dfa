"""Open-loop gait replay (how a gait table itself moves the robot, without the memory) and
the timing checks of a config's phase, control chunk and sensor arithmetic."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hexgait.config import ExperimentConfig, GaitConfig, SimulationConfig
from hexgait.gait.patterns import PatternCodec, build_patterns, gait_pose_angles
from hexgait.sim.robot import SimRobot


@dataclass(frozen=True)
class GaitReplay:
    """Open-loop replay of one gait table: how the gait itself moves the robot."""

    gait: str
    seconds: float
    path: np.ndarray  # (n, 4): t, x, y, yaw (yaw unwrapped)
    fell: bool

    @property
    def forward_m(self) -> float:
        """Displacement along the start heading."""
        dx, dy = self.path[-1, 1:3] - self.path[0, 1:3]
        h = self.path[0, 3]
        return float(dx * math.cos(h) + dy * math.sin(h))

    @property
    def displacement_m(self) -> float:
        return float(np.linalg.norm(self.path[-1, 1:3] - self.path[0, 1:3]))

    @property
    def turned_deg(self) -> float:
        return float(math.degrees(self.path[-1, 3] - self.path[0, 3]))


def replay_gait(config: ExperimentConfig, gait_name: str, seconds: float,
                with_obstacles: bool = False) -> GaitReplay:
    """Command the gait table's poses in turn, `phase_s` each, for `seconds`, on an empty
    floor (unless `with_obstacles`): the gait's own speed, without the memory."""
    if not with_obstacles:
        config = config.model_copy(update={"world": config.world.model_copy(
            update={"obstacles": ()})})
    gait = next(g for g in config.gaits if g.name == gait_name)
    poses = gait_pose_angles(PatternCodec.from_layout(config.layout), gait)
    robot = SimRobot.from_config(config)
    start = len(robot.path)
    steps = round(seconds / config.simulation.phase_s)
    for k in range(steps):
        robot.command(poses[k % len(poses)])
        robot.wait(config.simulation.phase_s)
    path = robot.path[start - 1:]
    path[:, 3] = np.unwrap(path[:, 3])
    return GaitReplay(gait_name, seconds, path, robot.fell)


def timing_check(config: ExperimentConfig) -> list[str]:
    """What is off in the config's timing arithmetic: phases that are not whole physics steps,
    moves the servos cannot finish within a phase, a distance sensor slower than a phase. The
    check of a whole config: it cuts the parts `timing_notes` weighs."""
    # the CPG ramps its targets every control period; the tables' jumps are not its moves
    move = (None if config.controller.kind == "cpg"
            else largest_gait_move_rad(config.gaits, PatternCodec.from_layout(config.layout)))
    return timing_notes(config.simulation, config.sensors.distance.period_s, move)


def largest_gait_move_rad(gaits: Sequence[GaitConfig], codec: PatternCodec) -> float:
    """The largest joint move (rad) from a stored pattern's current pose to its next pose
    (consecutive phases of a gait table; a learned gait's `next`)."""
    stored = build_patterns(gaits, codec)
    return max(float(np.abs(codec.pose_angles(b) - codec.pose_angles(a)).max())
               for a, b in zip(stored.current_poses, stored.next_poses, strict=True))


def timing_notes(sim: SimulationConfig, distance_period_s: float, largest_move_rad: float | None
                 ) -> list[str]:
    """`timing_check`'s notes from its parts: the simulation settings, the distance sensor's
    update period and the largest gait move (None: the controller's moves are not the
    tables' jumps)."""
    notes = []
    chunk = sim.timestep_s * sim.control_substeps
    n = round(sim.phase_s / chunk)
    if abs(n * chunk - sim.phase_s) > 1e-9:
        notes.append(f"phase_s {sim.phase_s:g} s is not a whole number of {chunk:g} s control "
                     f"chunks ({sim.control_substeps} physics steps of {sim.timestep_s:g} s); "
                     f"each phase runs {n} chunks = {n * chunk:g} s")
    if abs(round(sim.path_every_s / chunk) * chunk - sim.path_every_s) > 1e-9:
        notes.append(f"path_every_s {sim.path_every_s:g} s is not a whole number of {chunk:g} s "
                     "control chunks; the path is sampled at the nearest multiple")
    if largest_move_rad is not None:
        needed = math.degrees(largest_move_rad) / sim.servo_speed_deg_s
        if needed > sim.phase_s:
            notes.append(f"the largest gait move ({math.degrees(largest_move_rad):.0f} deg) "
                         f"takes {needed:.3f} s at {sim.servo_speed_deg_s:g} deg/s, longer "
                         f"than phase_s {sim.phase_s:g} s")
    if distance_period_s > sim.phase_s:
        notes.append(f"the distance sensor updates every {distance_period_s:g} s, "
                     f"slower than one phase ({sim.phase_s:g} s)")
    return notes
