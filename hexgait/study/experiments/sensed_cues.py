"""What the analyses of sensed cues share (docs/analysis.md, docs/rough.md): the stored pose a
sensed cue is, and a controller that is the gait memory and logs every batch it completes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hexgait.gait.memory import Completions, GaitMemory
from hexgait.gait.patterns import RobotState

#: A sensed pose that is no stored pose (after a fault or mid-switch).
OFF_GAIT = "off"


def stored_pose(memory: GaitMemory, angle_code: np.ndarray, distance_code: np.ndarray) -> str:
    """The stored pose an angle code is (F4 and T1 share one: the distance code tells them
    apart), or OFF_GAIT."""
    stored = memory.patterns.matrix
    ang = memory.codec.current_angles.slice
    dist = memory.codec.distance.slice
    same = [i for i in range(len(stored)) if np.array_equal(stored[i, ang], angle_code)]
    exact = [i for i in same if np.array_equal(stored[i, dist], distance_code)]
    return memory.pattern_name((exact or same)[0]) if same else OFF_GAIT


def cue_pose(memory: GaitMemory, cue: np.ndarray) -> str:
    """`stored_pose` of a whole cue (its current-angle and distance segments)."""
    codec = memory.codec
    return stored_pose(memory, cue[codec.current_angles.slice], cue[codec.distance.slice])


@dataclass
class SensedStep:
    """One batch the memory was asked to complete: what the robots sensed (faults included)
    and the cues made from it."""

    angles: np.ndarray  # (B, 12) rad
    touch: np.ndarray  # (B, 6)
    distance_m: np.ndarray  # (B,)
    cues: np.ndarray  # (B, N)


@dataclass
class LoggingMemory:
    """A `GaitController` that is the gait memory and keeps every batch it completes, one
    `SensedStep` per recall step, in the order asked (over every batch of `run_grouped`)."""

    memory: GaitMemory
    steps: list[SensedStep] = field(default_factory=list)

    @property
    def codec(self):
        return self.memory.codec

    @property
    def turning(self) -> frozenset[str]:
        return self.memory.turning

    def complete(self, state: RobotState):
        return self.memory.complete(state)

    def reset(self, batch: int) -> None:
        """The log keeps every batch; the memory's sensing stages start afresh."""
        self.memory.reset(batch)

    def complete_batch(self, angles, touch, distance_m) -> Completions:
        # the cues the memory recalls from: after its sensing stages, if it has any
        cues = self.memory.sensed_cues(angles, touch, distance_m)
        self.steps.append(SensedStep(np.array(angles, copy=True), np.array(touch, copy=True),
                                     np.array(distance_m, copy=True), cues.copy()))
        done = self.memory.recall_batch(cues)
        self.memory.after_recall(done)
        return done

    def pattern_name(self, index: int) -> str:
        return self.memory.pattern_name(index)

    def gait_name(self, index: int) -> str:
        return self.memory.gait_name(index)
