"""The one naming rule of every table hexgait writes, and the resolution its numbers are
written at (docs/tables.md).

A column is named `<quantity>[_<statistic>]_<unit>` when it is physical (`progress_mean_m`,
`yaw_deg`, `t_s`, `mean_speed_ci_low_m_s`): the unit comes last, so the statistic goes before
it, never after (`progress_m_mean` is refused). Angles are in degrees, as configs give them.
A dimensionless column (a count, a share, an id, a flag, a label) has no unit and a name
declared here (`DIMENSIONLESS`, or one of the per-leg, per-gait and config-key families), so
a new physical column cannot slip through without its unit: `check_columns` refuses it.

Numbers are written at the resolution of their unit (`RESOLUTION`: decimals, 1 µm, 1 µs,
1e-4 deg ...), so a time is `0.3`, not `0.30000000000000004`; `cell` is the one place that
rounds. Dimensionless numbers are written as their producer rounded them."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any, Final

from hexgait.names import CONTACT_COLUMNS, REVERSED_COLUMNS, TOUCH_SENSORS

#: Units a column name may end with, and the decimals its numbers are written with.
RESOLUTION: Final[dict[str, int]] = {
    "m_s": 6,  # speed, m/s
    "m": 6,  # 1 µm
    "s": 6,  # 1 µs: far below the control step
    "ms": 3,
    "us": 0,  # a servo pulse, µs
    "deg": 4,  # angles, as configs give them
    "j": 4,  # work, joules
    "bytes": 0,
    "adc": 0,  # raw ADC counts of the distance sensor
}
#: Longest first, so `_m_s` is read as metres per second, not seconds.
_UNITS = tuple(sorted(RESOLUTION, key=len, reverse=True))

#: Statistics a column may name between its quantity and its unit (or last, for a
#: dimensionless quantity): `progress_ci_low_m`, `success_ci_low`, `cost_of_transport_median`.
STATISTICS: Final[tuple[str, ...]] = (
    "diff_ci_low", "diff_ci_high", "ci_low", "ci_high", "mean", "sd", "median", "min", "max",
    "n", "rate", "diff", "p", "share")

#: The dimensionless quantities (counts, shares, ids, flags, labels, text) with what they are.
DIMENSIONLESS: Final[dict[str, str]] = {
    # ids and labels
    "step": "recall index", "pose": "initial pose index", "seed": "episode seed",
    "chunk": "engine chunk index", "point": "grid point index", "episode": "episode index",
    "row": "row of a gait table", "source": "input run folder", "label": "run label",
    "run": "run folder or label", "key": "config key", "command": "command name",
    "status": "run status", "controller": "controller name", "terrain": "terrain name",
    "fault": "fault case name", "world": "world name", "condition": "condition name",
    "fault_model": "touch fault model", "mode": "fault mode (count or interval)",
    "rule": "learning rule", "pattern": "stored pattern name", "gait": "gait name",
    "final_pattern": "pattern of the last recall", "current": "leg states now",
    "next": "leg states next", "reference": "reference controller", "sensors": "sensor set",
    "timing": "fault timing", "start_pose": "starting pose", "legs": "legs faulted",
    "event": "event name", "detail": "event detail", "dir": "frame direction",
    "type": "frame type", "fields": "decoded frame fields (text)", "hex": "frame bytes (hex)",
    "state": "board state", "flags": "report flags", "touch": "touch bits, L1..R3",
    "stage": "learning stage", "candidate": "candidate index", "generation": "generation",
    "parameter": "searched parameter", "value": "its value (text)", "set": "parameter set",
    "name": "name", "phase": "phase name", "kind": "kind", "cue": "cue (text)",
    "lesson": "lesson index", "outcome": "outcome", "terrains": "terrain names",
    "learning": "learning rule", "layout": "pattern layout", "index": "index",
    # counts
    "n": "count", "k": "faults per episode", "interval": "recalls between two faults",
    "flips": "elements flipped", "cues": "cues tried", "successes": "successful episodes",
    "pairs": "paired episodes", "recall_steps": "iterations of the recall",
    "recall_status": "recall status code", "first_full_step": "first recall of a full pattern",
    "first_turn_recall": "first recall that turned", "first_turn_step": "first recall that "
    "turned", "board_seq": "frame sequence number", "seq": "frame sequence number",
    "last_rx_seq": "last received sequence number", "rx_errors": "bad frames received",
    "distinct_outcomes": "distinct final positions", "episodes": "episodes",
    "recalls": "recalls", "evaluations": "episodes evaluated", "turn_selections": "switches "
    "to turning", "cycle": "CPU cycle", "byte": "UART byte", "channel": "servo channel",
    "gen": "generation", "budget": "episodes of budget", "samples": "samples compared",
    "patterns": "stored patterns", "note": "why a value is missing", "code": "pattern code",
    "residual": "||x - M x|| of a pattern", "cue_similarity": "overlap of a cue",
    "time_aligned_samples": "samples compared", "config": "config name or file",
    "size": "elements of a pattern (N)", "steps": "recalls of an episode",
    "lifted_touching": "lifted legs touching, per recall", "lowered_free": "lowered legs "
    "free, per recall", "falls": "episodes that fell", "baseline": "baseline name",
    "seeds": "episodes (seeds) a row is of",
    # learn search (docs/learning_search.md)
    "evaluated": "candidates walked", "infeasible": "candidates with no gait table",
    "popsize": "candidates a generation", "sigma": "CMA-ES step (unit box)",
    "copies": "copies of a pattern", "feasible": "has a gait table", "phases": "phases",
    "reason": "why infeasible", "table": "gait table (text)", "feet": "feet of the cue",
    "at_least": "mismatching feet counted", "chosen": "the one chosen", "rank": "rank",
    "learned_share": "share of recalls of learned patterns", "first_turn": "first recall "
    "that turned", "passed": "check passed", "path_as_base": "walks the base's path",
    "never": "poses never recalled", "poses": "poses", "within": "poses within the steps",
    "worst_step": "latest full recall", "best_so_far": "best score so far",
    "best_so_far_successes": "its successes", "candidates": "candidates", "rate": "share",
    "path_distance_samples": "samples compared",
    # flags (0/1)
    "success": "reached the goal line", "reached_goal": "ended inside the goal region",
    "fell": "fell", "collided": "touched an obstacle", "unstable": "physics went unstable",
    "turned": "selected a turning gait", "fixed_point": "stored pattern is a fixed point",
    "completed": "cue completed to its pattern", "separated": "differs beyond the intervals",
    "forward_after_turn": "walked forward after turning", "next_exact": "next angles exact",
    "pattern_exact": "whole pattern exact", "best": "the best set",
    # shares and ratios
    "similarity": "overlap with the nearest pattern", "next_similarity": "overlap over the next "
    "angles", "mean_similarity": "mean overlap",
    "goal_region": "ended inside the goal region", "cost_of_transport": "work / (weight x "
    "distance)", "mcnemar": "McNemar test", "progress_diff": "progress difference",
    "turn_fraction": "share of recalls turning", "score": "search score",
    "progress_ratio": "progress / the reference's",
}

#: Qualifiers a dimensionless column may start with: where or of what it is measured.
QUALIFIERS: Final[tuple[str, ...]] = ("train_", "confirm_", "flat_", "terrain_", "e1_",
                                      "best_", "median_", "overall_")

#: Families of dimensionless columns: a touch bit or a fault flag a leg, a share of recalls a
#: gait (`recalls_<gait>`), and config keys (dotted: their units are in the key's own name).
_FAMILIES = (
    re.compile(r"(recalls|share)_[A-Za-z0-9_]+"),  # share of recalls per gait
    re.compile(r"[a-z_]+(\.[A-Za-z0-9_]+)+"),  # a config key (a grid column)
)
_LEG_FLAGS = frozenset((*TOUCH_SENSORS, *REVERSED_COLUMNS, *CONTACT_COLUMNS))


class ColumnNameError(ValueError):
    """A column name that breaks the naming rule (one line)."""


def unit_of(name: str) -> str | None:
    """The unit a column name ends with, or None for a dimensionless column."""
    for unit in _UNITS:
        if name.endswith("_" + unit) and len(name) > len(unit) + 1:
            return unit
    return None


def _strip_statistic(name: str) -> str:
    for stat in STATISTICS:
        if name.endswith("_" + stat) and len(name) > len(stat) + 1:
            return name[: -len(stat) - 1]
    return name


def column_problem(name: str) -> str | None:
    """Why `name` breaks the rule, or None."""
    if not re.fullmatch(r"[A-Za-z0-9_.]+", name):
        return "use letters, digits, '_' (and '.' in a config key) only"
    if unit_of(name) is not None:
        base = name[: -len(unit_of(name) or "") - 1]
        if unit_of(_strip_statistic(base)) is not None or unit_of(base) is not None:
            return "one unit, last"
        return None
    if name in _LEG_FLAGS or name in DIMENSIONLESS or any(f.fullmatch(name) for f in _FAMILIES):
        return None
    base = _strip_statistic(name)
    if base in DIMENSIONLESS or name.startswith("n_"):
        return None
    for qualifier in QUALIFIERS:  # train_successes: successes, on the training seeds
        if name.startswith(qualifier) and column_problem(name[len(qualifier):]) is None:
            return None
    if name.endswith("_n") and unit_of(base) is None:
        return None  # how many values of a quantity a statistic is of: a count
    if unit_of(base) is not None:
        unit = unit_of(base) or ""
        return (f"the unit goes last: {base[: -len(unit) - 1]}_{name[len(base) + 1:]}_{unit}")
    if name.endswith("_rad"):
        return "angles are in degrees (_deg)"
    return ("a physical quantity needs its unit last (_" + ", _".join(_UNITS) + "); a "
            "dimensionless one must be declared in hexgait.columns.DIMENSIONLESS")


def check_columns(fields: Iterable[str], table: str, free: Iterable[str] = ()) -> None:
    """ColumnNameError naming `table` and the first column that breaks the rule; `free`:
    columns named by data, not by the program (the runs of a comparison)."""
    free = set(free)
    for name in fields:
        if name in free:
            continue
        problem = column_problem(name)
        if problem is not None:
            raise ColumnNameError(f"{table}: column {name!r} breaks the naming rule "
                                  f"(<quantity>[_<statistic>]_<unit>): {problem}")


def cell(name: str, value: Any) -> Any:
    """`value` as column `name` writes it: a float of a physical column rounded to its unit's
    resolution (`RESOLUTION`), NaN and infinities as they are; anything else unchanged."""
    if isinstance(value, bool) or not isinstance(value, float):
        if type(value).__module__ == "numpy" and hasattr(value, "item"):
            value = value.item()
            if isinstance(value, bool) or not isinstance(value, float):
                return value
        else:
            return value
    unit = unit_of(name)
    if unit is None or not math.isfinite(value):
        return value
    decimals = RESOLUTION[unit]
    out = round(value, decimals)
    return int(out) if decimals == 0 else out + 0.0  # -0.0 -> 0.0


def row(fields: Iterable[str], values: Iterable[Any]) -> list[Any]:
    """A row's values as `cell` writes them, in the order of `fields`."""
    return [cell(f, v) for f, v in zip(fields, values, strict=True)]


def stat_column(column: str, statistic: str) -> str:
    """The column of `statistic` of the quantity in `column`, by the rule: the statistic
    before the unit (`progress_m`, "mean" -> `progress_mean_m`); a count has no unit
    (`progress_m`, "n" -> `progress_n`); a dimensionless quantity takes it last
    (`mean_similarity`, "mean" -> `mean_similarity_mean`)."""
    unit = unit_of(column)
    if unit is None:
        return f"{column}_{statistic}"
    quantity = column[: -len(unit) - 1]
    return f"{quantity}_{statistic}" if statistic == "n" else f"{quantity}_{statistic}_{unit}"
