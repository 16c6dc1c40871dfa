"""Measures of one torso path, rows (t, x, y, yaw): the one home of path length and net
displacement for simulated, virtual and real runs; and path.csv, the path as a run folder
holds it (t_s, x_m, y_m, yaw_deg: the yaw in degrees, hexgait.columns)."""

from __future__ import annotations

import math
from typing import IO

import numpy as np

from hexgait.columns import check_columns, row

#: A path's columns in memory (s, m, m, rad) and in path.csv (the yaw in degrees)
PATH_COLUMNS = ("t", "x", "y", "yaw")
PATH_FILE = "path.csv"
PATH_FILE_COLUMNS = ("t_s", "x_m", "y_m", "yaw_deg")


def write_path(handle: IO[str], path: np.ndarray) -> None:
    """An (n, 4) path (t, x, y, yaw in rad) as path.csv's text: a header, a row a sample,
    each number at its unit's resolution."""
    check_columns(PATH_FILE_COLUMNS, PATH_FILE)
    path = np.asarray(path, dtype=float).reshape(-1, len(PATH_COLUMNS))
    lines = [",".join(PATH_FILE_COLUMNS)]
    for t, x, y, yaw in path.tolist():
        lines.append(",".join(map(str, row(PATH_FILE_COLUMNS, (t, x, y, math.degrees(yaw))))))
    handle.write("\n".join(lines) + "\n")


def path_from_file(rows: np.ndarray) -> np.ndarray:
    """path.csv's (n, 4) columns (PATH_FILE_COLUMNS) as a path in memory (the yaw in rad)."""
    out = np.array(rows, dtype=float).reshape(-1, len(PATH_COLUMNS))
    out[:, 3] = np.radians(out[:, 3])
    return out


def path_length(xy: np.ndarray) -> float:
    """Length (m) of the polyline through (n, 2) points; 0 for fewer than two."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


def net_displacement(xy: np.ndarray) -> float:
    """Straight-line distance (m) from the first point to the last; 0 for fewer than two."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(xy[-1] - xy[0])) if len(xy) > 1 else 0.0


def along_heading(path: np.ndarray, heading: float | None = None) -> np.ndarray:
    """Each row's displacement (m) from the first row along `heading` (rad; None: the first
    row's yaw, the start heading): the progress a benchmark row measures."""
    path = np.asarray(path, dtype=float).reshape(-1, len(PATH_COLUMNS))
    h = float(path[0, 3]) if heading is None else heading
    return (path[:, 1:3] - path[0, 1:3]) @ np.array([math.cos(h), math.sin(h)])


def after_start(path: np.ndarray) -> np.ndarray:
    """The rows from the run's start on (t >= 0; earlier rows are settling)."""
    path = np.asarray(path, dtype=float).reshape(-1, len(PATH_COLUMNS))
    return path[path[:, 0] >= 0]


def path_summary(path: np.ndarray) -> dict[str, float]:
    """Distance walked (path length), net displacement and final pose of a (n, 4) path,
    rounded for a manifest."""
    path = np.asarray(path, dtype=float).reshape(-1, len(PATH_COLUMNS))
    if len(path) < 2:
        return {"distance_walked_m": 0.0, "net_displacement_m": 0.0}
    xy = path[:, 1:3]
    return {"distance_walked_m": round(path_length(xy), 4),
            "net_displacement_m": round(net_displacement(xy), 4),
            "final_x_m": round(float(xy[-1, 0]), 4), "final_y_m": round(float(xy[-1, 1]), 4),
            "final_heading_deg": round(math.degrees(float(path[-1, 3])), 2)}
