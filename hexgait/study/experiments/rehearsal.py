"""The run folder of `hexgait virtual-robot`: the virtual robot's path, its board's events and
a top view."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.columns import check_columns
from hexgait.config import ExperimentConfig
from hexgait.gait.paths import PATH_FILE, path_summary, write_path
from hexgait.gait.switching import turning_gaits
from hexgait.hardware.virtual.robot import VirtualRobot
from hexgait.runs import atomic_write
from hexgait.study.rundata.motion import commanded_gaits

#: events.csv: the board's events, t since the first ARM
EVENT_COLUMNS = ("t_s", "event", "detail")


def write_virtual_run(run_path: Path, config: ExperimentConfig, robot: VirtualRobot
                      ) -> dict[str, Any]:
    """path.csv (t_s since the first ARM, x_m, y_m, yaw_deg), events.csv, motion.npz (the full
    state at the path samples, on the same clock), trajectory.png/.svg (coloured by the gait of the
    commanded pose), gait.png/.svg (the gait diagram of the touch switches); returns the
    summary for the manifest."""
    from hexgait.study.rundata.motion import MOTION_FILE, write_motion
    from hexgait.study.views.plots import gait_diagram_figure, gait_trajectory_figure, save_figure

    body = robot.body
    sim = getattr(body, "robot", None)
    path = np.array(sim.path if sim is not None else [], dtype=float).reshape(-1, 4).copy()
    offset = robot.first_arm_s if robot.first_arm_s is not None else 0.0
    path[:, 0] -= offset
    with atomic_write(run_path / PATH_FILE) as handle:
        write_path(handle, path)
    with atomic_write(run_path / "events.csv", newline="") as handle:
        writer = csv.writer(handle)
        check_columns(EVENT_COLUMNS, "events.csv")
        writer.writerow(EVENT_COLUMNS)
        for ms, what, detail in robot.board.events:
            writer.writerow((f"{ms / 1000 - offset:.3f}", what, detail))
    motion = sim.motion if sim is not None else None
    if motion is not None:
        motion = dict(motion, t=motion["t"] - offset)
        write_motion(run_path / MOTION_FILE, motion)
    walked = path[path[:, 0] >= 0] if robot.first_arm_s is not None else path
    summary: dict[str, Any] = {"first_arm_s": robot.first_arm_s, **path_summary(walked)}
    if sim is not None:
        summary |= {"collided": bool(sim.collided), "fell": bool(sim.fell),
                    "min_clearance_m": (float(sim.min_clearance)
                                        if math.isfinite(sim.min_clearance) else None)}
        title = f"virtual robot: walked {summary['distance_walked_m']:.2f} m"
        if motion is not None and len(walked) > 1:
            recall_t, gaits = commanded_gaits(config, motion)
            save_figure(gait_trajectory_figure(config.world.obstacles, walked, recall_t, gaits,
                                               turning_gaits(config.gaits, config.layout),
                                               heading_deg=config.start.heading_deg,
                                               title=title),
                        run_path / "trajectory")
            armed = motion["t"] >= 0
            if armed.any():
                save_figure(gait_diagram_figure(motion["t"][armed], motion["contact"][armed],
                                                recall_t=recall_t, gaits=gaits,
                                                turning=turning_gaits(config.gaits,
                                                                      config.layout),
                                                t_end=float(motion["t"][-1]), title=title),
                            run_path / "gait")
    return summary | robot.stats()
