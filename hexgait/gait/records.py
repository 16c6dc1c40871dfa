"""The leg-level records of a run folder with a robot, a row per recall, as they grow:
trajectory.csv (`StepRecord.columns()`: the recall, with one 0/1 touch column a leg) and
joints.csv (`StepRecord.joint_columns()`: the sensed and commanded joint angles and each
foot's touch switch). Both are created exclusively and flushed row by row, so an interrupted
run keeps every finished recall. `hexgait simulate` and `hexgait run-robot` write them."""

from __future__ import annotations

import csv
from pathlib import Path

from hexgait.columns import check_columns
from hexgait.gait.controller import StepRecord
from hexgait.runs import create_exclusive

TRAJECTORY, JOINTS_FILE = "trajectory.csv", "joints.csv"


class RecordFiles:
    """trajectory.csv and joints.csv in `folder`, one row each per recall."""

    def __init__(self, folder: str | Path) -> None:
        folder = Path(folder)
        check_columns(StepRecord.columns(), TRAJECTORY)
        check_columns(StepRecord.joint_columns(), JOINTS_FILE)
        self._trajectory = create_exclusive(folder / TRAJECTORY)
        self._steps = csv.DictWriter(self._trajectory, fieldnames=StepRecord.columns())
        self._steps.writeheader()
        self._joints_file = create_exclusive(folder / JOINTS_FILE)
        self._joints = csv.writer(self._joints_file)
        self._joints.writerow(StepRecord.joint_columns())
        self.records: list[StepRecord] = []

    def write(self, record: StepRecord) -> None:
        self.records.append(record)
        self._steps.writerow(record.row())
        self._joints.writerow(record.joint_row())
        self._trajectory.flush()
        self._joints_file.flush()

    def close(self) -> None:
        self._trajectory.close()
        self._joints_file.close()
