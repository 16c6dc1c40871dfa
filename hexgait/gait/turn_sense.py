"""The sensed turn (docs/irregular.md, issue 22 target 4): a sensing stage that chooses the
turn's side and length from the one front PSD's readings, and writes them into the cue so the
memory recalls the stored gait of that side (`turn_left`, side +1, or `turn_right`, side -1).

Per episode a small state machine (`TurnScan`), one step a recall:

- walking: a reading nearer than `near_m` starts a turn, to the side that last cleared if
  that turn ended less than `keep_steps` recalls ago (the obstacle is still being passed: no
  dithering), else to `first_side`;
- turning: while the beam is blocked (a reading nearer than `clear_m`) the turn goes on; if
  it is still blocked after `scan_steps` recalls of the turning gait, the turn flips to the
  other side once (the first side swept the beam along the obstacle instead of off it), and
  that side turns until clear;
- clearing: once the beam is clear the turn keeps on for the recalls that swing the body's
  half width past the last point seen, asin(half_width / d_last) / turn_deg_per_step
  (bounded by min/max_margin_steps): a nearer edge needs a longer turn; then it walks;
- sweeping (`sweep_every` > 0, off by default): at the start and after that many recalls
  of walking, the
  scan turns `sweep_steps` recalls left, twice that right and back, so the narrow beam looks
  beside the path; a near reading there turns away from the side it looked to, a blocked one
  (nearer than `clear_m`) on one side only turns away from it for the margin of its distance.

The stage writes the side segment (the side times the current angle code, +1 left, -1 right,
0 walking) and, while turning with the beam clear, the distance code of the stored turning
gait. What is walked stays the recall's choice: after a flip the memory leaves the old side's
turn at a pose it shares with the other turn (T2 = T3R, T3 = T2R) or with the forward gait;
the stage only senses and remembers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from hexgait.config import GaitConfig, TurnSenseConfig
from hexgait.gait.patterns import gait_pose_angles

if TYPE_CHECKING:
    from hexgait.gait.patterns import PatternCodec

#: What the stage writes into the distance segment: the codec's encoding of the reading, or
#: the stored turning gait's code (clear but still turning).
DistanceWrite = Literal["sensed", "turn"]
WALK, TURN, SWEEP = "walk", "turn", "sweep"


@dataclass
class TurnScan:
    """One episode's scan. `sense` takes the reading before a recall and says which side the
    cue carries and what its distance segment holds; `recalled` takes the side of the gait
    the memory recalled (+1, -1, 0 walking)."""

    settings: TurnSenseConfig
    mode: str = WALK
    side: int = 0  # the side being turned, 0 walking
    flipped: bool = False  # this turn flipped once already
    turned: int = 0  # recalls of this side's turning gait since the turn (or flip) started
    last_near_m: float = math.inf  # the last blocked reading of this turn
    margin: int | None = None  # turning recalls still to go once clear; None: blocked
    last_side: int = 0  # the side the last turn ended on
    since_turn: int = 1 << 30  # recalls since the last turn ended
    turns: list[int] = field(default_factory=list)  # side of each turn ended (for studies)
    #: Recalls walking since the last turn or sweep; an episode starts with a sweep (it has
    #: not looked beside the path yet).
    walked: int = 1 << 30
    plan: list[int] = field(default_factory=list)  # a sweep's turning recalls still to go
    offset: int = 0  # a sweep's turning recalls so far, signed: where the beam looks
    seen: dict[int, float] = field(default_factory=dict)  # a sweep's blocked readings by side
    sweeps: int = 0  # sweeps started (for studies)
    since_seen: int = 1 << 30  # recalls since the beam last read anything (a finite reading)

    @property
    def first(self) -> int:
        return 1 if self.settings.first_side == "left" else -1

    def margin_steps(self, distance_m: float) -> int:
        """Turning recalls once clear: the angle that puts the body's half width beside the
        last point seen at `distance_m`, in recalls of the turning gait."""
        s = self.settings
        ratio = min(1.0, s.half_width_m / max(distance_m, 1e-6))
        steps = math.ceil(math.degrees(math.asin(ratio)) / s.turn_deg_per_step - 1e-9)
        return int(min(max(steps, s.min_margin_steps), s.max_margin_steps))

    def sense(self, distance_m: float) -> tuple[int, DistanceWrite]:
        s = self.settings
        near = bool(distance_m < s.near_m)  # nan, inf: nothing near
        self.since_seen = 0 if math.isfinite(distance_m) else self.since_seen + 1
        if self.mode == WALK:
            self.since_turn += 1
            self.walked += 1
            if not near:
                quiet = s.sweep_seen_steps and self.since_seen > s.sweep_seen_steps
                if not s.sweep_every or self.walked < s.sweep_every or quiet:
                    return 0, "sensed"
                k = s.sweep_steps
                self.mode, self.offset, self.seen = SWEEP, 0, {}
                self.plan = [1] * k + [-1] * (2 * k) + [1] * k
                self.sweeps += 1
            else:
                self.mode = TURN
                kept = self.last_side != 0 and self.since_turn <= s.keep_steps
                self.side = self.last_side if kept else self.first
                self.flipped, self.turned, self.margin = False, 0, None
        if self.mode == SWEEP:
            look = int(np.sign(self.offset))
            if near:  # seen looking to one side: turn away from it (no flip needed)
                self.mode, self.turned, self.margin = TURN, 0, None
                self.side, self.flipped = (-look, True) if look else (self.first, False)
            else:
                if look and distance_m < s.clear_m:
                    self.seen[look] = min(self.seen.get(look, math.inf), float(distance_m))
                if self.plan:
                    return self.plan[0], "turn"
                self.mode, self.walked = WALK, 0
                if len(self.seen) != 1:
                    return 0, "sensed"
                # a box beside the path, seen on one side only: turn away from it
                ((look, seen_m),) = self.seen.items()
                self.mode, self.side, self.flipped, self.turned = TURN, -look, True, 0
                self.last_near_m, self.margin = seen_m, self.margin_steps(seen_m)
                return self.side, "turn"
        blocked = bool(distance_m < s.clear_m)
        if blocked:
            self.last_near_m = float(distance_m)
            self.margin = None
            if not self.flipped and self.turned >= s.scan_steps:
                self.side, self.flipped, self.turned = -self.side, True, 0
        elif self.margin is None:
            self.margin = self.margin_steps(self.last_near_m)
        if self.margin is not None and self.margin <= 0:
            self.mode, self.last_side, self.since_turn, self.walked = WALK, self.side, 0, 0
            self.turns.append(self.side)
            self.side = 0
            return 0, "sensed"
        return self.side, ("sensed" if near else "turn")  # blocked farther: still turning

    def recalled(self, side: int) -> None:
        if self.mode == SWEEP and self.plan and side == self.plan[0]:
            self.plan.pop(0)
            self.offset += side
        if self.mode == TURN and side == self.side:
            self.turned += 1
            if self.margin is not None:
                self.margin -= 1


class TurnSense:
    """The sensing stage (`gait.sensing.SensingStage`) of `sensing.turn`: a `TurnScan` per
    episode, writing the side and distance segments of each cue."""

    #: At most this many recalls a finished turn is carried on to reach a walking pose (a
    #: turning cycle has four poses).
    MAX_CARRY = 4

    def __init__(self, settings: TurnSenseConfig, codec: PatternCodec,
                 gait_sides: dict[str, int], turn_distance_m: float,
                 walking_codes: frozenset[bytes] = frozenset()) -> None:
        if codec.side is None:
            raise ValueError("sensing.turn needs a side segment in layout.segments")
        self.settings = settings
        self.codec = codec
        self.gait_sides = gait_sides
        self.turn_code = codec.encode_distance(turn_distance_m)
        #: the current angle codes of the walking gaits' poses: a turn ends cleanly only
        #: there (elsewhere a cue with no side is between a turning and a walking pattern,
        #: and the recall mixes them for a step)
        self.walking_codes = walking_codes
        self.scans: list[TurnScan] = []
        self.carried: list[tuple[int, int]] = []  # per episode: (side last written, carries)

    @classmethod
    def from_parts(cls, settings: TurnSenseConfig, gaits: Sequence[GaitConfig],
                   codec: PatternCodec) -> TurnSense:
        """The stage of `sensing.turn` for a gait table (each gait's `side`) and its layout."""
        sides = {g.name: int(g.side) for g in gaits}
        turning = [g.distance_m for g in gaits if g.side != 0]
        walking = frozenset(codec.encode_angles(a[None])[0].tobytes()
                            for g in gaits if g.side == 0 for a in gait_pose_angles(codec, g))
        return cls(settings, codec, sides, min(turning), walking)

    def reset(self, batch: int) -> None:
        self.scans = [TurnScan(self.settings) for _ in range(batch)]
        self.carried = [(0, 0)] * batch

    def cue(self, cues: np.ndarray, angles: np.ndarray, touch: np.ndarray,
            distance_m: np.ndarray) -> np.ndarray:
        if len(self.scans) != len(cues):
            self.reset(len(cues))
        side_seg, dist_seg = self.codec.side, self.codec.distance
        angle_seg = self.codec.current_angles
        assert side_seg is not None
        for i, scan in enumerate(self.scans):
            side, write = scan.sense(float(distance_m[i]))
            last, carries = self.carried[i]
            pose = cues[i, angle_seg.slice]
            if (side == 0 and last != 0 and carries < self.MAX_CARRY and self.walking_codes
                    and pose.tobytes() not in self.walking_codes):
                side, write, carries = last, "turn", carries + 1  # on to a walking pose
            else:
                carries = 0
            self.carried[i] = (side, carries)
            cues[i, side_seg.slice] = self.codec.side_code(side, pose)
            if write == "turn":
                cues[i, dist_seg.slice] = self.turn_code
        return cues

    def observe(self, done: object, gaits: Sequence[str]) -> None:
        """`done`: the recall's Completions (unused: the gait names say the side)."""
        for scan, gait in zip(self.scans, gaits, strict=True):
            scan.recalled(self.gait_sides.get(gait, 0))


__all__ = ["TurnScan", "TurnSense"]
