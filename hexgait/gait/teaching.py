"""Learning while walking (config `learning.online`, docs/online.md): a `GaitController` that
walks with the Associatron's memory and lets a teacher (the tripod baseline) step in where
the memory does not know the situation.

At every recall the memory recalls from the sensed cue as usual and the teacher steps too.
When the cue is at least `below_similarity` similar to a stored pattern's (`cue_similarity`:
the memory knows the situation), the memory's command is walked and the teacher follows it
(`TripodController.follow`: it takes the commanded pose as its phase). Below it, the
teacher's command is walked instead and a pattern is added to the memory by Greville's
update (`GaitMemory.add_pattern`, `gait.online`), named after the teacher's gait-table
pattern: with `cue: table` that pattern itself (the teacher's current pose, its table's
touch and distance codes | its next pose), with `cue: sensed` [the sensed cue | the
teacher's next pose]. A refusal (the pattern is dependent on the stored ones, the memory is
full, or it holds `max_patterns`) is counted and recorded, never fatal: the teacher's
command is walked all the same. Every such recall is a `Lesson`; `record()` sums them for
the manifest.

`reset(1)` starts an episode from the memory it was made with (the lessons of an earlier
episode are forgotten); the controller runs one episode at a time (hexgait simulate,
run-robot): the memory it grows is one robot's."""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from hexgait.columns import check_columns
from hexgait.config import OnlineLearningConfig
from hexgait.gait import online
from hexgait.gait.memory import Completion, Completions, GaitMemory
from hexgait.gait.patterns import PatternCodec, RobotState, StoredPatterns
from hexgait.runs import create_exclusive

#: The file of a run folder with a row per lesson.
LESSONS_FILE = "learning.csv"

#: A lesson's outcomes: the pattern was added, or why it was not.
ADDED, DEPENDENT_CONSISTENT, DEPENDENT_CONTRADICTORY, FULL, CAP = (
    "added", "dependent_consistent", "dependent_contradictory", "full", "max_patterns")
OUTCOMES = (ADDED, DEPENDENT_CONSISTENT, DEPENDENT_CONTRADICTORY, FULL, CAP)


class Teacher(Protocol):
    """What the teacher gives: a controller's step with its own targets, the gait-table
    pattern it stands for (`patterns`, with names and gaits), and `follow`."""

    @property
    def patterns(self) -> StoredPatterns: ...

    def reset(self, batch: int) -> None: ...

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                       ) -> Completions: ...

    def follow(self, targets: np.ndarray) -> None: ...

    def pattern_name(self, index: int) -> str: ...

    def gait_name(self, index: int) -> str: ...


@dataclass(frozen=True)
class Lesson:
    """One recall the teacher stepped in at."""

    step: int  # the recall of the episode (0: the first)
    pattern: str  # the name the pattern was added under; refused: the teacher's pattern
    gait: str  # the teacher's gait
    cue_similarity: float  # the cue's to the nearest stored pattern's, below the threshold
    similarity: float  # the memory's recall's to its nearest stored pattern (the records')
    outcome: str  # one of OUTCOMES
    residual: float  # ||x - M x|| of the pattern before the update (nan: not tried, cap)
    patterns: int  # stored patterns after the lesson
    code: str  # the pattern: one character an element, + - 0

    @staticmethod
    def columns() -> list[str]:
        return list(Lesson.__dataclass_fields__)


def cue_similarity(memory: GaitMemory, cue: np.ndarray) -> float:
    """How well the memory knows a situation: the largest share of a cue's elements (all but
    the next angles) equal to a stored pattern's, 1.0 when a stored pattern has this very
    cue. Not the recall's similarity: an iterated recall may rewrite the cue (the default's
    F4 pose with a clear reading is recalled as T1, similarity 1.0, and turns: docs/online.md)."""
    seg = memory.codec.next_angles
    known = np.ones(memory.codec.size, dtype=bool)
    known[seg.slice] = False
    stored = memory.patterns.matrix[:, known]
    return float((stored == cue[known]).mean(axis=1).max())


def _code(row: np.ndarray) -> str:
    return "".join("+" if v > 0 else "-" if v < 0 else "0" for v in row)


class TeachingController:
    """The memory, taught by `teacher` where it does not know the situation (module doc)."""

    def __init__(self, memory: GaitMemory, teacher: Teacher,
                 settings: OnlineLearningConfig) -> None:
        self.start = memory
        self.memory = memory
        self.teacher = teacher
        self.settings = settings
        self.lessons: list[Lesson] = []
        self._step = 0

    @property
    def codec(self) -> PatternCodec:
        return self.memory.codec

    @property
    def turning(self) -> frozenset[str]:
        return self.memory.turning

    def reset(self, batch: int) -> None:
        if batch != 1:
            raise ValueError(f"learning.online.teacher: learning on line runs one episode at a "
                             f"time (hexgait simulate, run-robot); this runs {batch} at once "
                             "(set learning.online.teacher: null)")
        self.memory = self.start
        self.lessons = []
        self._step = 0
        self.memory.reset(1)
        self.teacher.reset(1)

    def complete(self, state: RobotState) -> Completion:
        return self.complete_batch(state.angles[None], state.touch[None],
                                   np.array([state.distance_m]))[0]

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                       ) -> Completions:
        memory = self.memory
        if len(angles) != 1:
            raise ValueError(f"complete_batch: one robot at a time, got {len(angles)}")
        cues = memory.sensed_cues(angles, touch, distance_m)
        done = memory.recall_batch(cues)
        taught = self.teacher.complete_batch(angles, touch, distance_m)
        step, self._step = self._step, self._step + 1
        known = cue_similarity(memory, cues[0])
        if not known < self.settings.below_similarity:
            memory.after_recall(done)
            self.teacher.follow(done.command(memory.codec))
            return done
        return self._lesson(step, cues[0], known, done, taught)

    def _lesson(self, step: int, cue: np.ndarray, known: float, done: Completions,
                taught: Completions) -> Completions:
        memory = self.memory
        seg = memory.codec.next_angles
        k = int(taught.nearest[0])
        if self.settings.cue == "table":
            row = self.teacher.patterns.matrix[k].copy()
        else:
            row = cue.copy()
            row[seg.slice] = taught.states[0, seg.slice]
        name, gait = self.teacher.pattern_name(k), self.teacher.gait_name(k)
        stored = len(memory.patterns.names)
        nearest, residual, outcome = int(done.nearest[0]), float("nan"), ADDED
        cap = self.settings.max_patterns
        if cap is not None and stored >= cap:
            outcome = CAP
        else:
            new_name = _new_name(name, memory.patterns.names)
            try:
                residual = float(np.linalg.norm(online.residual(memory.matrix, row)))
                memory = memory.add_pattern(
                    row, new_name, gait, tol=self.settings.tolerance,
                    current_pose=self.teacher.patterns.current_poses[k],
                    next_pose=self.teacher.patterns.next_poses[k])
                name, nearest = new_name, stored
            except online.DependentPattern as exc:
                outcome = DEPENDENT_CONSISTENT if exc.consistent else DEPENDENT_CONTRADICTORY
            except online.MemoryFull:
                outcome = FULL
        self.memory = memory
        self.lessons.append(Lesson(step, name, gait, known, float(done.similarity[0]), outcome,
                                   residual, len(memory.patterns.names), _code(row)))
        out = Completions(row[None], done.steps, done.status, np.array([nearest]),
                          done.similarity, done.next_similarity, taught.targets)
        memory.after_recall(out, [gait])
        return out

    def pattern_name(self, index: int) -> str:
        return self.memory.pattern_name(index)

    def gait_name(self, index: int) -> str:
        return self.memory.gait_name(index)

    def record(self) -> dict[str, Any]:
        """The manifest's account of the episode's lessons: how many patterns were added and
        at which recalls, and the refusals by reason."""
        s = self.settings
        added = [x for x in self.lessons if x.outcome == ADDED]
        return {"teacher": s.teacher, "below_similarity": s.below_similarity, "cue": s.cue,
                "max_patterns": s.max_patterns, "tolerance": s.tolerance,
                "start_patterns": list(self.start.patterns.names),
                "lessons": len(self.lessons), "added": len(added),
                "refused": {o: sum(x.outcome == o for x in self.lessons) for o in OUTCOMES[1:]},
                "added_at": [[x.step, x.pattern] for x in added],
                "last_lesson_step": self.lessons[-1].step if self.lessons else None,
                "patterns": len(self.memory.patterns.names), "file": LESSONS_FILE}

    def write_lessons(self, folder: str | Path) -> Path:
        """learning.csv in `folder`: a row per lesson (`Lesson.columns()`)."""
        path = Path(folder) / LESSONS_FILE
        check_columns(Lesson.columns(), LESSONS_FILE)
        with create_exclusive(path) as handle:
            rows = csv.DictWriter(handle, fieldnames=Lesson.columns())
            rows.writeheader()
            for lesson in self.lessons:
                rows.writerow(asdict(lesson))
        return path


def _new_name(name: str, taken: tuple[str, ...]) -> str:
    """`name`, or `name.2`, `name.3`, ... when it is stored already."""
    if name not in taken:
        return name
    k = 2
    while f"{name}.{k}" in taken:
        k += 1
    return f"{name}.{k}"


def learning_record(controller: object) -> dict[str, Any] | None:
    """The lessons' record of a teaching controller, None for any other."""
    return controller.record() if isinstance(controller, TeachingController) else None


def record_lessons(controller: object, folder: str | Path) -> dict[str, Any] | None:
    """For a teaching controller: learning.csv written into the run folder `folder`, and the
    manifest's record (`TeachingController.record`); None (no file) for any other."""
    if not isinstance(controller, TeachingController):
        return None
    controller.write_lessons(folder)
    return controller.record()
