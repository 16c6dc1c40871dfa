"""`hexgait compare RUN_DIR --measured CSV` (paper section 5, Fig. 10): a measured torso
trajectory of the real robot (video tracking, say: columns t_s, x_m, y_m, or t, x, y in
seconds and metres, in the config's world frame) against the torso path of a simulated run,
with the deviation measures of hexgait.study.measures.deviation. Writes a new run folder with
the figure and the numbers."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.columns import check_columns
from hexgait.config import ExperimentConfig
from hexgait.gait.paths import PATH_FILE, PATH_FILE_COLUMNS, path_from_file
from hexgait.study.measures.deviation import path_distance, time_aligned

#: The columns of a measured track (hexgait's own path.csv has them), and of distances.csv
MEASURED_COLUMNS = ("t_s", "x_m", "y_m")
SHORT_COLUMNS = ("t", "x", "y")  # a measured track from elsewhere may name them so (s, m)
DISTANCE_COLUMNS = ("t_s", "distance_m")


class CompareError(ValueError):
    """One-line problem with the inputs of `compare`."""


def load_measured(path: str | Path) -> np.ndarray:
    """Rows of t, x, y from a CSV with a header naming `t_s`, `x_m` and `y_m` (as hexgait's
    own path.csv) or `t`, `x` and `y` (s, m) once each (other columns are ignored), read
    within limits (engine.table.numeric_columns); rows sorted by t. CompareError (one line)
    for anything else."""
    from hexgait.study.engine.table import DataError, numeric_columns

    path = Path(path)
    if not path.is_file():
        raise CompareError(f"{path}: no such file")
    try:  # the header names the track's columns one way or the other
        with path.open("rb") as handle:
            head = handle.read(4096).decode("utf-8-sig", "replace").split("\n", 1)[0]
    except OSError as exc:
        raise CompareError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    short = not set(MEASURED_COLUMNS) & {c.strip() for c in head.split(",")}
    try:
        rows = numeric_columns(path, SHORT_COLUMNS if short else MEASURED_COLUMNS, str(path))
    except DataError as exc:
        raise CompareError(str(exc)) from None
    if len(rows) < 2:
        raise CompareError(f"{path}: needs at least 2 rows of t, x, y, got {len(rows)}")
    track = rows[np.lexsort((rows[:, 2], rows[:, 1], rows[:, 0]))]
    if np.any(np.diff(track[:, 0]) <= 0):
        raise CompareError(f"{path}: two rows have the same time t")
    return track


def load_run(run_dir: str | Path) -> tuple[ExperimentConfig, np.ndarray, dict[str, Any]]:
    """The config and the torso path (t >= 0: after settling) of a simulate or
    virtual-robot run folder."""
    from hexgait.runs import RunFolderError, read_manifest
    from hexgait.study.engine.records import manifest_config

    run_dir = Path(run_dir)
    if not (run_dir / "manifest.json").is_file():
        raise CompareError(f"{run_dir}: not a run folder (no manifest.json)")
    if not (run_dir / "path.csv").is_file():
        raise CompareError(f"{run_dir}: has no path.csv (torso path); compare needs a "
                           "`hexgait simulate` or `hexgait virtual-robot` run")
    try:
        manifest = read_manifest(run_dir)
        config = manifest_config(manifest, str(run_dir / "manifest.json"))
    except RunFolderError as exc:
        raise CompareError(str(exc)) from None
    from hexgait.study.engine.table import DataError, numeric_columns

    try:
        path = path_from_file(numeric_columns(run_dir / PATH_FILE, PATH_FILE_COLUMNS,
                                              f"{run_dir}/path.csv"))
    except DataError as exc:
        raise CompareError(str(exc)) from None
    path = path[path[:, 0] >= 0]
    if len(path) < 2:
        raise CompareError(f"{run_dir}/path.csv: fewer than 2 samples after the start")
    return config, path, manifest


def compare(run_dir: str | Path, measured_csv: str | Path, out_dir: str | Path = "results", *,
            offset_s: float = 0.0, dt: float = 0.02,
            echo: Callable[[str], None] = print) -> Path:
    """Compare and write `results/compare-<stamp>/`: compare.png/.svg (simulation black,
    measurement red, as Fig. 10), distances.csv (the time-aligned distance at each common
    time) and the deviation in manifest.json."""
    from hexgait.runs import atomic_write, file_sha256, open_run

    config, simulated, _ = load_run(run_dir)
    measured = load_measured(measured_csv)
    measured[:, 0] += offset_s
    try:
        aligned = time_aligned(simulated, measured, dt)
    except ValueError as exc:
        raise CompareError(f"{exc}; shift the measurement with --offset-s") from None
    shape = path_distance(simulated, measured)
    extra = {"run_dir": str(run_dir), "measured": str(measured_csv),
             "measured_sha256": file_sha256(measured_csv), "offset_s": offset_s, "dt": dt}
    with open_run(out_dir, "compare", config, extra=extra) as run:
        t = np.arange(aligned.t_start_s, aligned.t_end_s + 1e-9, dt)
        sim_xy = np.column_stack([np.interp(t, simulated[:, 0], simulated[:, i]) for i in (1, 2)])
        meas_xy = np.column_stack([np.interp(t, measured[:, 0], measured[:, i]) for i in (1, 2)])
        distance = np.linalg.norm(sim_xy - meas_xy, axis=1)
        with atomic_write(run.path / "distances.csv") as handle:
            check_columns(DISTANCE_COLUMNS, "distances.csv")
            np.savetxt(handle, np.column_stack([t, distance]), delimiter=",",
                       header=",".join(DISTANCE_COLUMNS), comments="", fmt="%.6f")
        from hexgait.study.views.plots import top_view

        top_view(config.world.obstacles, {"simulation": simulated, "measured": measured},
                 run.path / "compare",
                 title=f"mean deviation {aligned.mean_m * 100:.1f} cm, final "
                       f"{aligned.final_m * 100:.1f} cm",
                 colors={"simulation": "k", "measured": "tab:red"})
        run.update(summary={"time_aligned": aligned.as_dict(), "path_distance": shape.as_dict()})
    echo(f"time-aligned over {aligned.t_start_s:.2f}..{aligned.t_end_s:.2f} s ({aligned.samples} "
         f"samples): mean {aligned.mean_m * 100:.1f} cm, max {aligned.max_m * 100:.1f} cm, "
         f"final-position error {aligned.final_m * 100:.1f} cm")
    echo(f"path shape (nearest point, timing ignored): mean {shape.mean_m * 100:.1f} cm, max "
         f"{shape.max_m * 100:.1f} cm")
    echo(f"run folder: {run.path}")
    return run.path
