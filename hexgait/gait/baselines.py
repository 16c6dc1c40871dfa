"""Baseline controllers beside the Associatron, behind the same `GaitController` interface and
loop (docs/controllers.md): `tripod`, the gait tables' poses in fixed order with a reactive
distance rule, and `cpg`, one phase oscillator a leg coupled into the walking table's rhythm
with Walknet-style touch and position reflexes and the same rule. `build_controller` makes
the config's `controller.kind`. Pure numpy; per-episode state lives in arrays over the batch,
set by `reset(B)`, so the same config and seed give the same numbers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hexgait.config import AngleTable, CpgControllerConfig, ExperimentConfig, GaitConfig
from hexgait.gait.controller import GaitController
from hexgait.gait.memory import Completion, Completions, GaitMemory
from hexgait.gait.patterns import (
    PatternCodec,
    RobotState,
    StoredPatterns,
    build_patterns,
    gait_pose_angles,
)
from hexgait.gait.switching import turning_gaits
from hexgait.gait.teaching import TeachingController
from hexgait.names import LEGS, joint_index, leg_state_signs

#: `recall_status` of a baseline's step: nothing was recalled.
NO_RECALL = -1

#: CPG leg modes.
STANCE, SWING, SEARCH = 0, 1, 2

TWO_PI = 2 * math.pi


def build_controller(config: ExperimentConfig) -> GaitController:
    """The controller `controller.kind` names: the Associatron's memory or a baseline. The
    memory keeps only `learning.online.start_with`'s patterns when it names some, and is
    taught while walking by `learning.online.teacher` when there is one (`gait.teaching`)."""
    kind = config.controller.kind
    if kind == "tripod":
        return TripodController.from_config(config)
    if kind == "cpg":
        return CpgController.from_config(config)
    memory = GaitMemory.from_config(config)
    learning = config.learning.online
    if learning.start_with is not None:
        memory = memory.keeping(learning.start_with)
    if learning.teacher is None:
        return memory
    return TeachingController(memory, TripodController.from_config(config), learning)


def walking_and_turning(gaits: Sequence[GaitConfig], turning: frozenset[str]
                        ) -> tuple[GaitConfig, GaitConfig]:
    """The first walking gait and the first turning gait of the gait table."""
    return (next(g for g in gaits if g.name not in turning),
            next(g for g in gaits if g.name in turning))


def _pattern_offsets(gaits: Sequence[GaitConfig]) -> dict[str, int]:
    """The index of each gait's first stored pattern (`build_patterns` keeps table order)."""
    out, start = {}, 0
    for gait in gaits:
        out[gait.name] = start
        start += len(gait.patterns)
    return out


@dataclass
class _Baseline:
    """What both baselines share: the codec and stored patterns (for the records' names),
    the turning gaits, the batch size of the running episodes, and how a step becomes
    `Completions`."""

    codec: PatternCodec
    patterns: StoredPatterns
    turning: frozenset[str]  # the gait table's turning gaits (`switching.turning_gaits`)
    batch: int = field(default=0, init=False)

    def _check(self, angles: np.ndarray) -> None:
        if angles.shape[0] != self.batch:
            raise ValueError(f"complete_batch got {angles.shape[0]} robots after "
                             f"reset({self.batch}); call reset(B) at the start of each run")

    def _completions(self, angles: np.ndarray, touch: np.ndarray, distance: np.ndarray,
                     nearest: np.ndarray, targets: np.ndarray) -> Completions:
        """The records' view of one step: the sensed cue with the commanded pose's code as its
        next angles, the gait-table pattern it stands for, no recall (similarity NaN)."""
        states = self.codec.encode_states(angles, touch, distance)
        states[:, self.codec.next_angles.slice] = self.codec.encode_angles(targets)
        b = len(states)
        nan = np.full(b, np.nan)
        return Completions(states, np.zeros(b, np.int64), np.full(b, NO_RECALL, np.int8),
                           nearest.astype(np.int64), nan, nan.copy(), targets)

    def complete(self, state: RobotState) -> Completion:
        """One robot: a batch of one (after `reset(1)`), by the subclass's `complete_batch`."""
        return self.complete_batch(state.angles[None], state.touch[None],  # type: ignore
                                   np.array([state.distance_m]))[0]

    def pattern_name(self, index: int) -> str:
        return self.patterns.names[index]

    def gait_name(self, index: int) -> str:
        return self.patterns.gait_of[index]


def _turn_wanted(distance: np.ndarray, below_m: float) -> np.ndarray:
    """The distance rule: turn while the reading is below the threshold (no reading, nan or
    inf, is no obstacle)."""
    return np.asarray(distance, dtype=float) < below_m  # nan compares false


# -------------------------------------------------------------------------------------------
# tripod: the tables in fixed order


@dataclass
class TripodController(_Baseline):
    """The walking table's poses in fixed order, one a control step; while the distance reads
    below `turn_below_m`, the turning table's. The tables change at a pose they share (the
    default's F4 = T1); tables that share none change at the end of a cycle."""

    below_m: float = 0.30
    poses: np.ndarray = field(default_factory=lambda: np.zeros((2, 1, 12)))  # (2, n, 12) rad
    lengths: np.ndarray = field(default_factory=lambda: np.ones(2, np.int64))
    shared: np.ndarray = field(default_factory=lambda: np.zeros((2, 1), np.int64))
    first: np.ndarray = field(default_factory=lambda: np.zeros(2, np.int64))  # pattern offsets
    start: tuple[int, int] = (0, 0)  # (table, phase) of the start pose
    table: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (B,) 0 walk
    phase: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (B,) pose now

    @classmethod
    def from_config(cls, config: ExperimentConfig) -> TripodController:
        codec = PatternCodec.from_layout(config.layout)
        turning = turning_gaits(config.gaits, config.layout)
        walk, turn = walking_and_turning(config.gaits, turning)
        tables = (walk, turn)
        n = max(len(g.patterns) for g in tables)
        poses = np.zeros((2, n, 12))
        states = []
        for t, gait in enumerate(tables):
            poses[t, :len(gait.patterns)] = gait_pose_angles(codec, gait)
            states.append([tuple(gait.legs[leg][k] for leg in LEGS)
                           for k in range(len(gait.patterns))])
        # shared[t, k]: the phase of the other table with the same pose as phase k of t, or -1
        shared = np.full((2, n), -1, np.int64)
        for t in range(2):
            for k, pose in enumerate(states[t]):
                if pose in states[1 - t]:
                    shared[t, k] = states[1 - t].index(pose)
        offsets = _pattern_offsets(config.gaits)
        start = (0, len(walk.patterns) - 1)  # home: the first command is the table's phase 1
        for t, gait in enumerate(tables):
            if config.start.pose in gait.patterns:
                start = (t, gait.patterns.index(config.start.pose))
        return cls(codec, build_patterns(config.gaits, codec), turning,
                   below_m=config.controller.tripod.turn_below_m, poses=poses,
                   lengths=np.array([len(g.patterns) for g in tables]), shared=shared,
                   first=np.array([offsets[g.name] for g in tables]), start=start)

    def reset(self, batch: int) -> None:
        self.batch = batch
        self.table = np.full(batch, self.start[0], np.int64)
        self.phase = np.full(batch, self.start[1], np.int64)

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                       ) -> Completions:
        angles = np.asarray(angles, dtype=float)
        self._check(angles)
        want = _turn_wanted(distance_m, self.below_m).astype(np.int64)
        change = want != self.table
        other = self.shared[self.table, self.phase]
        if (self.shared >= 0).any():
            go = change & (other >= 0)
            self.phase = np.where(go, other, self.phase)
        else:  # no shared pose: the other table from its first phase, after a whole cycle
            go = change & (self.phase == self.lengths[self.table] - 1)
            self.phase = np.where(go, self.lengths[want] - 1, self.phase)
        self.table = np.where(go, want, self.table)
        nearest = self.first[self.table] + self.phase  # pattern k: pose k now, k + 1 next
        self.phase = (self.phase + 1) % self.lengths[self.table]
        targets = self.poses[self.table, self.phase]
        return self._completions(angles, touch, distance_m, nearest, targets)

    def follow(self, targets: np.ndarray) -> None:
        """Take the pose each robot was commanded instead, (B, 12) rad, as its phase (a
        teacher following the memory it teaches, `gait.teaching`): the table the robot is
        in when the pose is in it, else the other; a pose of neither table (a held joint,
        nan) leaves the robot's phase as it is."""
        targets = np.asarray(targets, dtype=float)
        n = self.poses.shape[1]
        valid = np.arange(n)[None, :] < self.lengths[:, None]  # (2, n)
        same = np.isclose(self.poses[None], targets[:, None, None]).all(axis=-1) & valid
        for b in range(len(targets)):
            for t in (int(self.table[b]), 1 - int(self.table[b])):
                hits = np.flatnonzero(same[b, t])
                if hits.size:
                    self.table[b], self.phase[b] = t, hits[0]
                    break


# -------------------------------------------------------------------------------------------
# cpg: coupled phase oscillators with touch and position reflexes


def stance_starts(gait: GaitConfig) -> np.ndarray:
    """Per leg, the table phase at which its foot comes down (a D state after a U one)."""
    out = np.zeros(len(LEGS), np.int64)
    for i, leg in enumerate(LEGS):
        states = gait.legs[leg]
        n = len(states)
        out[i] = next((k for k in range(n) if states[k][0] == "D" and states[k - 1][0] == "U"), 0)
    return out


def stance_directions(gait: GaitConfig) -> np.ndarray:
    """Per leg, +1 when its foot moves front to back on the ground in the table (it pushes the
    body forward), -1 when back to front; the sign of the swing changes into down states."""
    out = np.ones(len(LEGS))
    for i, leg in enumerate(LEGS):
        states = gait.legs[leg]
        vote = 0
        for k in range(len(states)):
            before, now = leg_state_signs(states[k - 1]), leg_state_signs(states[k])
            if now[0] < 0 and before[1] != now[1]:
                vote += before[1] - now[1]  # F -> B: +2, B -> F: -2
        out[i] = -1.0 if vote < 0 else 1.0
    return out


@dataclass
class CpgController(_Baseline):
    """Six phase oscillators, phi_i in [0, 2 pi]: stance while phi < 2 pi duty, swing after,
    coupled so that phi_j - phi_i tends to psi_i - psi_j (psi from the walking table's
    touch-down phases: the tripod rhythm). Reflexes on the sensed state (docs/controllers.md):
    a stance leg lifts off only at its posterior extreme (position cue) with `min_support`
    other feet touching (load cue), and waits there until both hold; a swing leg starts its
    stance when its foot touches while lowering; a swing that ends without touch searches,
    extending the leg until it touches. While the distance reads below `turn_below_m`, each leg
    takes the turning table's stance direction at its next lift-off."""

    dt: float = 0.05
    psi: np.ndarray = field(default_factory=lambda: np.zeros(6))
    walk_dirs: np.ndarray = field(default_factory=lambda: np.ones(6))
    turn_dirs: np.ndarray = field(default_factory=lambda: np.ones(6))
    first: np.ndarray = field(default_factory=lambda: np.zeros(2, np.int64))
    lengths: np.ndarray = field(default_factory=lambda: np.ones(2, np.int64))
    theta0: float = 0.0
    phi: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    mode: np.ndarray = field(default_factory=lambda: np.zeros((0, 6), np.int8))
    direction: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    lift: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))  # deg, stance / search
    params: CpgControllerConfig = field(kw_only=True)  # the config's controller.cpg
    angles: AngleTable = field(kw_only=True)  # the layout's angles (the legs' geometry)

    @classmethod
    def from_config(cls, config: ExperimentConfig) -> CpgController:
        codec = PatternCodec.from_layout(config.layout)
        turning = turning_gaits(config.gaits, config.layout)
        walk, turn = walking_and_turning(config.gaits, turning)
        n = len(walk.patterns)
        offsets = _pattern_offsets(config.gaits)
        k0 = walk.patterns.index(config.start.pose) if config.start.pose in walk.patterns else 0
        return cls(codec, build_patterns(config.gaits, codec), turning,
                   params=config.controller.cpg, angles=config.layout.angles,
                   dt=config.controller.cpg.control_period_s, psi=TWO_PI * stance_starts(walk) / n,
                   walk_dirs=stance_directions(walk), turn_dirs=stance_directions(turn),
                   first=np.array([offsets[walk.name], offsets[turn.name]]),
                   lengths=np.array([n, len(turn.patterns)]), theta0=TWO_PI * k0 / n)

    def reset(self, batch: int) -> None:
        """Every leg where the start pose's table phase puts it, on the walking directions."""
        self.batch = batch
        phi = np.mod(self.theta0 - self.psi, TWO_PI)
        self.phi = np.tile(phi, (batch, 1))
        self.mode = np.where(self.phi < TWO_PI * self.params.duty, STANCE, SWING
                             ).astype(np.int8)
        self.direction = np.tile(self.walk_dirs, (batch, 1))
        self.lift = np.full((batch, 6), self.angles.lift_down_deg)

    # -- the pieces, each usable alone (the reflex tests call them) --------------------------
    def _geometry(self) -> tuple[float, float, float, float]:
        a = self.angles
        return ((a.swing_front_deg + a.swing_back_deg) / 2,
                (a.swing_front_deg - a.swing_back_deg) / 2, a.lift_up_deg, a.lift_down_deg)

    def reflexes(self, swing_deg: np.ndarray, touch: np.ndarray, turn: np.ndarray) -> None:
        """Mode changes from the sensed swing angles (deg, (B, 6)) and touch (B, 6)."""
        p = self.params
        mid, amp, _, down = self._geometry()
        touch = np.asarray(touch, dtype=bool)
        support = touch.sum(axis=1, keepdims=True) - touch  # the other feet on the ground
        at_pep = self.direction * (swing_deg - mid) <= -(amp - p.pep_margin_deg)
        lift_off = (self.mode == STANCE) & at_pep & (support >= p.min_support)
        dirs = np.where(turn[:, None], self.turn_dirs, self.walk_dirs)
        self.phi = np.where(lift_off, np.maximum(self.phi, TWO_PI * p.duty), self.phi)
        self.direction = np.where(lift_off, dirs, self.direction)
        self.lift = np.where(lift_off, down, self.lift)
        lowering = (self.mode == SWING) & (self._swing_progress() >= 1 - p.lower_fraction)
        touch_down = (lowering | (self.mode == SEARCH)) & touch
        self.phi = np.where(touch_down, 0.0, self.phi)
        # a leg that was lowering takes the stance height; a searching one keeps its reach
        self.lift = np.where(touch_down & lowering, down, self.lift)
        self.mode = np.where(lift_off, SWING, np.where(touch_down, STANCE, self.mode)
                             ).astype(np.int8)

    def advance(self) -> None:
        """The oscillators over one control period (Euler, `substeps` steps), with the holds:
        a stance leg waits at its stance end for the cues, a swing leg that reaches its end
        without touch searches, a searching leg extends."""
        p = self.params
        omega = TWO_PI / p.period_s
        h = self.dt / p.substeps
        wanted = self.psi[:, None] - self.psi[None, :]  # [i, j]: phi_j - phi_i tends to this
        stance_end = TWO_PI * p.duty
        for _ in range(p.substeps):
            diff = self.phi[:, None, :] - self.phi[:, :, None] - wanted[None]
            dphi = omega + p.coupling_per_s / (len(LEGS) - 1) * np.sin(diff).sum(axis=2)
            phi = self.phi + h * np.maximum(dphi, 0.0)  # the rhythm never runs backwards
            phi = np.where(self.mode == STANCE, np.minimum(phi, stance_end), phi)
            self.phi = np.where(self.mode == SEARCH, TWO_PI, np.minimum(phi, TWO_PI))
        ended = (self.mode == SWING) & (self.phi >= TWO_PI)
        _, _, _, down = self._geometry()
        self.lift = np.where(ended, down, self.lift)
        self.mode = np.where(ended, SEARCH, self.mode).astype(np.int8)
        extended = np.maximum(self.lift - p.search_deg_s * self.dt, p.search_limit_deg)
        self.lift = np.where(self.mode == SEARCH, extended, self.lift)

    def _swing_progress(self) -> np.ndarray:
        duty = self.params.duty
        return np.clip((self.phi - TWO_PI * duty) / (TWO_PI * (1 - duty)), 0.0, 1.0)

    def targets_deg(self) -> tuple[np.ndarray, np.ndarray]:
        """(swing, lift) targets (deg, (B, 6)) of the legs' phases and modes."""
        p = self.params
        mid, amp, up, down = self._geometry()
        d = self.direction
        u = np.clip(self.phi / (TWO_PI * p.duty), 0.0, 1.0)
        v = self._swing_progress()
        f = p.lower_fraction
        ramp = np.clip((v - f) / (1 - 2 * f), 0.0, 1.0)  # lift first, swing, then lower
        in_air = np.where(self.mode == SWING, mid - d * amp * (1 - 2 * ramp), mid + d * amp)
        swing = np.where(self.mode == STANCE, mid + d * amp * (1 - 2 * u), in_air)
        lift = np.where(self.mode == SWING, np.where(v < 1 - f, up, down), self.lift)
        return swing, lift

    def reference_phase(self) -> np.ndarray:
        """(B,) the rhythm's common phase: the mean direction of phi_i + psi_i."""
        z = np.exp(1j * (self.phi + self.psi)).sum(axis=1)
        return np.mod(np.angle(z), TWO_PI)

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance_m: np.ndarray
                       ) -> Completions:
        angles = np.asarray(angles, dtype=float)
        self._check(angles)
        swing_idx = [joint_index(leg, "swing") for leg in LEGS]
        lift_idx = [joint_index(leg, "lift") for leg in LEGS]
        turn = _turn_wanted(distance_m, self.params.turn_below_m)
        self.reflexes(np.degrees(angles[:, swing_idx]), touch, turn)
        self.advance()
        swing, lift = self.targets_deg()
        targets = np.empty_like(angles)
        targets[:, swing_idx] = np.radians(swing)
        targets[:, lift_idx] = np.radians(lift)
        table = turn.astype(np.int64)
        k = np.floor(self.reference_phase() / TWO_PI * self.lengths[0]).astype(np.int64)
        nearest = self.first[table] + np.minimum(k, self.lengths[table] - 1)
        return self._completions(angles, touch, distance_m, nearest, targets)
