"""`hexgait simulate`: one closed-loop episode of the config in MuJoCo, written to a new run
folder (manifest.json, trajectory.csv, path.csv, trajectory.png/.svg, optional snapshots)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.baselines import build_controller
from hexgait.gait.controller import GaitController, StepRecord, run_loop
from hexgait.gait.paths import PATH_FILE, after_start, net_displacement, path_length, write_path
from hexgait.gait.records import RecordFiles
from hexgait.gait.sensors import SensorFaults
from hexgait.gait.switching import gait_switches
from hexgait.gait.teaching import learning_record, record_lessons
from hexgait.runs import atomic_write, open_run
from hexgait.sim.worlds import world_obstacles
from hexgait.study.rundata.motion import MOTION_FILE, write_motion

if TYPE_CHECKING:
    from hexgait.sim.robot import SimRobot


@dataclass(frozen=True)
class Summary:
    recall_steps: int
    sim_time_s: float
    distance_walked_m: float  # length of the torso's path on the floor
    net_displacement_m: float
    final_x_m: float
    final_y_m: float
    final_heading_deg: float
    first_turn_step: int | None  # first recall that switched from forward to turning
    first_turn_x_m: float | None  # where the torso was at that recall
    first_turn_y_m: float | None
    turn_selections: int  # times the gait changed from forward to turning
    min_clearance_m: float | None  # None without obstacles
    collided: bool
    fell: bool
    unstable: bool
    forward_after_turn: bool  # walked forward again after turning

    def lines(self) -> list[str]:
        out = [f"walked {self.distance_walked_m:.2f} m in {self.sim_time_s:.1f} s "
               f"({self.recall_steps} recalls); ended at "
               f"({self.final_x_m:.2f}, {self.final_y_m:.2f})"
               f" m, heading {self.final_heading_deg:.0f} deg"]
        if self.first_turn_step is None:
            out.append("turning gait: never selected")
        else:
            x, y = self.first_turn_x_m, self.first_turn_y_m
            out.append(f"turning gait: first selected at recall {self.first_turn_step}, at "
                       f"({x:.2f}, {y:.2f}) m; {self.turn_selections} switch(es) to turning; "
                       f"forward again afterwards: {'yes' if self.forward_after_turn else 'no'}")
        if self.min_clearance_m is not None:
            out.append(f"minimum clearance to the obstacle: {self.min_clearance_m * 100:.1f} cm; "
                       f"collision: {'yes' if self.collided else 'no'}")
        out.append(f"fall: {'yes' if self.fell else 'no'}"
                   + ("; physics went UNSTABLE" if self.unstable else ""))
        return out


def summarize(records: list[StepRecord], path: np.ndarray, robot: SimRobot,
              turning_gaits: frozenset[str]) -> Summary:
    xy = after_start(path)[:, 1:3]
    switches = gait_switches([r.gait for r in records], turning_gaits)
    first = switches.first
    final = robot.torso_pose()
    return Summary(
        recall_steps=len(records),
        sim_time_s=float(robot.time),
        distance_walked_m=path_length(xy),
        net_displacement_m=net_displacement(xy),
        final_x_m=final.x, final_y_m=final.y, final_heading_deg=math.degrees(final.yaw),
        first_turn_step=first,
        first_turn_x_m=records[first].x if first is not None else None,
        first_turn_y_m=records[first].y if first is not None else None,
        turn_selections=switches.count,
        min_clearance_m=float(robot.min_clearance) if robot.has_obstacles else None,
        collided=bool(robot.collided), fell=bool(robot.fell), unstable=bool(robot.unstable),
        forward_after_turn=switches.forward_after_turn,
    )


@dataclass
class EpisodeResult:
    records: list[StepRecord]
    path: np.ndarray  # (n, 4): t, x, y, yaw
    summary: Summary
    physics_steps: int
    timing_notes: list[str]
    qpos: np.ndarray  # (steps, nq): the state at each recall, for snapshots
    #: t, qpos, contact, target at the path samples (`BatchWorld.motion_arrays`); None when
    #: the robot given did not keep them
    motion: dict[str, np.ndarray] | None = None
    #: the lessons of learning on line (`gait.teaching`, config `learning.online`); None
    #: without a teacher
    learning: dict[str, Any] | None = None


def run_episode(config: ExperimentConfig, memory: GaitController | None = None, *,
                on_step: Callable[[StepRecord], None] | None = None,
                robot: SimRobot | None = None) -> EpisodeResult:
    """One closed-loop episode of the config, in memory (no files)."""
    from hexgait.sim.robot import SimRobot

    memory = memory or build_controller(config)
    robot = robot or SimRobot.from_config(config, keep_motion=True)
    faults = SensorFaults.from_config(config.sensors)
    # the faults draw from a stream of their own, so adding faults does not change the noise
    fault_rng = robot.fault_rng
    records: list[StepRecord] = []
    qpos_log: list[np.ndarray] = []

    def record(step: StepRecord) -> None:
        records.append(step)
        qpos_log.append(robot.qpos)
        if on_step is not None:
            on_step(step)

    try:
        run_loop(robot, memory, config.simulation.recall_steps, config.simulation.phase_s,
                 faults, fault_rng, on_step=record)
    except FloatingPointError:
        pass  # recorded as unstable in the summary
    path = robot.path
    summary = summarize(records, path, robot, memory.turning)
    from hexgait.sim.replay import timing_check

    return EpisodeResult(records, path, summary, robot.physics_steps, timing_check(config),
                         np.array(qpos_log), robot.motion, learning_record(memory))


def simulate(config: ExperimentConfig, out_dir: str | Path = "results", *,
             render: bool = False, echo: Callable[[str], None] = print,
             progress: Callable[[int], None] | None = None,
             video: dict[str, Any] | None = None) -> Path:
    """Run the config and write a new run folder; returns its path. `progress(1)` after each
    recall; with `render`, snapshots.png and video.mp4 (`video`: render_video's options)."""
    from hexgait.sim.model import model_file
    from hexgait.study.views import plots

    memory = build_controller(config)
    started = time.perf_counter()
    with open_run(out_dir, "simulate", config, model_path=model_file()) as run:
        files = RecordFiles(run.path)  # an interrupted run keeps every finished step
        try:
            def on_step(record: StepRecord) -> None:
                files.write(record)
                if progress is not None:
                    progress(1)

            result = run_episode(config, memory, on_step=on_step)
        finally:
            files.close()
        with atomic_write(run.path / PATH_FILE) as handle:
            write_path(handle, result.path)
        if result.motion is not None:
            write_motion(run.path / MOTION_FILE, result.motion)
        s = result.summary
        obstacles = world_obstacles(config.world, config.start, config.seed,
                                    config.experiments.grid)
        plots.write_run_figures(run.path, result.records, result.path, result.motion,
                                turning=memory.turning, phase_s=config.simulation.phase_s,
                                obstacles=obstacles,
                                heading_deg=config.start.heading_deg,
                                title=f"walked {s.distance_walked_m:.2f} m, collision: "
                                      f"{'yes' if s.collided else 'no'}, fall: "
                                      f"{'yes' if s.fell else 'no'}")
        wall = time.perf_counter() - started
        run.update(summary=asdict(result.summary), physics_steps=result.physics_steps,
                   wall_seconds=round(wall, 3), timing_notes=result.timing_notes)
        learning = record_lessons(memory, run.path)
        if learning is not None:
            run.update(online_learning=learning)
        render_problem = None
        if render:
            try:
                _render_run(config, result, memory.turning, run, video)
            except (RuntimeError, OSError, ValueError) as exc:
                # the simulation's data stand (the run is complete); the pictures failed
                render_problem = _first_line(exc)
                run.update(render_error=render_problem)
        if result.summary.unstable:
            raise RuntimeError("physics went unstable; the steps before it are in trajectory.csv")
    for note in result.timing_notes:
        echo(f"timing: {note}")
    for line in result.summary.lines():
        echo(line)
    echo(f"run folder: {run.path}")
    if render_problem is not None:
        raise RenderFailed(run.path, render_problem)
    return run.path


class RenderFailed(RuntimeError):
    """`simulate(render=True)` finished the run (COMPLETED, its data written) but could not
    make its pictures; `run_path` is the run folder."""

    def __init__(self, run_path: Path, problem: str):
        super().__init__(f"--render: {problem}; the simulation itself completed: {run_path}")
        self.run_path = run_path


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def _render_run(config: ExperimentConfig, result: EpisodeResult, turning: frozenset[str],
                run, video: dict[str, Any] | None) -> None:
    """snapshots.png and video.mp4 of a finished simulate run, inside its folder."""
    from hexgait.study.views.render import snapshot_strip
    from hexgait.study.views.video import RunMotion, render_video

    snapshot_strip(config, result.qpos, [r.pattern for r in result.records],
                   run.path / "snapshots.png", times=[r.t for r in result.records])
    if result.motion is not None:
        motion = RunMotion(config, result.motion["t"], result.motion["qpos"],
                           [r.t for r in result.records],
                           [f"recall {r.step}: {r.pattern}" for r in result.records],
                           [r.gait for r in result.records], turning=turning)
        _, frames = render_video(motion, run.path / "video.mp4", **(video or {}))
        run.update(video={"file": "video.mp4", "frames": frames, **{
            k: v for k, v in (video or {}).items() if k != "progress"}})
