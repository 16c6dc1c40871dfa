"""A run folder as data, for notebooks and for the commands that read runs (`render`,
`compare-runs`): `load_run(path)` gives the manifest, the config and pandas DataFrames of the
folder's tables (`hexgait.load_run`); pandas is the `notebook` extra."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hexgait.config import ExperimentConfig

if TYPE_CHECKING:
    import pandas as pd

#: Tables a run folder may hold, by the name load_run gives them.
TABLES = {"trajectory": "trajectory.csv", "path": "path.csv", "joints": "joints.csv",
          "sensors": "sensors.csv", "events": "events.csv", "frames": "frames.csv",
          "similarity": "similarity.csv", "poses": "poses.csv", "episodes": "episodes.csv",
          "sweep": "sweep.csv", "distances": "distances.csv"}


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


@dataclass
class RunData:
    """One run folder (`folder`): `manifest` (dict), `config` (ExperimentConfig), `tables`
    (name -> DataFrame, for each of TABLES the folder holds), `motion` (motion.npz's arrays,
    or None). The tables are also attributes: `run.trajectory`, `run.path`, `run.joints`..."""

    folder: Path
    manifest: dict[str, Any]
    config: ExperimentConfig
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    motion: dict[str, np.ndarray] | None = None

    def __getattr__(self, name: str) -> Any:
        tables = self.__dict__.get("tables", {})
        if name in TABLES:
            if name in tables:
                return tables[name]
            raise AttributeError(f"{self.__dict__.get('folder')}: has no {TABLES[name]}")
        raise AttributeError(name)

    @property
    def command(self) -> str:
        return str(self.manifest["command"])

    @property
    def summary(self) -> dict[str, Any]:
        return dict(self.manifest.get("summary") or {})

    @cached_property
    def turning(self) -> frozenset[str]:
        """The turning gaits of the run's gait table, worked out once for the figures."""
        from hexgait.gait.switching import turning_gaits

        return turning_gaits(self.config.gaits, self.config.layout)

    def has_gait_data(self) -> bool:
        return self.motion is not None or "joints" in self.tables

    def contact_series(self) -> tuple[np.ndarray, np.ndarray, float | None]:
        """(t, contact (n, 6), end time) of the feet: motion.npz's samples, else joints.csv's
        per-recall rows; RunDataError when the folder has neither."""
        from hexgait.names import CONTACT_COLUMNS

        if self.motion is not None:
            keep = self.motion["t"] >= 0
            t, contact = self.motion["t"][keep], self.motion["contact"][keep]
            return t, contact, float(t[-1]) if len(t) else None
        if "joints" in self.tables:
            joints = self.tables["joints"]
            t, contact = joints["t"].to_numpy(), joints[list(CONTACT_COLUMNS)].to_numpy()
            return t, contact, float(t[-1]) + self.config.simulation.phase_s if len(t) else None
        raise RunDataError(f"{self.folder}: has neither motion.npz nor joints.csv")

    def path_array(self) -> np.ndarray:
        """path.csv as an (n, 4) array of t, x, y, yaw."""
        if "path" not in self.tables:
            raise RunDataError(f"{self.folder}: has no path.csv (no torso path)")
        return self.tables["path"][["t", "x", "y", "yaw"]].to_numpy(dtype=float)

    def recall_gaits(self) -> tuple[list[float], list[str]]:
        """(times, gaits) of the recalls (trajectory.csv), or for a virtual-robot folder of
        the commanded poses (`rundata.motion.commanded_gaits`)."""
        if "trajectory" in self.tables:
            rows = self.tables["trajectory"]
            return rows["t"].astype(float).tolist(), rows["gait"].astype(str).tolist()
        if self.motion is not None:
            from hexgait.study.rundata.motion import commanded_gaits

            return commanded_gaits(self.config, self.motion)
        return [], []


def load_run(path: str | Path) -> RunData:
    """Read a run folder: its manifest, config, every table it holds as a pandas DataFrame
    (`trajectory` with one 0/1 column a leg, `joints`, `path`, and for experiments
    `similarity`, `poses`, `episodes`, `sweep`) and motion.npz's arrays."""
    try:
        import pandas as pd
    except ImportError:
        raise RunDataError("load_run needs pandas: pip install 'hexgait[notebook]'") from None
    from hexgait.study.rundata.motion import MOTION_FILE, read_motion

    path = Path(path)
    manifest, config = read_run_config(path)
    tables = {}
    from hexgait.study.engine.table import MAX_TABLE_BYTES

    for name, file in TABLES.items():
        if (path / file).is_file():
            size = (path / file).stat().st_size
            if size > MAX_TABLE_BYTES:
                raise RunDataError(f"{path / file}: {size:,} bytes; at most "
                                   f"{MAX_TABLE_BYTES:,} are read")
            try:
                # strings stay strings (a pattern name is not a number)
                tables[name] = pd.read_csv(path / file, dtype={"pattern": str, "gait": str,
                                                               "final_pattern": str})
            except (ValueError, OSError) as exc:
                raise RunDataError(f"{path / file}: cannot be read ({exc})") from None
    motion = None
    if (path / MOTION_FILE).is_file():
        try:
            motion = read_motion(path / MOTION_FILE)
        except ValueError as exc:
            raise RunDataError(str(exc)) from None
    return RunData(path, manifest, config, tables, motion)
