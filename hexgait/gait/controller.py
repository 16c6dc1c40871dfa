"""The closed loop of the paper, the same for simulation and hardware:
read state -> encode -> recall -> decode -> command target angles -> let the servos move for
the phase time -> repeat."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from hexgait import columns
from hexgait.gait.memory import Completion, Completions
from hexgait.gait.patterns import PatternCodec, RobotState
from hexgait.gait.robot import Robot
from hexgait.gait.sensors import FaultProcess, SensorFaults, TouchFaults
from hexgait.names import (
    ANGLE_COLUMNS,
    COMMAND_COLUMNS,
    CONTACT_COLUMNS,
    REVERSED_COLUMNS,
    TOUCH_SENSORS,
)


@runtime_checkable
class GaitController(Protocol):
    """What the loop needs from whatever chooses the next angles: the Associatron's
    `GaitMemory` is one; a baseline controller plugs in beside it by giving the same answers
    (a `Completion` whose recalled code the codec decodes into the next angles, and names for
    its nearest pattern and gait), or its own joint targets (`Completion.targets`).
    `complete_batch` serves the batched loop of `hexgait.sim`; one completion is a batch of
    one, so single and batched runs agree. `reset(B)` starts B episodes: a controller with
    state (the CPG's oscillators) keeps it per episode, from the same start every time.
    `turning`: the names of its turning gaits (`gait.switching.turning_gaits` of its gait
    table, computed once), which whatever reads its records' gaits takes from it."""

    @property
    def codec(self) -> PatternCodec: ...

    @property
    def turning(self) -> frozenset[str]: ...

    def reset(self, batch: int) -> None: ...

    def complete(self, state: RobotState) -> Completion: ...

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                       ) -> Completions: ...

    def pattern_name(self, index: int) -> str: ...

    def gait_name(self, index: int) -> str: ...


#: trajectory.csv holds each touch string of a record as one 0/1 column a leg (L1 ... R3)
_SPLIT = {"touch": TOUCH_SENSORS, "touch_reversed": REVERSED_COLUMNS}
#: ... and the joint vectors go to joints.csv instead
_JOINT_FIELDS = ("angles", "command")
#: The file's names of the fields with a unit (hexgait.columns), yaw written in degrees
_UNIT_COLUMNS = {"t": "t_s", "x": "x_m", "y": "y_m", "yaw": "yaw_deg"}


@dataclass(frozen=True)
class StepRecord:
    """One recall step, as written to trajectory.csv."""

    step: int
    t: float
    x: float
    y: float
    yaw: float
    pattern: str  # nearest stored pattern of the recall
    gait: str
    similarity: float  # overlap with it over the whole pattern
    next_similarity: float  # ... over the next-angles segment
    recall_steps: int
    recall_status: int
    touch: str  # sensed touch states as the memory saw them, "1" touching, L1..R3
    touch_reversed: str  # which of them a fault changed (reversed, or stuck at another value)
    distance_m: float
    #: the 12 joint angles sensed at the recall (rad, names.JOINTS order; on the real robot
    #: the last commanded ones: hobby servos report no angle) and the 12 targets commanded
    #: after it (rad, before the robot's clamp; nan: hold). In joints.csv (in degrees), not
    #: trajectory.csv.
    angles: tuple[float, ...] = ()
    command: tuple[float, ...] = ()

    @staticmethod
    def columns() -> list[str]:
        out: list[str] = []
        for name in StepRecord.__dataclass_fields__:
            if name not in _JOINT_FIELDS:
                out.extend(_SPLIT.get(name, (_UNIT_COLUMNS.get(name, name),)))
        return out

    def row(self) -> dict[str, object]:
        """The record as a row of trajectory.csv (`columns()`)."""
        out: dict[str, object] = {}
        for name in StepRecord.__dataclass_fields__:
            if name in _JOINT_FIELDS:
                continue
            value = getattr(self, name)
            if name in _SPLIT:
                out.update(zip(_SPLIT[name], map(int, value), strict=True))
            else:
                column = _UNIT_COLUMNS.get(name, name)
                out[column] = columns.cell(column, float(np.degrees(value)) if name == "yaw"
                                          else value)
        return out

    @staticmethod
    def joint_columns() -> list[str]:
        """joints.csv's columns: step, t_s, sensed angles (`<joint>_deg`, names.JOINTS order),
        commanded targets (`<joint>_cmd_deg`), each foot's touch switch before sensor faults
        (`<leg>_contact`)."""
        return ["step", "t_s", *ANGLE_COLUMNS, *COMMAND_COLUMNS, *CONTACT_COLUMNS]

    def joint_row(self) -> list[object]:
        contact = [int(a) ^ int(b) for a, b in zip(self.touch, self.touch_reversed, strict=True)]
        degrees = np.degrees(np.asarray([*self.angles, *self.command], dtype=float)).tolist()
        return columns.row(self.joint_columns(), [self.step, self.t, *degrees, *contact])


def _bits(mask: np.ndarray) -> str:
    return "".join("1" if b else "0" for b in mask)


def control_step(robot: Robot, memory: GaitController, step: int, faults: FaultProcess
                 ) -> tuple[StepRecord, RobotState]:
    """Read, fault, recall, command: one turn of the loop (without the wait)."""
    sensed = robot.sense()
    touch = faults.touch(step, sensed.touch)
    state = RobotState(sensed.angles, touch, faults.distance(sensed.distance_m))
    completion = memory.complete(state)
    command = completion.command(memory.codec)
    robot.command(command)
    pose = robot.torso_pose()
    record = StepRecord(
        step=step, t=robot.time,
        x=pose.x if pose else float("nan"), y=pose.y if pose else float("nan"),
        yaw=pose.yaw if pose else float("nan"),
        pattern=memory.pattern_name(completion.nearest),
        gait=memory.gait_name(completion.nearest),
        similarity=completion.similarity, next_similarity=completion.next_similarity,
        recall_steps=completion.steps, recall_status=completion.status,
        touch=_bits(state.touch),
        touch_reversed=_bits(np.logical_xor(touch, np.asarray(sensed.touch, dtype=bool))),
        distance_m=state.distance_m,
        angles=tuple(float(a) for a in sensed.angles),
        command=tuple(float(a) for a in command),
    )
    return record, state


def run_loop(robot: Robot, memory: GaitController, steps: int, phase_s: float,
             faults: SensorFaults | TouchFaults, rng: np.random.Generator,
             on_step: Callable[[StepRecord], None] | None = None) -> list[StepRecord]:
    """Run `steps` turns of the loop with the faults drawn from `rng` (the episode's fault
    stream); `on_step` sees each record as soon as it is made (so an interrupted run keeps
    what it finished)."""
    process = SensorFaults.of(faults).start(rng)
    memory.reset(1)
    records = []
    for step in range(steps):
        record, _ = control_step(robot, memory, step, process)
        records.append(record)
        if on_step is not None:
            on_step(record)
        robot.wait(phase_s)
    return records
