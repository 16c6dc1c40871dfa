"""The gait memory: the stored patterns of a config, learned into an Associatron, with
completion of a sensed state and the nearest stored pattern of a recall."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from hexgait.config import ExperimentConfig, GaitConfig, MemoryConfig
from hexgait.gait import associatron, online
from hexgait.gait.patterns import PatternCodec, RobotState, StoredPatterns, build_patterns
from hexgait.gait.sensing import SensingStage, stages_of
from hexgait.gait.switching import turning_gaits


@dataclass(frozen=True)
class Completion:
    """One completion: the recalled pattern and how it relates to the stored ones."""

    state: np.ndarray  # recalled pattern, int8 (N,)
    steps: int
    status: int  # associatron.FIXED_POINT | TWO_CYCLE | STEP_CAP
    nearest: int  # index of the nearest stored pattern (whole pattern)
    similarity: float  # overlap with it, 1.0 = identical
    next_similarity: float  # overlap on the next-angles segment with the same pattern
    #: A baseline's own joint targets (rad, (12,)); None: the codec decodes the next angles.
    targets: np.ndarray | None = None

    def command(self, codec: PatternCodec) -> np.ndarray:
        """The joint targets (rad) this completion commands."""
        return codec.decode_next(self.state) if self.targets is None else self.targets


@dataclass(frozen=True)
class Completions:
    """B completions at once, each field an array over the batch (see `Completion`)."""

    states: np.ndarray  # (B, N) int8
    steps: np.ndarray  # (B,) int64
    status: np.ndarray  # (B,) int8
    nearest: np.ndarray  # (B,) int64
    similarity: np.ndarray  # (B,) float64
    next_similarity: np.ndarray  # (B,) float64
    targets: np.ndarray | None = None  # (B, 12) rad, a baseline's own; see `Completion`

    def command(self, codec: PatternCodec) -> np.ndarray:
        """(B, 12) joint targets (rad) these completions command."""
        return codec.decode_next(self.states) if self.targets is None else self.targets

    def __len__(self) -> int:
        return len(self.states)

    def __getitem__(self, i: int) -> Completion:
        return Completion(self.states[i], int(self.steps[i]), int(self.status[i]),
                          int(self.nearest[i]), float(self.similarity[i]),
                          float(self.next_similarity[i]),
                          None if self.targets is None else self.targets[i])


def _active_overlap(states: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """The overlap of each recalled state with its nearest stored pattern over the elements
    that pattern stores: a 0 in a stored pattern is the Associatron's "unknown", as in a cue
    (a walking gait's side segment: only turns have a side), so what a recall puts there is
    no mismatch, and a recall that reproduces every stored element is 1.0. For patterns of
    +-1 only (the paper's) this is the overlap over all N."""
    known = chosen != 0
    return ((states.astype(np.int64) * chosen).sum(axis=1) / np.maximum(known.sum(axis=1), 1)
            ).astype(np.float64)


@dataclass(frozen=True)
class GaitMemory:
    """The memory and the parts of the config it was made from, cut once by `from_config`:
    its settings (`memory`), the codec of the layout, the gait table and its turning gaits."""

    settings: MemoryConfig
    codec: PatternCodec
    gaits: tuple[GaitConfig, ...]
    patterns: StoredPatterns
    matrix: np.ndarray  # (N, N) float64
    turning: frozenset[str]  # the gait table's turning gaits (`switching.turning_gaits`)
    #: The sensing front end's stages (`gait.sensing`, config `sensing`); () for the
    #: paper's memory, whose recall depends on the sensed state alone.
    stages: tuple[SensingStage, ...] = ()

    @classmethod
    def from_config(cls, config: ExperimentConfig) -> GaitMemory:
        codec = PatternCodec.from_layout(config.layout)
        patterns = build_patterns(config.gaits, codec)
        matrix = associatron.learn(patterns.matrix, config.memory.learning,
                                   zero_diagonal=config.memory.zero_diagonal)
        return cls(config.memory, codec, tuple(config.gaits), patterns, matrix,
                   turning_gaits(config.gaits, config.layout),
                   stages_of(config.sensing, config.gaits, codec))

    @property
    def size(self) -> int:
        return self.codec.size

    def reset(self, batch: int) -> None:
        """Start `batch` episodes: the front end's stages forget what they sensed (the
        memory itself has no state: a recall depends on its cue alone)."""
        for stage in self.stages:
            stage.reset(batch)

    def recall_batch(self, cues: np.ndarray) -> Completions:
        """Iterated recall of B cues (rows; unknown elements 0), each to a fixed point or the
        cap, and the nearest stored pattern of each."""
        mem = self.settings
        stored = self.patterns.matrix
        if mem.recall == "nearest":
            # The ideal memory: the next part of a cue is unknown (0), so the overlap over the
            # whole pattern is the overlap of the cue with each stored cue.
            _, chosen = associatron.nearest_pattern_batch(cues, stored)
            states = stored[chosen].copy()
            steps = np.zeros(len(states), dtype=np.int64)
            status = np.full(len(states), associatron.FIXED_POINT, dtype=np.int8)
        else:
            states, steps, status = associatron.recall_batch(
                self.matrix, cues, tol=mem.tolerance, max_steps=mem.max_recall_steps,
                clamp=mem.recall == "clamped")
        similarity, nearest = associatron.nearest_pattern_batch(states, stored)
        if not stored.all():
            similarity = _active_overlap(states, stored[nearest])
        seg = self.codec.next_angles
        next_similarity = (states[:, seg.slice].astype(float)
                           * stored[nearest, seg.slice]).sum(axis=1) / seg.size
        return Completions(states, steps, status, nearest, similarity, next_similarity)

    def recall(self, cue: np.ndarray) -> Completion:
        """Iterated recall from one cue: a batch of one."""
        return self.recall_batch(np.asarray(cue, dtype=np.int8)[None])[0]

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                       ) -> Completions:
        """What the memory recalls for B sensed states: angles (B, 12) rad, touch (B, 6),
        distance (B,) m. The front end's stages, if any, rewrite the cues first and see
        what was recalled after."""
        cues = self.sensed_cues(angles, touch, distance_m)
        done = self.recall_batch(cues)
        self.after_recall(done)
        return done

    def sensed_cues(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                    ) -> np.ndarray:
        """The cues (B, N) the memory recalls from: the codec's encoding of the sensed
        states, rewritten by the front end's stages in order. The stages keep state: call
        it once a recall, then `after_recall` with what was recalled."""
        cues = self.codec.encode_states(angles, touch, distance_m)
        if not self.stages:
            return cues
        angles = np.asarray(angles, dtype=float)
        touch = np.asarray(touch, dtype=bool)
        distance_m = np.asarray(distance_m, dtype=float)
        for stage in self.stages:
            cues = stage.cue(cues, angles, touch, distance_m)
        return cues

    def after_recall(self, done: Completions, gaits: Sequence[str] | None = None) -> None:
        """Show the front end's stages what was recalled (and each nearest pattern's gait,
        or `gaits`: what was walked instead, a teacher's)."""
        if self.stages:
            if gaits is None:
                gaits = [self.patterns.gait_of[i] for i in done.nearest]
            for stage in self.stages:
                stage.observe(done, gaits)

    def complete(self, state: RobotState) -> Completion:
        """What the memory recalls for one sensed robot state: a batch of one, so a robot
        alone and a batch of robots do the same arithmetic."""
        return self.complete_batch(state.angles[None], state.touch[None],
                                   np.array([state.distance_m]))[0]

    def cue_of(self, index: int) -> np.ndarray:
        """The current part of stored pattern `index`, with the next part unknown (0)."""
        cue = self.patterns.matrix[index].copy()
        cue[self.codec.next_angles.slice] = 0
        return cue

    def pattern_name(self, index: int) -> str:
        return self.patterns.names[index]

    def gait_name(self, index: int) -> str:
        return self.patterns.gait_of[index]

    # -- learning on line (gait.online, docs/online.md) ---------------------------------------
    def keeping(self, names: Sequence[str]) -> GaitMemory:
        """The memory of only the named stored patterns (in their stored order), learned anew
        by the memory's rule: where learning on line starts from part of the gait table."""
        if not names:
            raise ValueError("keeping: name at least one stored pattern")
        missing = [n for n in names if n not in self.patterns.names]
        if missing:
            raise ValueError(f"keeping: no stored pattern {missing} (stored: "
                             f"{list(self.patterns.names)})")
        wanted = set(names)
        keep = [i for i, n in enumerate(self.patterns.names) if n in wanted]
        p = self.patterns
        patterns = StoredPatterns(tuple(p.names[i] for i in keep),
                                  tuple(p.gait_of[i] for i in keep), p.matrix[keep].copy(),
                                  tuple(p.current_poses[i] for i in keep),
                                  tuple(p.next_poses[i] for i in keep))
        matrix = associatron.learn(patterns.matrix, self.settings.learning,
                                   zero_diagonal=self.settings.zero_diagonal)
        return replace(self, patterns=patterns, matrix=matrix)

    def add_pattern(self, row: np.ndarray, name: str, gait: str, *,
                    tol: float = online.DEPENDENCE_TOL,
                    current_pose: dict[str, str] | None = None,
                    next_pose: dict[str, str] | None = None) -> GaitMemory:
        """A new memory that stores `row` (a ternary pattern of this codec) too, named `name`
        of gait `gait` (with its gait-table poses, if it has them): the matrix by Greville's
        update (`online.add_pattern`), the patterns with the row appended. This memory is
        unchanged (it is frozen and shared). Raises `online.DependentPattern` (the row is in
        the span of the stored ones: the refusal says whether the memory's recall from its
        cue, next angles unknown, already gives its next angles) or `online.MemoryFull` (the
        matrix would be the identity), and ValueError for a memory that is not an orthogonal
        projector (correlation learning, a zeroed diagonal) or a bad row."""
        if self.settings.learning != "orthogonal" or self.settings.zero_diagonal:
            raise ValueError("add_pattern: learning on line needs memory.learning orthogonal "
                             "without zero_diagonal (the matrix must stay a projector)")
        if not isinstance(name, str) or not name or name in self.patterns.names:
            raise ValueError(f"add_pattern: name must be a new non-empty name, got {name!r}")
        matrix = online.add_pattern(
            self.matrix, row, name=name, tol=tol, unknown=self.codec.next_angles.slice,
            recall_tol=self.settings.tolerance, max_steps=self.settings.max_recall_steps,
            clamp=self.settings.recall == "clamped")
        p = self.patterns
        stored = np.ascontiguousarray(np.vstack([p.matrix, np.asarray(row, np.int8)[None]]))
        patterns = StoredPatterns((*p.names, name), (*p.gait_of, gait), stored,
                                  (*p.current_poses, dict(current_pose or {})),
                                  (*p.next_poses, dict(next_pose or {})))
        return replace(self, patterns=patterns, matrix=matrix)
