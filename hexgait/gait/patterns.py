"""The pattern layout and the gait library: the mapping between a robot state (12 joint angles
in radians, 6 touch states, a distance in metres) and its ternary code, and the stored patterns
built from the gait tables.

A pattern is [current angles | touch | distance | next angles] (segment order from the
config). An angle code element is the product of pose variables; a variable is the signed
majority of the joint signs of its legs, 0 on a tie or when a joint sits in the dead band.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hexgait.config import GaitConfig, LayoutConfig
from hexgait.names import JOINTS, LEGS, joint_index, leg_state_high, leg_state_signs


@dataclass(frozen=True)
class Segment:
    name: str
    kind: str  # angles | touch | distance | mismatch | side
    time: str  # current | next
    start: int
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


@dataclass(frozen=True)
class RobotState:
    """What the robot senses: 12 joint angles (rad, order `names.JOINTS`), 6 touch states
    (order `names.LEGS`), the distance ahead in metres (nan: no reading)."""

    angles: np.ndarray
    touch: np.ndarray
    distance_m: float

    def __post_init__(self) -> None:
        angles = np.asarray(self.angles, dtype=float)
        touch = np.asarray(self.touch, dtype=bool)
        if angles.shape != (len(JOINTS),):
            raise ValueError(f"angles: expected {len(JOINTS)} joint angles, got shape "
                             f"{angles.shape}")
        if touch.shape != (len(LEGS),):
            raise ValueError(f"touch: expected {len(LEGS)} touch states, got shape {touch.shape}")
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "touch", touch)
        object.__setattr__(self, "distance_m", float(self.distance_m))


@dataclass(frozen=True)
class PatternCodec:
    """Encoder and decoder for one layout."""

    layout: LayoutConfig
    segments: tuple[Segment, ...]
    size: int
    #: (n_vars, 12) signed incidence: variable v collects sign * joint sign of its joints.
    variable_matrix: np.ndarray = field(repr=False)
    variable_names: tuple[str, ...] = ()
    #: For each angle-code element, the indices of its variables.
    element_terms: tuple[tuple[int, ...], ...] = ()
    #: (n_touch, 6) signed incidence of the touch groups; None: one element a foot.
    touch_groups: np.ndarray | None = field(default=None, repr=False)
    #: (n_vars, 12) signed incidence of the lift_high variables on the lift joints; None:
    #: the layout has none (a joint's only levels are up and down).
    high_matrix: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def from_layout(cls, layout: LayoutConfig) -> PatternCodec:
        names = tuple(layout.variables)
        var_matrix = np.zeros((len(names), len(JOINTS)))
        high_matrix = np.zeros((len(names), len(JOINTS)))
        for v, name in enumerate(names):
            var = layout.variables[name]
            for leg, sign in var.legs.items():
                if var.joint == "lift_high":
                    high_matrix[v, joint_index(leg, "lift")] = sign
                else:
                    var_matrix[v, joint_index(leg, var.joint)] = sign
        terms = tuple(tuple(names.index(t) for t in element) for element in layout.angle_code)
        segments, start = [], 0
        groups = None
        for seg in layout.segments:
            if seg.kind == "angles":
                size = len(terms)
            elif seg.kind == "touch":
                if seg.groups is not None:
                    groups = np.array([[group.get(leg, 0) for leg in LEGS]
                                       for group in seg.groups], dtype=float)
                size = len(LEGS) if groups is None else len(groups)
            elif seg.kind == "mismatch":
                size = len(seg.at_least or ())
            elif seg.kind == "side":
                size = seg.elements or 0
            else:
                size = len(seg.thresholds_m or ())
            segments.append(Segment(seg.name, seg.kind, seg.time, start, start + size))
            start += size
        return cls(layout, tuple(segments), start, var_matrix, names, terms, groups,
                   high_matrix if high_matrix.any() else None)

    # -- segments -----------------------------------------------------------------------------
    def segment(self, name: str) -> Segment:
        for seg in self.segments:
            if seg.name == name:
                return seg
        raise KeyError(f"no segment {name!r}; segments: {[s.name for s in self.segments]}")

    def _find(self, kind: str, time: str = "current") -> Segment:
        return next(s for s in self.segments if s.kind == kind and s.time == time)

    @functools.cached_property
    def current_angles(self) -> Segment:
        return self._find("angles", "current")

    @functools.cached_property
    def next_angles(self) -> Segment:
        return self._find("angles", "next")

    @functools.cached_property
    def touch(self) -> Segment:
        return self._find("touch")

    @functools.cached_property
    def distance(self) -> Segment:
        return self._find("distance")

    @functools.cached_property
    def mismatch(self) -> Segment | None:
        """The touch-against-lift segment, None when the layout has none (the default)."""
        return next((s for s in self.segments if s.kind == "mismatch"), None)

    @functools.cached_property
    def side(self) -> Segment | None:
        """The turn-side segment, None when the layout has none (the default). The codec
        leaves it 0 (a sensed state says nothing of a side); the turn stage fills it."""
        return next((s for s in self.segments if s.kind == "side"), None)

    def side_code(self, side: int | np.ndarray, angle_code: np.ndarray) -> np.ndarray:
        """The side segment of a side (+1 left, -1 right, 0 none) at a pose: the side times
        the first `elements` elements of the current angle code, (n,) or (B, n) for a
        scalar side and (A,) code or (B,) sides and (B, A) codes. A product with the pose,
        not the side repeated: a repeated side would make the current parts of the two turns'
        shared poses and the forward gait linearly dependent (T2 - T3R = F2 - T1R - F4 + T1
        on the cue), and the projector could not tell their next poses apart."""
        seg = self.side
        size = 0 if seg is None else seg.size
        code = np.asarray(angle_code, dtype=np.int8)[..., :size]
        return (np.sign(np.asarray(side))[..., None] * code).astype(np.int8)

    @property
    def cue_size(self) -> int:
        """Elements before the next-angles segment: what the robot senses."""
        return self.next_angles.start

    # -- angles -------------------------------------------------------------------------------
    @functools.cached_property
    def _joint_mids_deg(self) -> np.ndarray:
        a = self.layout.angles
        lift_mid = (a.lift_up_deg + a.lift_down_deg) / 2
        swing_mid = (a.swing_front_deg + a.swing_back_deg) / 2
        return np.array([lift_mid if j.endswith("_lift") else swing_mid for j in JOINTS])

    def joint_signs(self, angles_rad: np.ndarray) -> np.ndarray:
        """Each joint's sign: +1 up / front, -1 down / back, 0 inside the dead band (or nan).
        Takes (12,) or (B, 12) angles."""
        deg = np.degrees(np.asarray(angles_rad, dtype=float))
        off = deg - self._joint_mids_deg
        band = self.layout.angles.deadband_deg
        signs = np.where(off > band, 1, np.where(off < -band, -1, 0))
        return signs.astype(np.int8)  # nan compares false both ways: 0

    def high_signs(self, angles_rad: np.ndarray) -> np.ndarray:
        """Each lift joint's sign against the midpoint of lift_up_deg and lift_high_deg (+1:
        lifted high, 0 in the dead band), 0 for the swing joints; (12,) or (B, 12)."""
        a = self.layout.angles
        deg = np.degrees(np.asarray(angles_rad, dtype=float))
        is_lift = np.array([j.endswith("_lift") for j in JOINTS])
        if a.lift_high_deg is None:
            return np.zeros(deg.shape, dtype=np.int8)
        off = deg - (a.lift_up_deg + a.lift_high_deg) / 2
        band = a.deadband_deg
        signs = np.where(off > band, 1, np.where(off < -band, -1, 0))
        return np.where(is_lift, signs, 0).astype(np.int8)

    def code_from_joint_signs(self, signs: np.ndarray, high: np.ndarray | None = None
                              ) -> np.ndarray:
        """Angle codes from joint signs, (12,) -> (n,) or (B, 12) -> (B, n); `high`: the
        lift joints' high signs (`high_signs`), for layouts with lift_high variables."""
        signs = np.asarray(signs, dtype=float)
        fields = signs @ self.variable_matrix.T  # (..., n_vars)
        if self.high_matrix is not None and high is not None:
            fields = fields + np.asarray(high, dtype=float) @ self.high_matrix.T
        variables = np.sign(fields)
        # each element the product of its variables (all -1, 0 or 1: exact in any order),
        # gathered in one call; the padding index points at a column of ones
        padded = np.concatenate([variables, np.ones((*variables.shape[:-1], 1))], axis=-1)
        return np.prod(padded[..., self._term_index], axis=-1).astype(np.int8)

    @functools.cached_property
    def _term_index(self) -> np.ndarray:
        """(n_elements, most terms) the variables of each element, padded with n_vars."""
        width = max((len(t) for t in self.element_terms), default=0)
        pad = self.variable_matrix.shape[0]
        return np.array([list(t) + [pad] * (width - len(t)) for t in self.element_terms],
                        dtype=np.intp).reshape(len(self.element_terms), width)

    def encode_angles(self, angles_rad: np.ndarray) -> np.ndarray:
        high = self.high_signs(angles_rad) if self.high_matrix is not None else None
        return self.code_from_joint_signs(self.joint_signs(angles_rad), high)

    def decode_angles(self, code: np.ndarray) -> np.ndarray:
        """Target angles (rad) from angle codes, (n,) -> (12,) or (B, n) -> (B, 12); nan
        where the code says nothing."""
        code = np.asarray(code, dtype=float)
        variables = np.zeros((*code.shape[:-1], len(self.variable_names)))
        elements, single = self._single_terms
        variables[..., single] = code[..., elements]
        signs = variables @ self.variable_matrix  # each joint is carried by one variable
        a = self.layout.angles
        high, low = self._joint_levels_deg
        out = np.where(signs > 0, high, np.where(signs < 0, low, np.nan))
        if self.high_matrix is not None and a.lift_high_deg is not None:
            # a lifted joint whose lift_high variable reads +1 goes to the high level
            lifted_high = (variables @ self.high_matrix > 0) & (signs > 0)
            out = np.where(lifted_high, a.lift_high_deg, out)
        return np.radians(out)

    @functools.cached_property
    def _single_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """(elements, variables): the angle-code elements that are one variable, and it;
        of elements naming the same variable the last (as a loop over them would leave)."""
        last = {t[0]: e for e, t in enumerate(self.element_terms) if len(t) == 1}
        return (np.array(list(last.values()), dtype=np.intp),
                np.array(list(last.keys()), dtype=np.intp))

    @functools.cached_property
    def _joint_levels_deg(self) -> tuple[np.ndarray, np.ndarray]:
        """(high, low) (12,): each joint's angle for +1 (up, front) and -1 (down, back)."""
        a = self.layout.angles
        is_lift = np.array([j.endswith("_lift") for j in JOINTS])
        return (np.where(is_lift, a.lift_up_deg, a.swing_front_deg),
                np.where(is_lift, a.lift_down_deg, a.swing_back_deg))

    def pose_angles(self, leg_states: dict[str, str]) -> np.ndarray:
        """12 joint angles (rad) of a gait-table pose {leg: "UF" | "UB" | "DF" | "DB"}."""
        a = self.layout.angles
        out = np.empty(len(JOINTS))
        for leg in LEGS:
            lift, swing = leg_state_signs(leg_states[leg])
            up = a.lift_high_deg if leg_state_high(leg_states[leg]) else a.lift_up_deg
            out[joint_index(leg, "lift")] = up if lift > 0 else a.lift_down_deg
            out[joint_index(leg, "swing")] = a.swing_front_deg if swing > 0 else a.swing_back_deg
        return np.radians(out)

    # -- touch and distance -------------------------------------------------------------------
    def encode_touch(self, touch: np.ndarray) -> np.ndarray:
        """Touch code of (6,) or (B, 6) states: +1 touching, -1 not, per foot; with groups,
        each group's signed majority (0 on a tie)."""
        feet = np.where(np.asarray(touch, dtype=bool), 1, -1).astype(np.int8)
        if self.touch_groups is None:
            return feet
        return np.sign(feet @ self.touch_groups.T).astype(np.int8)

    def decode_touch(self, code: np.ndarray) -> np.ndarray:
        """Touch states from a code; a 0 element ("unknown") reads as not touching. With
        groups, each foot takes the sign of the first group that holds it."""
        code = np.asarray(code)
        if self.touch_groups is None:
            return code > 0
        feet = np.zeros(len(LEGS))
        for g in range(len(self.touch_groups) - 1, -1, -1):
            held = self.touch_groups[g] != 0
            feet = np.where(held, code[..., g] * self.touch_groups[g], feet)
        return feet > 0

    def encode_distance(self, distance_m: float | np.ndarray) -> np.ndarray:
        """Thermometer code: +1 where the distance is below the threshold; nan -> all 0.
        A scalar gives (n,), a (B,) array gives (B, n)."""
        d = np.asarray(distance_m, dtype=float)[..., None]
        thresholds = np.asarray(self.distance_thresholds)
        code = np.where(d < thresholds, 1, -1)
        return np.where(np.isnan(d), 0, code).astype(np.int8)

    def encode_mismatch(self, angles_rad: np.ndarray, touch: np.ndarray) -> np.ndarray:
        """Mismatch code of (B, 12) angles and (B, 6) touch states: per foot, touching while
        its lift reads up (`lifted`) or free while it reads down (`lowered`); element i is +1
        when at least at_least[i] feet mismatch, else -1. (B, 0) without the segment."""
        seg = next((s for s in self.layout.segments if s.kind == "mismatch"), None)
        touch = np.asarray(touch, dtype=bool)
        if seg is None:
            return np.zeros((touch.shape[0], 0), dtype=np.int8)
        lift_cols = [joint_index(leg, "lift") for leg in LEGS]
        lift = self.joint_signs(angles_rad)[..., lift_cols]
        return self.mismatch_code(self.mismatch_count(lift, touch, seg.feet or "lifted"))

    @staticmethod
    def mismatch_count(lift: np.ndarray, touch: np.ndarray, feet: str) -> np.ndarray:
        """Feet whose touch disagrees with their lift sign (0: dead band, never counted)."""
        lifted = (lift > 0) & touch
        lowered = (lift < 0) & ~touch
        count = {"lifted": lifted, "lowered": lowered, "both": lifted | lowered}[feet]
        return count.sum(axis=-1)

    def mismatch_code(self, count: np.ndarray | int) -> np.ndarray:
        """Thermometer code of mismatch counts, (B,) -> (B, n) or () -> (n,)."""
        seg = next(s for s in self.layout.segments if s.kind == "mismatch")
        c = np.asarray(count)[..., None]
        return np.where(c >= np.asarray(seg.at_least), 1, -1).astype(np.int8)

    @functools.cached_property
    def distance_thresholds(self) -> tuple[float, ...]:
        seg = next(s for s in self.layout.segments if s.kind == "distance")
        return tuple(seg.thresholds_m or ())

    def decode_distance(self, code: np.ndarray) -> tuple[float, float]:
        """The interval [low, high) of distances (m) consistent with a code (inf: no bound)."""
        low, high = 0.0, np.inf
        for value, threshold in zip(np.asarray(code), self.distance_thresholds, strict=True):
            if value > 0:
                high = min(high, threshold)
            elif value < 0:
                low = max(low, threshold)
        return low, high

    # -- whole patterns -----------------------------------------------------------------------
    def encode_state(self, state: RobotState) -> np.ndarray:
        """The cue of a sensed state: current segments filled, next angles 0 (unknown)."""
        return self.encode_states(state.angles[None], state.touch[None],
                                  np.array([state.distance_m]))[0]

    def encode_states(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                      ) -> np.ndarray:
        """Cues of B sensed states at once: angles (B, 12), touch (B, 6), distance (B,)."""
        angles = np.asarray(angles, dtype=float)
        x = np.zeros((angles.shape[0], self.size), dtype=np.int8)
        x[:, self.current_angles.slice] = self.encode_angles(angles)
        x[:, self.touch.slice] = self.encode_touch(touch)
        x[:, self.distance.slice] = self.encode_distance(np.asarray(distance_m, dtype=float))
        if self.mismatch is not None:
            x[:, self.mismatch.slice] = self.encode_mismatch(angles, touch)
        return x

    def decode_state(self, code: np.ndarray) -> RobotState:
        """The state a code describes (current part): angles, touch, a representative
        distance (the middle of its interval, or its lower bound plus 0.5 m when open)."""
        code = np.asarray(code)
        low, high = self.decode_distance(code[self.distance.slice])
        distance = (low + high) / 2 if np.isfinite(high) else low + 0.5
        return RobotState(self.decode_angles(code[self.current_angles.slice]),
                          self.decode_touch(code[self.touch.slice]), distance)

    def decode_next(self, code: np.ndarray) -> np.ndarray:
        """Target angles (rad) from recalled patterns' next part, (N,) or (B, N); nan: hold
        the joint."""
        return self.decode_angles(np.asarray(code)[..., self.next_angles.slice])

    def describe(self) -> list[dict[str, object]]:
        return [{"name": s.name, "size": s.size, "kind": s.kind, "time": s.time}
                for s in self.segments]


@dataclass(frozen=True)
class StoredPatterns:
    """The memorised patterns and where they come from."""

    names: tuple[str, ...]
    gait_of: tuple[str, ...]
    matrix: np.ndarray  # (P, N) int8
    #: Gait-table poses (leg -> state) of each pattern's current and next phase.
    current_poses: tuple[dict[str, str], ...]
    next_poses: tuple[dict[str, str], ...]

    def index(self, name: str) -> int:
        return self.names.index(name)


def gait_pose_angles(codec: PatternCodec, gait: GaitConfig) -> list[np.ndarray]:
    """12 joint angles (rad) of each phase of a gait table, in phase order."""
    return [codec.pose_angles({leg: gait.legs[leg][k] for leg in LEGS})
            for k in range(len(gait.patterns))]


def start_joint_angles(pose: str, gaits: Sequence[GaitConfig], codec: PatternCodec
                       ) -> np.ndarray:
    """Joint angles (rad) of a start pose (`start.pose`): zeros for the `home` keyframe, or
    the current pose of the stored pattern of that name in the gait table."""
    if pose == "home":
        return np.zeros(len(JOINTS))
    for gait in gaits:
        if pose in gait.patterns:
            return gait_pose_angles(codec, gait)[gait.patterns.index(pose)]
    raise ValueError(f"start.pose: no stored pattern {pose!r}")


def pose_touch(leg_states: dict[str, str]) -> np.ndarray:
    """Touch states of a gait-table pose: the feet that are down touch the ground."""
    return np.array([leg_state_signs(leg_states[leg])[0] < 0 for leg in LEGS])


def build_patterns(gaits: Sequence[GaitConfig], codec: PatternCodec) -> StoredPatterns:
    """Build the stored patterns from the gait tables in the codec's layout: pattern k of a
    gait is its phase k as the current pose and phase k + 1 (cyclically) as the next pose;
    a learned gait's `next` names the pattern whose current pose comes next instead, and its
    `touch` the touch stored with each phase instead of the feet that are down."""
    names, gait_of, rows, current, nxt = [], [], [], [], []
    pose_of = {name: {leg: gait.legs[leg][k] for leg in LEGS}
               for gait in gaits for k, name in enumerate(gait.patterns)}
    for gait in gaits:
        n = len(gait.patterns)
        poses = [pose_of[name] for name in gait.patterns]
        next_poses = ([poses[(k + 1) % n] for k in range(n)] if gait.next is None
                      else [pose_of[name] for name in gait.next])
        distance_code = codec.encode_distance(gait.distance_m)
        for k, name in enumerate(gait.patterns):
            x = np.zeros(codec.size, dtype=np.int8)
            x[codec.current_angles.slice] = codec.code_from_joint_signs(*_pose_signs(poses[k]))
            touch = (pose_touch(poses[k]) if gait.touch is None
                     else np.array([bit == "1" for bit in gait.touch[k]]))
            x[codec.touch.slice] = codec.encode_touch(touch)
            x[codec.distance.slice] = distance_code
            if codec.mismatch is not None:
                # the count the gait is stored with: what its ground makes the sensors say
                x[codec.mismatch.slice] = codec.mismatch_code(gait.mismatch_feet)
            if codec.side is not None:
                # the gait's own side, at its pose
                x[codec.side.slice] = codec.side_code(gait.side, x[codec.current_angles.slice])
            x[codec.next_angles.slice] = codec.code_from_joint_signs(
                *_pose_signs(next_poses[k]))
            names.append(name)
            gait_of.append(gait.name)
            rows.append(x)
            current.append(poses[k])
            nxt.append(next_poses[k])
    return StoredPatterns(tuple(names), tuple(gait_of), np.array(rows, dtype=np.int8),
                          tuple(current), tuple(nxt))


def _pose_signs(leg_states: dict[str, str]) -> tuple[np.ndarray, np.ndarray]:
    """Joint signs and lift-high signs (+1 for an H state, -1 otherwise) of a table pose."""
    signs = np.zeros(len(JOINTS), dtype=np.int8)
    high = np.zeros(len(JOINTS), dtype=np.int8)
    for leg in LEGS:
        lift, swing = leg_state_signs(leg_states[leg])
        signs[joint_index(leg, "lift")] = lift
        signs[joint_index(leg, "swing")] = swing
        high[joint_index(leg, "lift")] = 1 if leg_state_high(leg_states[leg]) else -1
    return signs, high


__all__ = [
    "PatternCodec",
    "RobotState",
    "Segment",
    "StoredPatterns",
    "build_patterns",
    "pose_touch",
]
