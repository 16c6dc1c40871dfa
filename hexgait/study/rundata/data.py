"""A run folder as data, for notebooks and for the commands that read runs (`render`,
`compare-runs`): `load_run(path)` gives the manifest, the config, every table the folder's
command wrote as an attribute (a NumPy structured array, or a pandas DataFrame with
`pandas=True`) and motion.npz's arrays (`hexgait.load_run`, docs/seeing.md). pandas is
needed only for DataFrames, pandas and pyarrow only for `RunData.to_parquet`."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field, fields
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig

#: Every table a run folder may hold: the attribute of `RunData` -> the file.
TABLES: dict[str, str] = {
    "trajectory": "trajectory.csv", "joints": "joints.csv", "path": "path.csv",
    "lessons": "learning.csv", "sensors": "sensors.csv", "frames": "frames.csv",
    "events": "events.csv", "similarity": "similarity.csv", "poses": "poses.csv",
    "episodes": "episodes.csv", "sweep": "sweep.csv", "summary_table": "summary.csv",
    "benchmark": "benchmark.csv", "cells": "cells.csv", "noise": "noise.csv",
    "patterns": "patterns.csv", "distances": "distances.csv", "runs": "runs.csv",
    "config_diff": "config_diff.csv", "deviations": "deviations.csv",
    "transitions": "transitions.csv", "history": "history.csv",
    "candidates": "candidates.csv", "cue": "cue.csv", "confirmation": "confirmation.csv",
    "tuning": "tuning.csv", "rough_gaits": "rough_gaits.csv",
}
#: The tables each command writes (its manifest's `command`), as `RunData` attributes.
#: `simulate` adds `lessons` when a teacher stepped in (`controller.online`).
COMMAND_TABLES: dict[str, tuple[str, ...]] = {
    "simulate": ("trajectory", "joints", "path"),
    "recall": ("similarity", "poses"),
    "sweep-sensor-errors": ("episodes", "sweep"),
    "sweep": ("sweep", "summary_table"),
    "benchmark": ("benchmark", "cells"),
    "robustness": ("episodes", "noise", "patterns"),
    "noise-table": ("noise",),
    "learn-demo": ("transitions",),
    "learn-search": ("history", "candidates", "cue", "confirmation"),
    "virtual-robot": ("path", "events"),
    "run-robot": ("trajectory", "joints", "sensors", "frames"),
    "compare": ("distances",),
    "compare-runs": ("runs", "config_diff", "deviations"),
    "tune-baseline": ("tuning",),
    "rough-gaits": ("rough_gaits",),
}
#: Columns read as text even when every value looks like a number (a pattern named "1").
TEXT_COLUMNS = frozenset({"pattern", "gait", "final_pattern", "label", "run", "touch",
                          "current", "next", "source", "key"})

Table = Any  # a NumPy structured array, or a pandas DataFrame (load_run(pandas=True))


class RunDataError(ValueError):
    """A run folder that cannot be read as data (one line naming the file)."""


def read_run_config(run_dir: str | Path) -> tuple[dict[str, Any], ExperimentConfig]:
    """The manifest of a run folder and the config it ran with (RunDataError, one line)."""
    from hexgait.runs import RunFolderError, read_manifest
    from hexgait.study.engine.records import manifest_config

    run_dir = Path(run_dir)
    try:
        manifest = read_manifest(run_dir)
        return manifest, manifest_config(manifest, str(run_dir / "manifest.json"))
    except RunFolderError as exc:
        raise RunDataError(str(exc)) from None


def _column(name: str, values: list[str]) -> np.ndarray:
    """A column typed as a whole: int when every cell is one, else float (an empty cell
    nan) when every non-empty cell is one, else text."""
    if name not in TEXT_COLUMNS:
        try:
            return np.array([int(v) for v in values], dtype=np.int64)
        except ValueError:
            pass
        try:
            return np.array([float(v) if v != "" else np.nan for v in values], dtype=float)
        except ValueError:
            pass
    return np.array(values, dtype=str) if values else np.array([], dtype="U1")


def read_table(path: str | Path) -> np.ndarray:
    """A CSV with a header as a NumPy structured array, a field per column (int, float or
    text, `_column`), read within the size limit; RunDataError (one line) otherwise."""
    from hexgait.study.engine.table import DataError, read_limited

    path = Path(path)
    try:
        records = list(csv.reader(io.StringIO(read_limited(path, str(path)), newline=""),
                                  strict=True))
    except DataError as exc:
        raise RunDataError(str(exc)) from None
    except csv.Error as exc:
        raise RunDataError(f"{path}: not CSV ({exc})") from None
    if not records:
        raise RunDataError(f"{path}: empty (no header)")
    header, body = records[0], records[1:]
    if len(set(header)) != len(header):
        raise RunDataError(f"{path}: a column is named twice")
    for line, record in enumerate(body, start=2):
        if len(record) != len(header):
            raise RunDataError(f"{path}: line {line}: {len(record)} fields, the header has "
                               f"{len(header)}")
    columns = [_column(name, [r[i] for r in body]) for i, name in enumerate(header)]
    out = np.empty(len(body), dtype=[(n, c.dtype) for n, c in zip(header, columns,
                                                                     strict=True)])
    for name, values in zip(header, columns, strict=True):
        out[name] = values
    return out


@dataclass
class RunData:
    """One run folder (`folder`): `manifest` (dict), `config` (ExperimentConfig), `motion`
    (motion.npz's arrays, or None), and each table (TABLES) as its own attribute, None when
    the folder has no such file. Which command writes which table: COMMAND_TABLES and
    docs/seeing.md. A table is a NumPy structured array (`run.trajectory["t_s"]`, a row
    `run.trajectory[0]`), or a pandas DataFrame when loaded with `pandas=True`."""

    folder: Path
    manifest: dict[str, Any]
    config: ExperimentConfig
    motion: dict[str, np.ndarray] | None = None
    #: simulate, run-robot: a row per recall (step, t_s, x_m, y_m, yaw_deg, pattern, gait,
    #: similarity, one 0/1 touch column a leg ...)
    trajectory: Table | None = None
    #: simulate, run-robot: sensed and commanded joint angles (degrees), contacts
    joints: Table | None = None
    #: simulate, virtual-robot: the torso path (t_s, x_m, y_m, yaw_deg)
    path: Table | None = None
    #: simulate with an online teacher: a row per lesson (learning.csv)
    lessons: Table | None = None
    #: run-robot: every sensor report, every frame on the link
    sensors: Table | None = None
    frames: Table | None = None
    #: virtual-robot: the board's events
    events: Table | None = None
    #: recall: the similarity per pose and step, and each pose's outcome
    similarity: Table | None = None
    poses: Table | None = None
    #: sweep-sensor-errors, robustness: a row per episode
    episodes: Table | None = None
    #: sweep: a row per episode; sweep-sensor-errors: a row per condition
    sweep: Table | None = None
    #: sweep: a row per grid point (summary.csv; `summary` is the manifest's summary)
    summary_table: Table | None = None
    #: benchmark: a row per episode, a row per cell
    benchmark: Table | None = None
    cells: Table | None = None
    #: robustness, noise-table: cues recalled exactly by flip count; robustness: patterns
    noise: Table | None = None
    patterns: Table | None = None
    #: compare: the time-aligned distance to the measured track
    distances: Table | None = None
    #: compare-runs: a row per run, the config keys that differ, the deviations
    runs: Table | None = None
    config_diff: Table | None = None
    deviations: Table | None = None
    #: learn demo: the transitions learned from
    transitions: Table | None = None
    #: learn search: the search's history, candidates, cue and confirmation
    history: Table | None = None
    candidates: Table | None = None
    cue: Table | None = None
    confirmation: Table | None = None
    #: tune-baseline, rough-gaits: their tables
    tuning: Table | None = None
    rough_gaits: Table | None = None
    #: the tables the folder holds, by attribute name (the same objects)
    tables: dict[str, Table] = field(default_factory=dict, repr=False)

    @property
    def command(self) -> str:
        return str(self.manifest["command"])

    @property
    def summary(self) -> dict[str, Any]:
        """The manifest's summary (a sweep's summary.csv is `summary_table`)."""
        return dict(self.manifest.get("summary") or {})

    def table(self, name: str) -> Table:
        """The table `name` (TABLES); RunDataError naming the file when the folder has none."""
        if name not in TABLES:
            raise RunDataError(f"no table {name!r}; the tables are {', '.join(TABLES)}")
        if self.tables.get(name) is None:
            raise RunDataError(f"{self.folder}: has no {TABLES[name]}")
        return self.tables[name]

    def to_parquet(self, out_dir: str | Path) -> list[Path]:
        """Each table as `<attribute>.parquet` in `out_dir` (created; an existing file is
        never overwritten); needs pandas and pyarrow (RunDataError, one line, otherwise)."""
        try:
            import pandas as pd
            import pyarrow  # noqa: F401  (pandas writes Parquet through it)
        except ImportError:
            raise RunDataError("to_parquet needs pandas and pyarrow: pip install "
                               "'hexgait[notebook]'") from None
        out = Path(out_dir)
        targets = {name: out / f"{name}.parquet" for name in self.tables}
        taken = [str(p) for p in targets.values() if p.exists()]
        if taken:
            raise RunDataError(f"{taken[0]}: exists; refusing to overwrite it")
        out.mkdir(parents=True, exist_ok=True)
        for name, target in targets.items():
            table = self.tables[name]
            frame = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
            frame.to_parquet(target, index=False)
        return list(targets.values())

    @cached_property
    def turning(self) -> frozenset[str]:
        """The turning gaits of the run's gait table, worked out once for the figures."""
        from hexgait.gait.switching import turning_gaits

        return turning_gaits(self.config.gaits, self.config.layout)

    def _columns(self, name: str, columns: tuple[str, ...]) -> None:
        """RunDataError (one line) when table `name` lacks one of `columns` (a folder of an
        older hexgait, whose columns had no units)."""
        table = self.tables[name]  # a structured array's fields, or a DataFrame's columns
        fields = getattr(getattr(table, "dtype", None), "names", None)
        have = set(fields) if fields else set(getattr(table, "columns", ()))
        missing = [c for c in columns if c not in have]
        if missing:
            raise RunDataError(f"{self.folder / TABLES[name]}: no column {missing[0]} (a "
                               "folder of an older hexgait? columns are named with their "
                               "units since issue 25, docs/tables.md)")

    def has_gait_data(self) -> bool:
        return self.motion is not None or self.joints is not None

    def contact_series(self) -> tuple[np.ndarray, np.ndarray, float | None]:
        """(t, contact (n, 6), end time) of the feet: motion.npz's samples, else joints.csv's
        per-recall rows; RunDataError when the folder has neither."""
        from hexgait.names import CONTACT_COLUMNS

        if self.motion is not None:
            keep = self.motion["t"] >= 0
            t, contact = self.motion["t"][keep], self.motion["contact"][keep]
            return t, contact, float(t[-1]) if len(t) else None
        if self.joints is not None:
            self._columns("joints", ("t_s", *CONTACT_COLUMNS))
            t = np.asarray(self.joints["t_s"], dtype=float)
            contact = np.column_stack([np.asarray(self.joints[c]) for c in CONTACT_COLUMNS])
            return t, contact, float(t[-1]) + self.config.simulation.phase_s if len(t) else None
        raise RunDataError(f"{self.folder}: has neither motion.npz nor joints.csv")

    def path_array(self) -> np.ndarray:
        """path.csv as an (n, 4) array of t (s), x, y (m), yaw (rad)."""
        from hexgait.gait.paths import PATH_FILE_COLUMNS, path_from_file

        if self.path is None:
            raise RunDataError(f"{self.folder}: has no path.csv (no torso path)")
        self._columns("path", PATH_FILE_COLUMNS)
        return path_from_file(np.column_stack([np.asarray(self.path[c], dtype=float)
                                               for c in PATH_FILE_COLUMNS]))

    def recall_gaits(self) -> tuple[list[float], list[str]]:
        """(times, gaits) of the recalls (trajectory.csv), or for a virtual-robot folder of
        the commanded poses (`rundata.motion.commanded_gaits`)."""
        if self.trajectory is not None:
            self._columns("trajectory", ("t_s", "gait"))
            rows = self.trajectory
            return (np.asarray(rows["t_s"], dtype=float).tolist(),
                    [str(g) for g in np.asarray(rows["gait"])])
        if self.motion is not None:
            from hexgait.study.rundata.motion import commanded_gaits

            return commanded_gaits(self.config, self.motion)
        return [], []


#: RunData's table attributes, checked against TABLES when the module loads
_TABLE_FIELDS = tuple(f.name for f in fields(RunData) if f.name in TABLES)
assert set(_TABLE_FIELDS) == set(TABLES), "every table needs its RunData attribute"


def load_run(path: str | Path, *, pandas: bool = False) -> RunData:
    """Read a run folder: its manifest, config, each table it holds as an attribute of the
    result (TABLES; a NumPy structured array, a pandas DataFrame with `pandas=True`) and
    motion.npz's arrays. RunDataError (one line) for a folder or table that cannot be read."""
    if pandas:
        try:
            import pandas as pd
        except ImportError:
            raise RunDataError("load_run(pandas=True) needs pandas: pip install "
                               "'hexgait[notebook]'") from None
    from hexgait.study.rundata.motion import MOTION_FILE, read_motion

    path = Path(path)
    manifest, config = read_run_config(path)
    tables: dict[str, Table] = {}
    for name, file in TABLES.items():
        if (path / file).is_file():
            array = read_table(path / file)
            tables[name] = pd.DataFrame(array) if pandas else array
    motion = None
    if (path / MOTION_FILE).is_file():
        try:
            motion = read_motion(path / MOTION_FILE)
        except ValueError as exc:
            raise RunDataError(str(exc)) from None
    return RunData(path, manifest, config, motion, tables=tables, **tables)


def tables_markdown() -> str:
    """docs/seeing.md's table of the attributes each command's folder fills."""
    lines = ["| command | tables (attributes of `load_run`'s result) |", "|---|---|"]
    for command, names in COMMAND_TABLES.items():
        lines.append(f"| `{command}` | " + ", ".join(f"`{n}` ({TABLES[n]})" for n in names)
                     + " |")
    return "\n".join(lines) + "\n"
