"""The gait memory: the stored patterns of a config, learned into an Associatron, with
completion of a sensed state and the nearest stored pattern of a recall."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait import associatron
from hexgait.gait.patterns import PatternCodec, RobotState, StoredPatterns, build_patterns


@dataclass(frozen=True)
class Completion:
    """One completion: the recalled pattern and how it relates to the stored ones."""

    state: np.ndarray  # recalled pattern, int8 (N,)
    steps: int
    status: int  # associatron.FIXED_POINT | TWO_CYCLE | STEP_CAP
    nearest: int  # index of the nearest stored pattern (whole pattern)
    similarity: float  # overlap with it, 1.0 = identical
    next_similarity: float  # overlap on the next-angles segment with the same pattern


@dataclass(frozen=True)
class GaitMemory:
    config: ExperimentConfig
    codec: PatternCodec
    patterns: StoredPatterns
    matrix: np.ndarray  # (N, N) float64

    @classmethod
    def from_config(cls, config: ExperimentConfig) -> GaitMemory:
        codec = PatternCodec.from_layout(config.layout)
        patterns = build_patterns(config, codec)
        matrix = associatron.learn(patterns.matrix, config.memory.learning,
                                   zero_diagonal=config.memory.zero_diagonal)
        return cls(config, codec, patterns, matrix)

    @property
    def size(self) -> int:
        return self.codec.size

    def recall(self, cue: np.ndarray) -> Completion:
        """Iterated recall from a cue (unknown elements 0) to a fixed point or the cap."""
        mem = self.config.memory
        result = associatron.recall(self.matrix, np.asarray(cue, dtype=np.int8),
                                    tol=mem.tolerance, max_steps=mem.max_recall_steps)
        similarity, index = associatron.nearest_pattern(result.state, self.patterns.matrix)
        seg = self.codec.next_angles
        next_sim = float(np.dot(result.state[seg.slice].astype(float),
                                self.patterns.matrix[index, seg.slice]) / seg.size)
        return Completion(result.state, int(result.steps), int(result.status), int(index),
                          float(similarity), next_sim)

    def complete(self, state: RobotState) -> Completion:
        """What the memory recalls for a sensed robot state."""
        return self.recall(self.codec.encode_state(state))

    def cue_of(self, index: int) -> np.ndarray:
        """The current part of stored pattern `index`, with the next part unknown (0)."""
        cue = self.patterns.matrix[index].copy()
        cue[self.codec.next_angles.slice] = 0
        return cue

    def pattern_name(self, index: int) -> str:
        return self.patterns.names[index]

    def gait_name(self, index: int) -> str:
        return self.patterns.gait_of[index]
