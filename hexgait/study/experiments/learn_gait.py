"""The gait `hexgait learn search` varies, and the memory it is stored in
(docs/learning_search.md; the search itself is `learn_search`).

A candidate is a point x of the unit box, turned into a discrete gait table:

- the number of time slots of one cycle (4, 6 or 8);
- for every pose variable of the base layout that carries lift or swing joints (walsh63's
  `tripod_lift` and its four swing groups) an arc of the cycle where it reads +1: its start
  (the first lift variable's start is 0: a common rotation changes nothing) and its length
  (1/4 to 3/4 of the cycle); a leg's lift and swing at a slot are its variable's sign times
  the leg's sign, so every pose the table holds is one the base layout can encode and
  decode;
- for every group of legs one lift variable lifts together (`tripod_lift`: L1 R2 L3 and R1
  L2 R3), which of its lifted slots are lifted high (state H): a window of each run of up
  slots, by start and length in shares of the run;
- the high lift angle, `layout.angles.lift_high_deg` (only the new gait has H states, so
  the level is the new gait's alone), between 0.5 deg above the codec's minimum
  (`lift_up_deg + 2 deadband_deg`) and the lift joint's limit;
- how many copies of the mismatch bit the cue carries (its weight against the pose).

Slots that repeat the slot before are merged (the memory cannot hold a pose); a table whose
cycle visits a pose twice is infeasible (one cue, two next poses), as is one the config
refuses. The memory is the base layout plus a `lift_high` variable per lifted group, the
mismatch segment and as many angle-code products (high x base variables, then base products)
as the stored cues need to be completed exactly (`extend_layout`)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hexgait.config import (
    ExperimentConfig,
    GaitConfig,
    LayoutConfig,
    SegmentConfig,
    VariableConfig,
    with_overrides,
)
from hexgait.names import LEGS
from hexgait.reading import ConfigError

#: Time slots per cycle the first parameter chooses among.
SLOTS = (4, 6, 8)
#: The lift joint's upper limit (models/hexapod.xml, class lift: range -30..45 deg).
LIFT_LIMIT_DEG = 45.0
#: Mismatch bits in the cue: 1..MAX_COPIES.
MAX_COPIES = 16
#: The most angle-code elements a layout may have (config: layout.angle_code).
MAX_ELEMENTS = 64
#: The new gait's name and its patterns' prefix (S1, S2, ...).
GAIT_NAME = "learned"
PATTERN_PREFIX = "S"
#: An arc's length for lift and swing variables: LOW + SPAN x.
ARC_LOW, ARC_SPAN = 0.25, 0.5


class Infeasible(ValueError):
    """A candidate that is no usable gait: why, in a few words."""


@dataclass(frozen=True)
class Candidate:
    """A decoded point: the gait table (leg -> a state a phase), the high lift angle and the
    mismatch copies; `key` names it (the same table, angle and copies, the same key)."""

    legs: dict[str, tuple[str, ...]]
    lift_high_deg: float
    copies: int

    @property
    def phases(self) -> int:
        return len(next(iter(self.legs.values())))

    @property
    def key(self) -> str:
        table = " ".join(f"{leg}:{','.join(self.legs[leg])}" for leg in LEGS)
        return f"{table} | high {self.lift_high_deg:g} | copies {self.copies}"

    def gait(self, distance_m: float, mismatch_feet: int) -> GaitConfig:
        names = tuple(f"{PATTERN_PREFIX}{k + 1}" for k in range(self.phases))
        return GaitConfig(name=GAIT_NAME, patterns=names, distance_m=distance_m,
                          legs=dict(self.legs), mismatch_feet=mismatch_feet)


@dataclass(frozen=True)
class Cue:
    """The sensing that selects the new gait: at least `at_least` feet of kind `feet`
    mismatching (touch against the lift), chosen from the sensed counts (`choose_cue`)."""

    feet: str
    at_least: int


def _carriers(layout: LayoutConfig, joint: str) -> list[tuple[str, dict[str, int]]]:
    return [(name, dict(v.legs)) for name, v in layout.variables.items() if v.joint == joint]


@dataclass(frozen=True)
class GaitSpace:
    """What the search varies for one base memory (`space(base)`)."""

    lift_vars: tuple[tuple[str, dict[str, int]], ...]
    swing_vars: tuple[tuple[str, dict[str, int]], ...]
    #: (new lift_high variable name, the legs it lifts high, the lift variable and sign)
    groups: tuple[tuple[str, tuple[str, ...], str, int], ...]
    lift_high_low_deg: float

    @property
    def names(self) -> list[str]:
        """One name per parameter, in order (the history's columns)."""
        out = ["slots"]
        for k, (name, _) in enumerate(self.lift_vars):
            out += ([f"{name}.start"] if k else []) + [f"{name}.length"]
        for name, _ in self.swing_vars:
            out += [f"{name}.start", f"{name}.length"]
        for name, *_ in self.groups:
            out += [f"{name}.start", f"{name}.length"]
        return [*out, "lift_high_deg", "copies"]

    @property
    def dim(self) -> int:
        return len(self.names)

    def lift_high_deg(self, x: float) -> float:
        """The high lift of parameter x in [0, 1], rounded to 0.5 deg."""
        value = self.lift_high_low_deg + min(max(x, 0.0), 1.0) * (
            LIFT_LIMIT_DEG - self.lift_high_low_deg)
        return min(max(round(value * 2) / 2, math.ceil(self.lift_high_low_deg * 2) / 2),
                   LIFT_LIMIT_DEG)

    def decode(self, x: Sequence[float]) -> Candidate:
        """The candidate of point x (clipped to the unit box); Infeasible when its table
        visits a pose twice or holds fewer than 2 poses."""
        x = [min(max(float(v), 0.0), 1.0) for v in x]
        if len(x) != self.dim:
            raise ValueError(f"expected {self.dim} parameters, got {len(x)}")
        it = iter(x)
        slots = SLOTS[min(int(next(it) * len(SLOTS)), len(SLOTS) - 1)]
        signs: dict[str, np.ndarray] = {}
        for k, (name, _) in enumerate(self.lift_vars):
            start = next(it) if k else 0.0
            signs[name] = _arc(slots, start, ARC_LOW + ARC_SPAN * next(it))
        for name, _ in self.swing_vars:
            start = next(it)
            signs[name] = _arc(slots, start, ARC_LOW + ARC_SPAN * next(it))
        high: dict[str, np.ndarray] = {}
        for name, _legs, var, sign in self.groups:
            up = signs[var] * sign > 0
            high[name] = _window(up, next(it), next(it))
        lift_high = self.lift_high_deg(next(it))
        copies = 1 + round(next(it) * (MAX_COPIES - 1))
        poses = []
        for k in range(slots):
            pose = {}
            for leg in LEGS:
                lift = _leg_sign(self.lift_vars, signs, leg, k)
                swing = _leg_sign(self.swing_vars, signs, leg, k)
                lifted_high = any(leg in legs and high[name][k]
                                  for name, legs, *_ in self.groups)
                level = ("H" if lifted_high else "U") if lift > 0 else "D"
                pose[leg] = level + ("F" if swing > 0 else "B")
            poses.append(tuple(pose[leg] for leg in LEGS))
        kept = [p for k, p in enumerate(poses) if p != poses[k - 1]]
        if len(kept) < 2:
            raise Infeasible("fewer than 2 different poses")
        if len(set(kept)) != len(kept):
            raise Infeasible("a pose repeats in the cycle (one cue, two next poses)")
        legs = {leg: tuple(p[i] for p in kept) for i, leg in enumerate(LEGS)}
        return Candidate(legs, lift_high, copies)

    def start_point(self, gait: GaitConfig) -> np.ndarray:
        """The point whose table is `gait`'s (the base's walking gait, rotated so that the
        first lift variable's arc starts the cycle; where its arcs fit the parameters) with
        every lifted slot lifted high (the hand design of docs/rough.md), the high angle and
        the copies in the middle of their ranges."""
        x = np.full(self.dim, 0.5)
        first_high = self.dim - 2 - 2 * len(self.groups)
        for k in range(len(self.groups)):  # each high window: the whole run of up slots
            x[first_high + 2 * k] = 0.0
            x[first_high + 2 * k + 1] = 1.0
        n = len(gait.patterns)
        slots = min(SLOTS, key=lambda s: (abs(s - n), s))
        x[0] = (SLOTS.index(slots) + 0.5) / len(SLOTS)
        if slots != n:
            return x
        arcs = {name: _arc_of(gait, legs, joint)
                for joint, variables in ((0, self.lift_vars), (1, self.swing_vars))
                for name, legs in variables}
        first = arcs[self.lift_vars[0][0]]
        shift = first[0] if first is not None else 0
        i = 1
        for k, (name, _) in enumerate((*self.lift_vars, *self.swing_vars)):
            arc = arcs[name]
            has_start = k > 0
            if arc is not None:
                length = (arc[1] / n - ARC_LOW) / ARC_SPAN
                if has_start:
                    x[i] = ((arc[0] - shift) % n) / n
                x[i + has_start] = min(max(length, 0.0), 1.0)
            i += 1 + has_start
        return x


def _arc(slots: int, start: float, length: float) -> np.ndarray:
    """+1 on the slots whose centre lies in [start, start + length) (cyclic), else -1."""
    centres = (np.arange(slots) + 0.5) / slots
    return np.where(np.mod(centres - start, 1.0) < length, 1, -1)


def _window(up: np.ndarray, start: float, length: float) -> np.ndarray:
    """In each cyclic run of up slots, the slots whose centre (as a share of the run) lies in
    [start, start + length): the run's slots lifted high."""
    out = np.zeros(len(up), dtype=bool)
    if up.all():
        runs = [list(range(len(up)))]
    else:
        first = int(np.flatnonzero(~up)[0])
        order = [(first + k) % len(up) for k in range(len(up))]
        runs, run = [], []
        for k in order:
            if up[k]:
                run.append(k)
            elif run:
                runs.append(run)
                run = []
        if run:
            runs.append(run)
    for run in runs:
        for i, k in enumerate(run):
            c = (i + 0.5) / len(run)
            out[k] = start <= c < start + length
    return out


def _leg_sign(variables, signs: dict[str, np.ndarray], leg: str, k: int) -> int:
    return next(int(signs[name][k]) * legs[leg] for name, legs in variables if leg in legs)


def _arc_of(gait: GaitConfig, legs: dict[str, int], joint: int) -> tuple[int, int] | None:
    """(first phase, length) of the one cyclic run where a variable (joint 0: lift, 1:
    swing) reads +1 in `gait`, or None when it has none, several runs, or legs that
    disagree."""
    rows = [[_state_sign(s, joint) * sign for s in gait.legs[leg]] for leg, sign in legs.items()]
    if any(row != rows[0] for row in rows):
        return None
    values = rows[0]
    ups = [k for k in range(len(values)) if values[k] > 0]
    starts = [k for k in ups if values[k - 1] < 0]
    if len(starts) != 1:
        return None
    return starts[0], len(ups)


def _state_sign(state: str, joint: int) -> int:
    if joint == 0:
        return 1 if state[0] in "UH" else -1
    return 1 if state[1] == "F" else -1


def space(base: ExperimentConfig) -> GaitSpace:
    """The parameters for the base's layout; ConfigError (one line) when the layout cannot
    take a searched gait: a joint carried by no or by several variables, a high lift level
    already used by the base's gaits, a mismatch segment already there, or no room for the
    new variables."""
    layout = base.layout
    if layout.angles.lift_high_deg is not None or any(
            v.joint == "lift_high" for v in layout.variables.values()):
        raise ConfigError(["the base already has a high lift level (layout.angles."
                           "lift_high_deg): the searched amplitude must be the new gait's "
                           "alone; take a base without one (configs/robust/walsh63.yaml)"])
    if any(s.kind == "mismatch" for s in layout.segments):
        raise ConfigError(["the base already has a mismatch segment: the cue the search "
                           "learns is a new one; take a base without one"])
    if any(g.name == GAIT_NAME for g in base.gaits):
        raise ConfigError([f"the base already has a gait named {GAIT_NAME!r}"])
    used = {p for g in base.gaits for p in g.patterns}
    if any(p.startswith(PATTERN_PREFIX) and p[1:].isdigit() for p in used):
        raise ConfigError([f"the base already has patterns named {PATTERN_PREFIX}1, ..."])
    lifts, swings = _carriers(layout, "lift"), _carriers(layout, "swing")
    for joint, carriers in (("lift", lifts), ("swing", swings)):
        for leg in LEGS:
            n = sum(leg in legs for _, legs in carriers)
            if n != 1:
                raise ConfigError([f"the base layout's {leg} {joint} joint is carried by {n} "
                                   "variables; the search needs exactly one"])
    groups = []
    for name, legs in lifts:
        for sign in (1, -1):
            members = tuple(leg for leg in LEGS if legs.get(leg) == sign)
            if members:
                groups.append((f"high_{'_'.join(m.lower() for m in members)}", members, name,
                               sign))
    if len(layout.variables) + len(groups) > 12:
        raise ConfigError(["the base layout has too many variables to add the high ones "
                           "(at most 12 in all)"])
    a = layout.angles
    return GaitSpace(tuple(lifts), tuple(swings), tuple(groups),
                     a.lift_up_deg + 2 * a.deadband_deg + 0.5)


# ---------------------------------------------------------------------------------------------
# The memory: the base layout extended until every stored cue completes exactly


def _product_candidates(base_vars: Sequence[str], high: Sequence[str],
                        present: set[tuple[str, ...]]) -> list[tuple[str, ...]]:
    """Angle-code products that may be added, in the order they are tried: each high
    variable with each base variable, the high pairs, then base pairs, high x base pairs and
    base triples the base code lacks."""
    out = [(h, v) for h in high for v in base_vars]
    out += list(itertools.combinations(high, 2))
    out += [p for p in itertools.combinations(base_vars, 2)]
    out += [(h, *p) for h in high for p in itertools.combinations(base_vars, 2)]
    out += [p for p in itertools.combinations(base_vars, 3)]
    seen = {tuple(sorted(p)) for p in present}
    return [p for p in out if tuple(sorted(p)) not in seen]


def _quality(layout: LayoutConfig, gaits: Sequence[GaitConfig], base: ExperimentConfig
             ) -> tuple[int, int, int]:
    """(stored rank + cue rank, exact completions, patterns) of the gaits in `layout`."""
    from hexgait.gait import associatron
    from hexgait.gait.analysis import completes_exactly
    from hexgait.gait.memory import GaitMemory
    from hexgait.gait.patterns import PatternCodec, build_patterns
    from hexgait.gait.switching import turning_gaits

    codec = PatternCodec.from_layout(layout)
    patterns = build_patterns(gaits, codec)
    x = patterns.matrix.astype(float)
    ranks = int(np.linalg.matrix_rank(x)) + int(np.linalg.matrix_rank(x[:, :codec.cue_size]))
    matrix = associatron.learn(patterns.matrix, base.memory.learning,
                               zero_diagonal=base.memory.zero_diagonal)
    memory = GaitMemory(base.memory, codec, tuple(gaits), patterns, matrix,
                        turning_gaits(gaits, layout))
    return ranks, sum(completes_exactly(memory)), len(patterns.names)


def candidate_layout(base: ExperimentConfig, space_: GaitSpace, cand: Candidate, cue: Cue
                     ) -> tuple[LayoutConfig, tuple[GaitConfig, ...]]:
    """The base layout with the high variables, the high angle, the mismatch segment (before
    the next angles) and the products that make every stored cue (the base's and the new
    gait's) complete exactly, and the gaits: the base's, then the new one (stored with the
    walking gait's distance and the cue's count). Infeasible when no products up to
    MAX_ELEMENTS do it."""
    layout = base.layout
    walking = walking_gait(base)
    gaits = (*base.gaits, cand.gait(walking.distance_m, cue.at_least))
    variables = dict(layout.variables)
    for name, legs, *_ in space_.groups:
        variables[name] = VariableConfig(joint="lift_high", legs=dict.fromkeys(legs, 1))
    segments = list(layout.segments)
    nxt = next(i for i, s in enumerate(segments) if s.kind == "angles" and s.time == "next")
    segments.insert(nxt, SegmentConfig(name="mismatch", kind="mismatch", feet=cue.feet,
                                       at_least=(cue.at_least,) * cand.copies))
    high = [name for name, *_ in space_.groups]
    code = [*layout.angle_code, *((h,) for h in high)]
    angles = layout.angles.model_copy(update={"lift_high_deg": cand.lift_high_deg})

    def make(elements: list[tuple[str, ...]]) -> LayoutConfig:
        return layout.model_copy(update={"angles": angles, "variables": variables,
                                         "angle_code": tuple(elements),
                                         "segments": tuple(segments)})

    products = _product_candidates(list(layout.variables), high, set(code))
    # every product at once (past the element limit: a check only): if even that code
    # leaves the cues dependent, no choice of products can store the gait
    ranks, _, n = _quality(make([*code, *products]), gaits, base)
    if ranks != 2 * n:
        raise Infeasible(f"the stored cues are linearly dependent whatever the code (rank "
                         f"{ranks} of {2 * n}): the new gait shares poses with the base's")
    ranks, exact, n = _quality(make(code), gaits, base)
    for product in products:
        if ranks == 2 * n and exact == n:
            break
        if len(code) >= MAX_ELEMENTS:
            break
        trial = [*code, product]
        r, e, _ = _quality(make(trial), gaits, base)
        # rank first; once full, a product is kept only when it completes more cues
        if r > ranks or (ranks == 2 * n and e > exact):
            code, ranks, exact = trial, r, e
    if ranks != 2 * n or exact != n:
        raise Infeasible(f"the stored cues do not complete exactly ({exact} of {n}, rank "
                         f"{ranks} of {2 * n}) with up to {MAX_ELEMENTS} elements")
    return make(code), gaits


def walking_gait(base: ExperimentConfig) -> GaitConfig:
    """The base's first walking gait (stored with a clear distance reading)."""
    from hexgait.gait.switching import turning_gaits

    turning = turning_gaits(base.gaits, base.layout)
    walking = [g for g in base.gaits if g.name not in turning]
    if not walking:
        raise ConfigError(["the base has no walking gait (every gait is stored with an "
                           "obstacle reading)"])
    return walking[0]


def learned_sections(base: ExperimentConfig, layout: LayoutConfig,
                     gaits: Sequence[GaitConfig]) -> dict[str, Any]:
    """The learned memory's `layout` and `gaits` sections as plain data."""
    config = base.model_copy(update={"layout": layout, "gaits": tuple(gaits)})
    dump = config.model_dump(mode="json")
    return {"layout": dump["layout"], "gaits": dump["gaits"]}


def candidate_config(base: ExperimentConfig, space_: GaitSpace, cand: Candidate, cue: Cue
                     ) -> tuple[ExperimentConfig, dict[str, Any]]:
    """The base with the candidate stored beside its gaits, validated as a config file is,
    and its layout and gaits sections; Infeasible when the config refuses it."""
    layout, gaits = candidate_layout(base, space_, cand, cue)
    sections = learned_sections(base, layout, gaits)
    try:
        return with_overrides(base, sections, "candidate"), sections
    except ConfigError as exc:
        raise Infeasible(exc.problems[0] if exc.problems else str(exc)) from None
