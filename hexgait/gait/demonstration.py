"""Learning a gait memory from demonstration (`hexgait learn demo`, docs/learning.md).

A demonstration is what a controller did, recall by recall: the joint targets it commanded,
and the touch and distance it sensed when it chose them. The learner turns it into stored
patterns [current pose, touch, distance | next pose] in a layout's code:

1. Each command becomes a pose of the gait-table alphabet (U/D/H lift, F/B swing), by the
   side of each joint's midpoint it lies on; a held joint (nan) keeps its last target.
2. A transition is a change of pose: from the pose commanded before (what the robot stands
   in when it recalls, once the servos got there) to the one commanded now, with the touch
   and distance sensed at that recall. The demonstration is looked at every `stride`
   recalls (1: each; None: `servo_stride`, the fewest control periods in which the servos
   move between the layout's levels), and the learned phase is that many control
   periods. Repeats of a pose are no transitions (a memory cannot store "stay" under the
   cue that also says "go"), and a pose commanded rarely is a moment between poses, passed
   over.
3. Where transitions from one pose demand different next poses, the distance code grows a
   threshold when the demanded poses' readings do not overlap (the roundest distance
   between them: the tripod's hand-set 0.35 m is no threshold of the paper's layout).
4. Patterns (`resolve`): a pose whose transitions all demand one next pose is one pattern,
   at its most common distance code; the others one a distance code, each settled by touch
   (when each touch code demands one next pose) or else by majority (the overruled
   transitions are counted).
5. The patterns become gaits of the config (`GaitConfig.next`, `GaitConfig.touch`): one gait
   per distance code (and mismatch count), stored at a representative reading; and where
   some pattern does not complete from its own cue, product elements are added to the
   angle code until they do (`grow_angle_code`).

Everything here is arithmetic on arrays; reading run folders and writing the config is
`study.experiments.learn_demo`.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hexgait.config import GaitConfig, LayoutConfig, MemoryConfig
from hexgait.gait import associatron
from hexgait.gait.patterns import PatternCodec, build_patterns, pose_touch
from hexgait.names import JOINTS, LEGS, joint_index

#: A pose: one gait-table state a leg (names.LEGS order), e.g. ("UB", "DF", ...).
Pose = tuple[str, ...]
#: What a pattern stores as touch where touch decides nothing (`resolve`).
TouchRule = Literal["down", "sensed"]
#: Readings nearer than this are the same threshold (m): a grown threshold closer than this
#: to one the layout has is not added.
THRESHOLD_RESOLUTION_M = 0.01
#: Growing the distance code stops after this many rounds (each can add thresholds).
MAX_GROWTH_ROUNDS = 4
#: A split (a grown threshold, a touch code) needs this many transitions on each side.
MIN_SPLIT_SUPPORT = 3
#: A pose is a phase of the demonstrated gait when commanded at least this share as often as
#: the most common pose (`learn_from_demonstrations`).
MIN_POSE_SHARE = 0.05
#: ... and at least this many times: once is a moment, twice a turn of a single run.
MIN_POSE_COUNT = 2
#: The most patterns a learned memory stores (a config holds 16 gaits of at most 32 phases;
#: one gait per distance code keeps well below that).
MAX_PATTERNS = 32
#: Growing the angle code (`grow_angle_code`) adds at most this many product elements.
MAX_ADDED_ELEMENTS = 24


class DemonstrationError(ValueError):
    """A demonstration that cannot be learned (one line saying why)."""


@dataclass(frozen=True)
class Demonstration:
    """One recorded run, a row per recall: `t` (s), the sensed `angles` (rad, (T, 12)), the
    commanded targets `command` (rad, (T, 12); nan: hold), the `touch` the controller saw
    ((T, 6) bool) and the `distance_m` it saw ((T,); inf: nothing in range, nan: no
    reading). `source` names it in reports."""

    source: str
    t: np.ndarray
    angles: np.ndarray
    command: np.ndarray
    touch: np.ndarray
    distance_m: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t)
        shapes = {"angles": (n, len(JOINTS)), "command": (n, len(JOINTS)),
                  "touch": (n, len(LEGS)), "distance_m": (n,)}
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                raise DemonstrationError(f"{self.source}: {name} has shape "
                                         f"{np.shape(getattr(self, name))}, expected {shape}")
        if n < 2:
            raise DemonstrationError(f"{self.source}: {n} recall(s); a demonstration needs at "
                                     "least 2")


@dataclass(frozen=True)
class Transition:
    """A change of commanded pose and what was sensed when it was chosen."""

    source: str
    row: int
    current: Pose
    next: Pose
    touch: tuple[bool, ...]
    distance_m: float
    dwell_s: float  # time the current pose was held (commanded) before the change


@dataclass
class Resolution:
    """How the learner settled the demonstration's cues (reported in the config's header)."""

    transitions: int = 0
    groups: int = 0
    consistent: int = 0
    by_touch: int = 0
    by_majority: int = 0
    overruled: int = 0  # transitions whose next pose the majority overruled
    dead_ends: int = 0  # patterns dropped: their next pose is no stored pattern's current pose
    rare_poses: int = 0  # poses passed over: commanded fewer than min_pose_count times
    grown_elements: list[tuple] = field(default_factory=list)  # products added to the code
    grown_thresholds_m: list[float] = field(default_factory=list)

    def lines(self) -> list[str]:
        grown = ", ".join(f"{t:.3f}" for t in self.grown_thresholds_m) or "none"
        return [
            f"{self.transitions} transitions in {self.groups} cues",
            f"consistent: {self.consistent}; split by touch: {self.by_touch}; by majority: "
            f"{self.by_majority} ({self.overruled} transitions overruled)",
            f"distance thresholds grown: {grown} m; dead ends dropped: {self.dead_ends}; "
            f"rare poses passed over: {self.rare_poses}",
            f"angle elements grown: {len(self.grown_elements)}"
            + "".join(f"; {'*'.join(e)}" for e in self.grown_elements[:8])
            + ("; ..." if len(self.grown_elements) > 8 else ""),
        ]


@dataclass(frozen=True)
class LearnedMemory:
    """The learned layout and gaits, the start pattern, the learned phase and the report."""

    layout: LayoutConfig
    gaits: tuple[GaitConfig, ...]
    start_pose: str
    phase_s: float
    resolution: Resolution
    stride: int = 1  # the demonstrations' recalls a learned phase spans
    #: the transitions learned from (rare poses passed over), in demonstration order
    transitions: tuple[Transition, ...] = ()


# ------------------------------------------------------------------------------- poses


def joint_states(layout: LayoutConfig, angles_rad: np.ndarray) -> list[Pose]:
    """The gait-table pose of each row of (T, 12) joint angles: each joint by the side of its
    midpoint it lies on (no dead band: a command is never "unknown"), a lift above the
    midpoint of lift_up_deg and lift_high_deg as H."""
    a = layout.angles
    deg = np.degrees(np.asarray(angles_rad, dtype=float))
    out = []
    for row in deg:
        pose = []
        for leg in LEGS:
            lift = row[joint_index(leg, "lift")]
            swing = row[joint_index(leg, "swing")]
            if a.lift_high_deg is not None and lift > (a.lift_up_deg + a.lift_high_deg) / 2:
                level = "H"
            else:
                level = "U" if lift > (a.lift_up_deg + a.lift_down_deg) / 2 else "D"
            pose.append(level + ("F" if swing > (a.swing_front_deg + a.swing_back_deg) / 2
                                 else "B"))
        out.append(tuple(pose))
    return out


def held_commands(demo: Demonstration) -> np.ndarray:
    """The commands with each held joint (nan) at its last target (the first row's held
    joints at the sensed angles)."""
    command = np.array(demo.command, dtype=float)
    last = np.asarray(demo.angles[0], dtype=float)
    for k in range(len(command)):
        command[k] = np.where(np.isnan(command[k]), last, command[k])
        last = command[k]
    return command


def transitions_of(demo: Demonstration, layout: LayoutConfig,
                   keep: set[Pose] | None = None, stride: int = 1) -> list[Transition]:
    """The demonstration's pose changes (module docstring, step 2), looking at every
    `stride`-th recall (the learned memory's phase, in the demonstration's control periods:
    a controller faster than the memory's phase is seen where the memory will be); with
    `keep`, a commanded pose outside it is passed over (the pose before it stays)."""
    commands = joint_states(layout, held_commands(demo))
    current = joint_states(layout, demo.angles[:1])[0]
    since = float(demo.t[0])
    out = []
    for k in range(0, len(commands), stride):
        pose = commands[k]
        if pose == current or (keep is not None and pose not in keep):
            continue
        out.append(Transition(demo.source, k, current, pose,
                              tuple(bool(b) for b in demo.touch[k]),
                              float(demo.distance_m[k]), float(demo.t[k]) - since))
        current, since = pose, float(demo.t[k])
    return out


def _control_period(demos: list[Demonstration]) -> float:
    return float(np.median(np.concatenate([np.diff(d.t) for d in demos])))


def _kept_transitions(demos: list[Demonstration], layout: LayoutConfig, stride: int,
                      min_pose_count: int, min_pose_share: float
                      ) -> tuple[list[Transition], int]:
    """The transitions at `stride` between the poses that are phases of the gait: a pose
    commanded fewer than min_pose_count times, or less than min_pose_share as often as the
    most common one, is a moment between poses (a continuous controller's legs do not
    change together), not a phase, and is passed over. Also how many were passed over."""
    every = [tr for demo in demos for tr in transitions_of(demo, layout, stride=stride)]
    counts = Counter(tr.next for tr in every)
    least = max(min_pose_count, min_pose_share * max(counts.values(), default=0))
    keep = {pose for pose, n in counts.items() if n >= least}
    keep |= {joint_states(layout, demo.angles[:1])[0] for demo in demos}
    rare = len(counts) - len(keep & set(counts))
    kept = [tr for demo in demos for tr in transitions_of(demo, layout, keep, stride=stride)]
    return kept, rare


def _control_period(demos: list[Demonstration]) -> float:
    return float(np.median(np.concatenate([np.diff(d.t) for d in demos])))


def servo_stride(demos: list[Demonstration], layout: LayoutConfig,
                 servo_speed_deg_s: float) -> int:
    """The learned phase, in the demonstrations' control periods: the fewest periods in
    which a servo moves between the layout's farthest levels (lift down to up or high,
    swing back to front) at `servo_speed_deg_s`, at least one. A controller faster than its
    servos (the CPG's 0.05 s ramps) changes its commanded pose at uneven times; a memory
    commands whole poses at every recall, and at this phase it recalls from poses the
    servos reached. Conservative, not the fastest: docs/learning.md measures a shorter phase
    (`--stride 1`, the default, on the CPG's demonstrations) walking farther."""
    a = layout.angles
    top = a.lift_high_deg if a.lift_high_deg is not None else a.lift_up_deg
    move_s = max(top - a.lift_down_deg, a.swing_front_deg - a.swing_back_deg) / servo_speed_deg_s
    period = _control_period(demos)
    return max(1, math.ceil(move_s / period - 1e-9))


# ------------------------------------------------------------------------------- codes


def _pose_signs(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    signs = np.zeros(len(JOINTS), dtype=np.int8)
    high = np.full(len(JOINTS), -1, dtype=np.int8)
    for leg, state in zip(LEGS, pose, strict=True):
        signs[joint_index(leg, "lift")] = 1 if state[0] in "UH" else -1
        signs[joint_index(leg, "swing")] = 1 if state[1] == "F" else -1
        high[joint_index(leg, "lift")] = 1 if state[0] == "H" else -1
    return signs, high


def pose_code(codec: PatternCodec, pose: Pose) -> tuple[int, ...]:
    """A pose's angle code in the codec's layout, as a hashable tuple."""
    return tuple(int(v) for v in codec.code_from_joint_signs(*_pose_signs(pose)))


def _mismatch(codec: PatternCodec, pose: Pose, touch: tuple[bool, ...]) -> tuple[int, ...]:
    if codec.mismatch is None:
        return ()
    seg = next(s for s in codec.layout.segments if s.kind == "mismatch")
    lift = np.array([1 if s[0] in "UH" else -1 for s in pose])
    count = codec.mismatch_count(lift, np.array(touch), seg.feet or "lifted")
    return tuple(int(v) for v in codec.mismatch_code(int(count)))


def _key(codec: PatternCodec, tr: Transition) -> tuple:
    distance = tuple(int(v) for v in codec.encode_distance(tr.distance_m))
    return pose_code(codec, tr.current), distance, _mismatch(codec, tr.current, tr.touch)


def _touch_code(codec: PatternCodec, touch: tuple[bool, ...]) -> tuple[int, ...]:
    return tuple(int(v) for v in codec.encode_touch(np.array(touch)))


def _with_thresholds(layout: LayoutConfig, thresholds: list[float]) -> LayoutConfig:
    segments = tuple(
        s.model_copy(update={"thresholds_m": tuple(sorted(thresholds, reverse=True))})
        if s.kind == "distance" else s for s in layout.segments)
    return layout.model_copy(update={"segments": segments})


def _separating_threshold(groups: dict[tuple[int, ...], list[Transition]]) -> float | None:
    """A distance between the readings of a conflict's two most demanded next poses when
    those of one all lie below it and those of the other above, else None. Only readings in
    range count (inf, no reading, is no distance to split at), and each side needs
    MIN_SPLIT_SUPPORT transitions: one odd transition is separable from any other by
    chance (a control period that skipped a pose), and a threshold grown for it would
    split every cue at that reading."""
    classes = sorted(groups.values(), key=len, reverse=True)[:2]
    d = [np.array([tr.distance_m for tr in c if np.isfinite(tr.distance_m)]) for c in classes]
    if any(len(x) < MIN_SPLIT_SUPPORT for x in d):
        return None
    near, far = (d[0], d[1]) if d[0].max() < d[1].min() else (d[1], d[0])
    if near.max() >= far.min():
        return None
    return simplest_between(float(near.max()), float(far.min()))


def simplest_between(low: float, high: float) -> float:
    """The roundest distance t with low < t <= high (a multiple of 0.1 m, else 0.05, 0.02,
    0.01, 0.005, 0.001 m; else the midpoint): the thermometer element reads +1 below t, so
    every reading of the near side (at most `low`) and none of the far side (at least
    `high`) does. Of the thresholds the demonstrations cannot tell apart, the simplest: a
    hand-set rule is a round number (the tripod's 0.35 m), and a midpoint between two
    readings of a few runs would misread the next run's reading between it and the rule."""
    for step in (0.1, 0.05, 0.02, 0.01, 0.005, 0.001):
        t = math.floor(high / step + 1e-9) * step
        if low < t <= high + 1e-12:
            return round(t, 6)
    return (low + high) / 2


# ------------------------------------------------------------------------------- learning


def _group(codec: PatternCodec, transitions: list[Transition]) -> dict[tuple, list[Transition]]:
    groups: dict[tuple, list[Transition]] = {}
    for tr in transitions:
        groups.setdefault(_key(codec, tr), []).append(tr)
    return groups


def _by_next(codec: PatternCodec, members: list[Transition]
             ) -> dict[tuple[int, ...], list[Transition]]:
    out: dict[tuple[int, ...], list[Transition]] = {}
    for tr in members:
        out.setdefault(pose_code(codec, tr.next), []).append(tr)
    return out


def grow_layout(layout: LayoutConfig, transitions: list[Transition]
                ) -> tuple[LayoutConfig, list[float]]:
    """The layout with the distance thresholds that separate conflicting cues added (module
    docstring, step 3), and the thresholds added."""
    grown: list[float] = []
    for _ in range(MAX_GROWTH_ROUNDS):
        codec = PatternCodec.from_layout(layout)
        have = list(codec.distance_thresholds)
        added = []
        for members in _group(codec, transitions).values():
            nexts = _by_next(codec, members)
            if len(nexts) < 2:
                continue
            theta = _separating_threshold(nexts)
            if theta is None or not 0 < theta <= 10.0:
                continue
            if all(abs(theta - t) >= THRESHOLD_RESOLUTION_M for t in have + added):
                added.append(round(theta, 3))
        if not added:
            break
        grown += added
        layout = _with_thresholds(layout, have + added)
    return layout, grown


@dataclass
class _Pattern:
    key: tuple
    pose: Pose
    touch: tuple[bool, ...]
    next_code: tuple[int, ...]
    distance_m: list[float]
    mismatch_feet: int


def _majority_touch(members: list[Transition]) -> tuple[bool, ...]:
    share = np.mean([tr.touch for tr in members], axis=0)
    # a tie keeps what the pose says (its down feet touch)
    down = pose_touch(dict(zip(LEGS, members[0].current, strict=True)))
    return tuple(bool(s > 0.5 or (s == 0.5 and d)) for s, d in zip(share, down, strict=True))


def _most_common_pose(members: list[Transition], attr: str) -> Pose:
    return Counter(getattr(tr, attr) for tr in members).most_common(1)[0][0]


def _mismatch_feet(codec: PatternCodec, members: list[Transition]) -> int:
    if codec.mismatch is None:
        return 0
    seg = next(s for s in codec.layout.segments if s.kind == "mismatch")
    counts = [int(codec.mismatch_count(np.array([1 if s[0] in "UH" else -1 for s in tr.current]),
                                       np.array(tr.touch), seg.feet or "lifted"))
              for tr in members]
    return int(np.median(counts))


def resolve(codec: PatternCodec, transitions: list[Transition], report: Resolution,
            touch_rule: TouchRule = "down") -> list[_Pattern]:
    """The patterns of the transitions (module docstring, step 4), in the order their poses
    were first seen.

    A pose whose transitions all demand one next pose gives one pattern, whatever the
    distance read: stored at its most common distance code, so that a turning gait's poses
    are not stored twice (once near, once clear) and only the poses where the distance
    decides carry it (the hand-written table's F4 / T1).

    Touch, where it decides nothing (no split by touch), is stored as `touch` says: "down"
    (the default), the feet the pose has down, as a gait table stores them; "sensed", each
    foot's majority reading over every transition from the pose. Sensed touch that decides
    nothing is one run's detail (a foot resting lightly): it adds directions to the span that
    carry no choice, and recall from a cue then mixes next poses (docs/learning.md measures
    it). A split by touch always stores the touch that decided."""
    from_pose: dict[tuple[int, ...], list[Transition]] = {}
    for tr in transitions:
        from_pose.setdefault(pose_code(codec, tr.current), []).append(tr)
    out = []
    for at_pose in from_pose.values():
        if touch_rule == "sensed":
            touch = _majority_touch(at_pose)
        else:
            touch = tuple(bool(b) for b in pose_touch(
                dict(zip(LEGS, _most_common_pose(at_pose, "current"), strict=True))))
        cues = _group(codec, at_pose)
        if len(_by_next(codec, at_pose)) == 1:
            report.groups += 1
            report.consistent += 1
            key = max(cues, key=lambda k: len(cues[k]))  # the most common; ties: first seen
            members = cues[key]
            out.append(_Pattern(key, _most_common_pose(members, "current"), touch,
                                pose_code(codec, members[0].next),
                                [tr.distance_m for tr in members],
                                _mismatch_feet(codec, members)))
            continue
        for key, members in cues.items():
            report.groups += 1
            nexts = _by_next(codec, members)
            mismatch = _mismatch_feet(codec, members)
            if len(nexts) == 1:
                report.consistent += 1
                out.append(_Pattern(key, _most_common_pose(members, "current"), touch,
                                    next(iter(nexts)), [tr.distance_m for tr in members],
                                    mismatch))
                continue
            by_touch: dict[tuple[int, ...], list[Transition]] = {}
            for tr in members:
                by_touch.setdefault(_touch_code(codec, tr.touch), []).append(tr)
            if len(by_touch) > 1 and all(len(_by_next(codec, sub)) == 1
                                         and len(sub) >= MIN_SPLIT_SUPPORT
                                         for sub in by_touch.values()):
                report.by_touch += 1
                for code, sub in by_touch.items():
                    out.append(_Pattern((*key, code), _most_common_pose(sub, "current"),
                                        sub[0].touch, pose_code(codec, sub[0].next),
                                        [tr.distance_m for tr in sub], mismatch))
                continue
            report.by_majority += 1
            # the most frequent next pose; a tie goes to the one seen first (dicts keep order)
            winner = max(nexts, key=lambda code: len(nexts[code]))
            report.overruled += len(members) - len(nexts[winner])
            out.append(_Pattern(key, _most_common_pose(members, "current"), touch, winner,
                                [tr.distance_m for tr in members], mismatch))
    return out


def _representative_distance(codec: PatternCodec, code: tuple[int, ...],
                             readings: list[float]) -> float:
    """A reading (m) the gait is stored at: the median of its finite readings when it
    encodes to the gait's code, else the middle of the code's interval (its lower bound plus
    0.5 m when open above)."""
    finite = [d for d in readings if np.isfinite(d)]
    if finite:
        median = float(np.clip(np.median(finite), 0.005, 10.0))
        for d in (round(median, 3), median):  # rounded for the config, if that keeps the code
            if tuple(int(v) for v in codec.encode_distance(d)) == code:
                return d
    low, high = codec.decode_distance(np.array(code))
    return round(float((low + high) / 2 if np.isfinite(high) else min(low + 0.5, 10.0)), 3)


def build_gaits(codec: PatternCodec, patterns: list[_Pattern], report: Resolution
                ) -> tuple[GaitConfig, ...]:
    """The patterns as gaits, one per (distance code, mismatch count): walk, walk_2, ...
    stored at a reading at or above the largest threshold, turn, turn_2, ... below it (the
    `switching.turning_gaits` rule). A pattern whose next pose no kept pattern starts from
    is dropped (a dead end: the demonstration ended there), until none is left."""
    kept = list(patterns)
    while True:
        codes = {pose_code(codec, p.pose) for p in kept}
        still = [p for p in kept if p.next_code in codes]
        if len(still) == len(kept):
            break
        kept = still
    report.dead_ends = len(patterns) - len(kept)
    if not kept:
        raise DemonstrationError("every learned pattern leads to a pose no pattern starts "
                                 "from: the demonstration holds no cycle")
    groups: dict[tuple, list[_Pattern]] = {}
    for p in kept:
        groups.setdefault((p.key[1], p.mismatch_feet), []).append(p)
    limit = max(codec.distance_thresholds or (0.0,))
    distance = {g: _representative_distance(codec, g[0], [d for p in members
                                                          for d in p.distance_m])
                for g, members in groups.items()}
    order = sorted(groups, key=lambda g: distance[g] < limit)  # walking gaits first
    names: dict[tuple, str] = {}
    seen: Counter[str] = Counter()
    for g in order:
        base = "turn" if distance[g] < limit else "walk"
        seen[base] += 1
        names[g] = base if seen[base] == 1 else f"{base}_{seen[base]}"
    group_of = {id(p): g for g, members in groups.items() for p in members}
    name_of = {id(p): f"{names[g]}{k + 1}" for g in order for k, p in enumerate(groups[g])}
    by_code: dict[tuple[int, ...], list[_Pattern]] = {}
    for g in order:
        for p in groups[g]:
            by_code.setdefault(pose_code(codec, p.pose), []).append(p)
    gaits = []
    for g in order:
        members = groups[g]
        # the next pose: a pattern of the same gait that starts from it, else the first
        nexts = []
        for p in members:
            starts = by_code[p.next_code]
            same = [q for q in starts if group_of[id(q)] == g]
            nexts.append(name_of[id((same or starts)[0])])
        touch = tuple("".join("1" if b else "0" for b in p.touch) for p in members)
        down = tuple("".join("1" if b else "0" for b in
                             pose_touch(dict(zip(LEGS, p.pose, strict=True)))) for p in members)
        gaits.append(GaitConfig(
            name=names[g], patterns=tuple(name_of[id(p)] for p in members),
            distance_m=distance[g],
            legs={leg: tuple(p.pose[i] for p in members) for i, leg in enumerate(LEGS)},
            mismatch_feet=g[1], next=tuple(nexts),
            touch=None if touch == down else touch))
    return tuple(gaits)


def completed_from_cues(layout: LayoutConfig, gaits: tuple[GaitConfig, ...],
                        memory: MemoryConfig) -> tuple[int, float]:
    """(patterns whose cue alone recalls the whole pattern, mean next-part overlap) of the
    gaits in the layout, learned with the memory settings: what a learned memory must do
    with its own patterns before it can walk them."""
    codec = PatternCodec.from_layout(layout)
    stored = build_patterns(gaits, codec).matrix
    matrix = associatron.learn(stored, memory.learning, zero_diagonal=memory.zero_diagonal)
    cues = stored.copy()
    cues[:, codec.next_angles.slice] = 0
    states, _, _ = associatron.recall_batch(matrix, cues, tol=memory.tolerance,
                                            max_steps=memory.max_recall_steps,
                                            clamp=memory.recall == "clamped")
    seg = codec.next_angles.slice
    overlap = (states[:, seg].astype(float) * stored[:, seg]).sum(axis=1) / codec.next_angles.size
    return int((states == stored).all(axis=1).sum()), float(overlap.mean())


def grow_angle_code(layout: LayoutConfig, gaits: tuple[GaitConfig, ...], memory: MemoryConfig,
                    max_added: int = MAX_ADDED_ELEMENTS) -> tuple[LayoutConfig, list[tuple]]:
    """The layout with product elements added to its angle code, one at a time, each the
    candidate (a product of two or three of its variables not yet in the code) that makes
    the most patterns complete from their cues (ties: the larger next-part overlap, then
    the first candidate), until every pattern completes, no candidate helps, or
    `max_added`. A projector recalls a cue as the stored patterns' mix that fits it best;
    cues whose current parts are too alike mix their next poses, and a product element
    the gait's phases disagree on separates them (docs/patterns.md: the paper's code needs
    its three products for the same reason)."""
    import itertools

    names = list(layout.variables)
    have = {tuple(sorted(e)) for e in layout.angle_code}
    candidates = [c for r in (2, 3) for c in itertools.combinations(names, r)
                  if tuple(sorted(c)) not in have]
    added: list[tuple] = []
    best = completed_from_cues(layout, gaits, memory)
    while best[0] < sum(len(g.patterns) for g in gaits) and len(added) < max_added:
        scored = []
        for c in candidates:
            trial = layout.model_copy(update={"angle_code": (*layout.angle_code, c)})
            scored.append((completed_from_cues(trial, gaits, memory), c))
        if not scored:
            break
        (score, choice) = max(scored, key=lambda sc: sc[0])
        if score <= best:
            break
        layout = layout.model_copy(update={"angle_code": (*layout.angle_code, choice)})
        candidates.remove(choice)
        added.append(choice)
        best = score
    return layout, added


def learn_from_demonstrations(demos: list[Demonstration], layout: LayoutConfig, *,
                              control_chunk_s: float = 0.01, touch: TouchRule = "down",
                              min_pose_count: int = MIN_POSE_COUNT,
                              min_pose_share: float = MIN_POSE_SHARE,
                              memory: MemoryConfig | None = None, stride: int | None = 1,
                              servo_speed_deg_s: float = 428.0) -> LearnedMemory:
    """The learned memory of the demonstrations in the layout (module docstring)."""
    if not demos:
        raise DemonstrationError("no demonstration to learn from")
    if any(s.kind == "side" for s in layout.segments):
        raise DemonstrationError("layout: a side segment is written by the turn stage, not "
                                 "sensed; learn in a layout without one")
    if stride is None:
        stride = servo_stride(demos, layout, servo_speed_deg_s)
    transitions, rare = _kept_transitions(demos, layout, stride, min_pose_count,
                                          min_pose_share)
    if not transitions:
        raise DemonstrationError(f"{demos[0].source}: the commanded pose never changes; "
                                 "there is no gait to learn")
    report = Resolution(transitions=len(transitions), rare_poses=rare)
    layout, report.grown_thresholds_m = grow_layout(layout, transitions)
    codec = PatternCodec.from_layout(layout)
    patterns = resolve(codec, transitions, report, touch)
    if len(patterns) > MAX_PATTERNS:
        raise DemonstrationError(
            f"{len(patterns)} cues to store, at most {MAX_PATTERNS} fit a config's gaits; "
            "the demonstrations command too many different poses (learn from fewer or more "
            "alike runs, or in a layout that tells fewer poses apart)")
    gaits = build_gaits(codec, patterns, report)
    if memory is not None:
        layout, report.grown_elements = grow_angle_code(layout, gaits, memory)
    start = joint_states(layout, demos[0].angles[:1])[0]
    start_pose = next((name for g in gaits for k, name in enumerate(g.patterns)
                       if tuple(g.legs[leg][k] for leg in LEGS) == start), gaits[0].patterns[0])
    phase = stride * _control_period(demos)
    phase_s = max(control_chunk_s, round(phase / control_chunk_s) * control_chunk_s)
    return LearnedMemory(layout, gaits, start_pose, round(phase_s, 6), report, stride,
                         tuple(transitions))


__all__ = [
    "Demonstration",
    "DemonstrationError",
    "LearnedMemory",
    "Resolution",
    "Transition",
    "joint_states",
    "learn_from_demonstrations",
    "transitions_of",
]
