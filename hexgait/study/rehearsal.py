"""The run folder of `hexgait virtual-robot`: the virtual robot's path, its board's events and
a top view."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.hardware.virtual.robot import VirtualRobot


def path_summary(path: np.ndarray) -> dict[str, float]:
    """Distance walked (path length), net displacement, final pose, of a (n, 4) t,x,y,yaw."""
    if len(path) < 2:
        return {"distance_walked_m": 0.0, "net_displacement_m": 0.0}
    xy = path[:, 1:3]
    return {"distance_walked_m": round(float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()),
                                       4),
            "net_displacement_m": round(float(np.linalg.norm(xy[-1] - xy[0])), 4),
            "final_x": round(float(xy[-1, 0]), 4), "final_y": round(float(xy[-1, 1]), 4),
            "final_heading_deg": round(math.degrees(float(path[-1, 3])), 2)}


def write_virtual_run(run_path: Path, config: Any, robot: VirtualRobot) -> dict[str, Any]:
    """path.csv (t since the first ARM, x, y, yaw), events.csv, trajectory.png/.svg; returns
    the summary for the manifest."""
    from hexgait.study.compare import path_plot

    body = robot.body
    sim = getattr(body, "robot", None)
    path = np.array(sim.path if sim is not None else [], dtype=float).reshape(-1, 4).copy()
    offset = robot.first_arm_s if robot.first_arm_s is not None else 0.0
    path[:, 0] -= offset
    np.savetxt(run_path / "path.csv", path, delimiter=",", header="t,x,y,yaw", comments="",
               fmt="%.6f")
    with (run_path / "events.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(("t_s", "event", "detail"))
        for ms, what, detail in robot.board.events:
            writer.writerow((f"{ms / 1000 - offset:.3f}", what, detail))
    walked = path[path[:, 0] >= 0] if robot.first_arm_s is not None else path
    summary: dict[str, Any] = {"first_arm_s": robot.first_arm_s, **path_summary(walked)}
    if sim is not None:
        summary |= {"collided": bool(sim.collided), "fell": bool(sim.fell),
                    "min_clearance_m": (float(sim.min_clearance)
                                        if math.isfinite(sim.min_clearance) else None)}
        if len(walked) > 1:
            path_plot(config, {"virtual robot": walked}, run_path / "trajectory",
                      title=f"virtual robot: walked {summary['distance_walked_m']:.2f} m")
    return summary | robot.stats()
