"""Checks of a gait memory that need no physics: ranks, fixed points, completion, the gait
cycles and the obstacle switch in an ideal-kinematics loop, and the noise table.

The ideal-kinematics loop stands in for a robot whose servos reach every commanded angle and
whose feet touch the ground exactly when their lift joint is down: each recall's next angles
become the next sensed angles. It is what the memory alone promises, before physics."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hexgait.gait import associatron
from hexgait.gait.memory import Completion, GaitMemory
from hexgait.gait.patterns import RobotState, pose_touch
from hexgait.names import LEGS, joint_index


@dataclass(frozen=True)
class RankReport:
    patterns: int
    size: int
    stored_rank: int
    cue_rank: int

    @property
    def full(self) -> bool:
        return self.stored_rank == self.patterns and self.cue_rank == self.patterns


def ranks(memory: GaitMemory) -> RankReport:
    x = memory.patterns.matrix.astype(float)
    cue = x[:, : memory.codec.cue_size]
    return RankReport(x.shape[0], x.shape[1], int(np.linalg.matrix_rank(x)),
                      int(np.linalg.matrix_rank(cue)))


def fixed_points(memory: GaitMemory) -> list[bool]:
    """Whether each stored pattern is left unchanged by one synchronous recall."""
    tol = memory.settings.tolerance
    return [bool(np.array_equal(associatron.recall_once(memory.matrix, x, tol=tol), x))
            for x in memory.patterns.matrix]


def completions(memory: GaitMemory) -> list[Completion]:
    """Recall from the current part of every stored pattern, next part unknown."""
    return [memory.recall(memory.cue_of(i)) for i in range(len(memory.patterns.names))]


def completes_exactly(memory: GaitMemory, done: list[Completion] | None = None) -> list[bool]:
    """Whether each stored cue's recall has exactly the stored next angles (`done`: the
    completions when already made)."""
    seg = memory.codec.next_angles.slice
    return [bool(np.array_equal(c.state[seg], memory.patterns.matrix[i, seg]))
            for i, c in enumerate(done if done is not None else completions(memory))]


def pose_state(memory: GaitMemory, index: int, distance_m: float) -> RobotState:
    """The sensed state at stored pattern `index`'s current pose, with a given distance."""
    pose = memory.patterns.current_poses[index]
    return RobotState(memory.codec.pose_angles(pose), pose_touch(pose), distance_m)


def kinematic_walk(memory: GaitMemory, start: RobotState, distances_m: list[float],
                   touch_flips: Callable[[int, np.ndarray], np.ndarray] | None = None
                   ) -> list[Completion]:
    """Run the ideal-kinematics loop for len(distances_m) recalls from `start`; the distance
    sensed at recall t is distances_m[t]. `touch_flips(t, touch)` (optional) gives the feet
    (6 bools) whose touch reads the opposite of the ideal `touch` at recall t: rough ground,
    a lifted foot that touches or a lowered one that finds no floor."""
    angles = start.angles.copy()
    touch = start.touch.copy()
    out = []
    for t, distance in enumerate(distances_m):
        sensed = touch if touch_flips is None else touch ^ np.asarray(touch_flips(t, touch), bool)
        completion = memory.complete(RobotState(angles, sensed, distance))
        out.append(completion)
        target = memory.codec.decode_next(completion.state)
        known = ~np.isnan(target)
        angles = np.where(known, target, angles)  # unknown joints hold their angle
        signs = memory.codec.joint_signs(angles)
        for leg_i, leg in enumerate(LEGS):
            lift = signs[joint_index(leg, "lift")]
            if lift != 0:
                touch[leg_i] = lift < 0
    return out


def gait_distance(memory: GaitMemory, gait: str) -> float:
    return next(g.distance_m for g in memory.gaits if g.name == gait)


def cycle_sequence(memory: GaitMemory, start_index: int, steps: int) -> list[str]:
    """Names of the nearest stored patterns along the ideal loop from a stored pose, the
    distance held at that pattern's gait value; "?" where the recall is not a stored one."""
    gait = memory.patterns.gait_of[start_index]
    walk = kinematic_walk(memory, pose_state(memory, start_index, gait_distance(memory, gait)),
                          [gait_distance(memory, gait)] * steps)
    return [memory.pattern_name(c.nearest) if c.similarity == 1.0 else "?" for c in walk]


def switch_recalls(memory: GaitMemory, start_index: int, distance_m: float,
                   max_recalls: int = 12,
                   touch_flips: Callable[[int, np.ndarray], np.ndarray] | None = None,
                   to: str | None = None) -> int | None:
    """Recalls from stored pose `start_index`, sensing `distance_m` throughout (and the touch
    flips of `kinematic_walk`), until the memory recalls (with similarity 1) a pattern of
    another gait (`to`: of that gait); None if it never does."""
    walk = kinematic_walk(memory, pose_state(memory, start_index, distance_m),
                          [distance_m] * max_recalls, touch_flips)
    own = memory.patterns.gait_of[start_index]
    for t, c in enumerate(walk, start=1):
        gait = memory.gait_name(c.nearest)
        if c.similarity == 1.0 and gait != own and (to is None or gait == to):
            return t
    return None


def next_switch_recalls(memory: GaitMemory, start_index: int, distance_m: float, to: str,
                        max_recalls: int = 12,
                        touch_flips: Callable[[int, np.ndarray], np.ndarray] | None = None
                        ) -> int | None:
    """Like `switch_recalls`, but counts the recalls until the commanded next angles are
    exactly those of a stored pattern of gait `to`: what the robot does, even while the
    whole recall is a mixture (a forward pose recalling a rough next pose); None: never."""
    walk = kinematic_walk(memory, pose_state(memory, start_index, distance_m),
                          [distance_m] * max_recalls, touch_flips)
    seg = memory.codec.next_angles.slice
    targets = memory.patterns.matrix[[g == to for g in memory.patterns.gait_of]][:, seg]
    for t, c in enumerate(walk, start=1):
        if (targets == c.state[seg]).all(axis=1).any():
            return t
    return None


def one_lifted_foot_touches(t: int, touch: np.ndarray) -> np.ndarray:
    """`kinematic_walk` touch flips: the first lifted foot (names.LEGS order) touches, the
    commonest rough-ground reading measured (docs/rough.md)."""
    flips = np.zeros(len(touch), dtype=bool)
    free = np.flatnonzero(~np.asarray(touch, dtype=bool))
    if free.size:
        flips[free[0]] = True
    return flips


# ---------------------------------------------------------------------------------------------
# Noise table


@dataclass(frozen=True)
class NoiseRow:
    flips: int
    cues: int  # noisy cues tried (over all stored patterns)
    next_exact: float  # fraction whose recalled next angles equal the stored ones
    pattern_exact: float  # fraction whose whole recall equals the stored pattern


def noise_table(memory: GaitMemory, max_flips: int, *, samples: int = 200, seed: int = 0
                ) -> list[NoiseRow]:
    """For k = 0..max_flips flipped elements of each stored cue (the current part, next part
    unknown), the fraction of recalls that come out exact. Every k-subset of the cue is tried
    when there are at most `samples` of them, otherwise `samples` random ones (seeded)."""
    rng = np.random.default_rng(seed)
    n_cue = memory.codec.cue_size
    seg = memory.codec.next_angles.slice
    stored = memory.patterns.matrix
    rows = []
    for k in range(max_flips + 1):
        subsets = _subsets(n_cue, k, samples, rng)
        cues, targets = [], []
        for i in range(stored.shape[0]):
            base = memory.cue_of(i)
            for subset in subsets:
                cue = base.copy()
                cue[list(subset)] *= -1
                cues.append(cue)
                targets.append(i)
        # through the memory, so its recall setting (iterated, clamped, nearest) applies
        states = memory.recall_batch(np.array(cues, dtype=np.int8)).states
        want = stored[np.array(targets)]
        next_ok = np.all(states[:, seg] == want[:, seg], axis=1)
        all_ok = np.all(states == want, axis=1)
        rows.append(NoiseRow(k, len(cues), float(next_ok.mean()), float(all_ok.mean())))
    return rows


def _subsets(n: int, k: int, samples: int, rng: np.random.Generator) -> list[tuple[int, ...]]:
    from math import comb

    if comb(n, k) <= samples:
        return list(itertools.combinations(range(n), k))
    return [tuple(rng.choice(n, size=k, replace=False)) for _ in range(samples)]
