"""Issue 22's benchmark targets (docs/irregular.md), from runs of one suite that may each
hold part of it (`hexgait benchmark --controller/--fault`): the same seed of the same cell is
the same episode whichever run made it, so the rows pair up by seed.

- Target 1, beats the blind gaits on terrain: per ladder (fault-free), the memory's highest
  level passed against the best blind controller's; on the mixed course its success against
  the best blind controller's, and its cost of transport against the blind controllers' with
  equal success (the median ratio, and the paired interval of the log ratio seed by seed).
- Target 3, robust to bad touch sensors: in every cell under a touch fault its success
  against the blind tripod's (McNemar, paired by seed), the share of turning-gait recalls on
  open (flat) ground, falls.

A blind tripod reads no touch sensor, so its episodes under touch faults are its fault-free
ones: a run may leave them out (`touch_blind`), and they are then taken from fault `none`;
`check_touch_blind` proves it where both were run."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import with_overrides
from hexgait.gait.switching import turning_gaits
from hexgait.reading import ConfigError
from hexgait.runs import read_manifest
from hexgait.study.engine.plan import first_problem
from hexgait.study.engine.table import (
    DataError,
    TableSpec,
    parse_records,
    read_limited,
    typed_rows,
)
from hexgait.study.experiments.benchmark import DATA_FILE, LABELS, level_rows
from hexgait.study.experiments.benchmark_suite import (
    Suite,
    only_controllers,
    parse_suite,
    plan_suite,
)
from hexgait.study.measures.statistics import paired_mean, paired_success

Rows = list[dict[str, Any]]
#: The target on the mixed course's cost of transport: at most this share of the blind one's.
COT_SHARE = 0.85
#: Open ground's turning share must stay below this (target 3).
TURNING_LIMIT = 0.05


def read_runs(run_dirs: Sequence[str | Path]) -> tuple[Suite, Rows]:
    """The suite and every row of benchmark runs of one suite (the first run's suite, which
    each other run's must equal but for the controllers and faults it ran). DataError (one
    line) for a folder that is not a benchmark run of it, or a cell and seed run twice."""
    suite: Suite | None = None
    rows: Rows = []
    seen: set[tuple[str, str, str, int]] = set()
    for run_dir in run_dirs:
        path = Path(run_dir)
        manifest = read_manifest(path)
        data = manifest.get("suite")
        if not isinstance(data, dict):
            raise DataError(f"{path}: not a benchmark run (no suite in its manifest)")
        # `quick` and `reference` do not matter here, and a run cut by hexgait 0.x before
        # cuts dropped them recorded ones that may name what was cut
        names = list(data.get("controllers") or {})
        data = {**data, "quick": {}, "reference": names[0] if names else None}
        try:
            this = parse_suite(data, f"{path}: suite")
        except ConfigError as exc:
            raise DataError(first_problem(exc)) from None
        if suite is None:
            suite = this
        elif _shape(this) != _shape(suite):
            raise DataError(f"{path}: a different suite from {run_dirs[0]} (its name, seeds, "
                            "terrains or base differ)")
        else:
            suite = _union(suite, this)
        records = parse_records(read_limited(path / DATA_FILE, str(path / DATA_FILE)),
                                str(path / DATA_FILE))
        if not records:
            raise DataError(f"{path / DATA_FILE}: empty")
        spec = TableSpec(DATA_FILE, tuple(records[0]), text=LABELS)
        for row in typed_rows(spec, records[1:]):
            key = (row["controller"], row["terrain"], row["fault"], int(row["seed"]))
            if key in seen:
                raise DataError(f"{path / DATA_FILE}: {' x '.join(map(str, key))} is in two "
                                "of the runs")
            seen.add(key)
            rows.append(row)
    if suite is None:
        raise DataError("no run folder given")
    return suite, rows


def _shape(suite: Suite) -> tuple[Any, ...]:
    return (suite.name, suite.seeds, suite.first_seed, suite.duration_s, suite.base,
            suite.terrains)


def _union(a: Suite, b: Suite) -> Suite:
    return replace(a, controllers={**a.controllers, **b.controllers},
                   faults={**a.faults, **b.faults})


def fill_touch_blind(rows: Rows, controllers: Sequence[str], faults: Sequence[str],
                     clean: str = "none") -> Rows:
    """`rows` with the fault-free episodes of each touch-blind controller standing for every
    fault condition it was not run under (`fault` set to it, `from_fault` to `clean`)."""
    have = {(r["controller"], r["fault"]) for r in rows}
    out = list(rows)
    for c in controllers:
        for f in faults:
            if f == clean or (c, f) in have:
                continue
            out += [{**r, "fault": f, "from_fault": clean} for r in rows
                    if r["controller"] == c and r["fault"] == clean]
    return out


def check_touch_blind(rows: Rows, controller: str, clean: str = "none") -> tuple[int, int]:
    """(compared, differing): `controller`'s episodes run under a touch fault, and how many
    of them differ in any measured value from the same cell and seed without it (none for a
    controller that reads no touch). Nothing compared proves nothing: run it under a fault
    on some cells too."""
    metric = ("progress_m", "success", "fell", "collided", "work_j")
    base = {(r["terrain"], r["seed"]): r for r in rows
            if r["controller"] == controller and r["fault"] == clean}
    compared = differ = 0
    for r in rows:
        if r["controller"] != controller or r["fault"] == clean or "from_fault" in r:
            continue
        compared += 1
        ref = base.get((r["terrain"], r["seed"]))
        if ref is None or any(r[k] != ref[k] for k in metric):
            differ += 1
    return compared, differ


@dataclass(frozen=True)
class Cell:
    n: int
    success: float
    falls: int
    collisions: int
    cot_median: float


def _cell(rows: Rows, c: str, t: str, f: str) -> Rows:
    return [r for r in rows if (r["controller"], r["terrain"], r["fault"]) == (c, t, f)]


def _summary(sel: Rows) -> Cell:
    cot = np.array([r["cost_of_transport"] for r in sel if r["cost_of_transport"] is not None],
                   dtype=float)
    return Cell(len(sel), float(np.mean([r["success"] for r in sel])) if sel else math.nan,
                sum(int(r["fell"]) for r in sel), sum(int(r["collided"]) for r in sel),
                float(np.median(cot)) if cot.size else math.nan)


def _pairs(a: Rows, b: Rows) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    by_seed = {r["seed"]: r for r in b}
    return [(r, by_seed[r["seed"]]) for r in a if r["seed"] in by_seed]


def ladder_target(suite: Suite, rows: Rows, memory: str, blind: Sequence[str],
                  fault: str = "none") -> list[dict[str, Any]]:
    """Per ladder: the memory's highest level passed and the best blind controller's (index
    in the ladder, -1: none), and whether the memory's is above, equal or below."""
    cells = []
    for c in [memory, *blind]:
        for t in suite.terrains:
            sel = _cell(rows, c, t, fault)
            cells.append({"controller": c, "terrain": t, "fault": fault,
                          "success_rate": _summary(sel).success if sel else None})
    sub = _sub_suite(suite, [memory, *blind], [fault])
    levels = level_rows(cells, sub)
    out = []
    def best(group: str, names: list[str], c: str) -> int:
        row = next(r for r in levels if r["levels"] == group and r["controller"] == c)
        return -1 if row["highest_passed"] is None else names.index(row["highest_passed"])

    for group, names in suite.levels.items():
        mine = best(group, names, memory)
        theirs = {c: best(group, names, c) for c in blind}
        top = max(theirs.values())
        out.append({"ladder": group, "memory": names[mine] if mine >= 0 else None,
                    "best_blind": names[top] if top >= 0 else None,
                    "best_blind_by": [c for c, v in theirs.items() if v == top],
                    "verdict": "above" if mine > top else "equal" if mine == top else "below",
                    "rates": {c: [_summary(_cell(rows, c, t, fault)).success for t in names]
                              for c in [memory, *blind]}})
    return out


def _sub_suite(suite: Suite, controllers: Sequence[str], faults: Sequence[str]) -> Suite:
    return replace(suite, controllers={c: {} for c in controllers},
                   faults={f: {} for f in faults})


def mixed_target(rows: Rows, memory: str, blind: Sequence[str], terrain: str = "mixed",
                 fault: str = "none") -> dict[str, Any]:
    """The memory's success and cost of transport on the mixed course against each blind
    controller's: success difference (McNemar, paired), CoT ratio of medians and the paired
    interval of the log ratio (seed by seed, the pairs where both have a CoT)."""
    mine = _cell(rows, memory, terrain, fault)
    out: dict[str, Any] = {"memory": _summary(mine).__dict__, "against": {}}
    for c in blind:
        theirs = _cell(rows, c, terrain, fault)
        pairs = _pairs(mine, theirs)
        success = paired_success([a["success"] for a, _ in pairs],
                                 [b["success"] for _, b in pairs])
        cot = [(a["cost_of_transport"], b["cost_of_transport"]) for a, b in pairs
               if a["cost_of_transport"] is not None and b["cost_of_transport"] is not None
               and a["cost_of_transport"] > 0 and b["cost_of_transport"] > 0]
        log_ratio = paired_mean([math.log(a) for a, _ in cot], [math.log(b) for _, b in cot])
        ratio = _summary(mine).cot_median / _summary(theirs).cot_median
        out["against"][c] = {
            "blind": _summary(theirs).__dict__, "pairs": len(pairs),
            "success_diff": success.diff, "success_ci": (success.ci_low, success.ci_high),
            "mcnemar_p": success.p, "cot_ratio_of_medians": ratio,
            "cot_ratio_paired": math.exp(log_ratio.diff),
            "cot_ratio_ci": (math.exp(log_ratio.ci_low), math.exp(log_ratio.ci_high)),
            "cot_separated": bool(log_ratio.separated),
            "cot_target_met": bool(math.exp(log_ratio.ci_high) <= COT_SHARE)}
    return out


def flat_bound(rows: Rows, controller: str, flat: str = "flat", terrain: str = "mixed",
               fault: str = "none") -> dict[str, float]:
    """What the mixed course costs a controller over flat ground, seed by seed: the paired
    ratio of its cost of transport on `flat` to that on `terrain` (geometric mean, with its
    interval). A controller that walked this gait, at this timing, over the course as if it
    were flat would reach this ratio of the gait's course CoT and no lower: sensing the
    ground can remove the course's penalty, not the gait's own cost."""
    f = {r["seed"]: r["cost_of_transport"] for r in _cell(rows, controller, flat, fault)}
    pairs = [(f[r["seed"]], r["cost_of_transport"]) for r in _cell(rows, controller, terrain,
                                                                    fault)
             if r["cost_of_transport"] and f.get(r["seed"])]
    ratio = paired_mean([math.log(a) for a, _ in pairs], [math.log(b) for _, b in pairs])
    return {"pairs": len(pairs), "ratio": math.exp(ratio.diff),
            "ci_low": math.exp(ratio.ci_low), "ci_high": math.exp(ratio.ci_high)}


def fault_target(suite: Suite, rows: Rows, memory: str, tripod: str,
                 turning: frozenset[str], open_ground: str = "flat",
                 clean: str = "none") -> dict[str, Any]:
    """Every cell under a touch fault: the memory's success against the tripod's (paired);
    the open ground's turning share per fault; the memory's falls."""
    cells, below = [], []
    for f in suite.faults:
        if f == clean:
            continue
        for t in suite.terrains:
            mine, theirs = _cell(rows, memory, t, f), _cell(rows, tripod, t, f)
            if not mine or not theirs:
                continue
            pairs = _pairs(mine, theirs)
            s = paired_success([a["success"] for a, _ in pairs], [b["success"] for _, b in pairs])
            row = {"terrain": t, "fault": f, "memory": _summary(mine).success,
                   "tripod": _summary(theirs).success, "diff": s.diff,
                   "ci": (s.ci_low, s.ci_high), "p": s.p}
            cells.append(row)
            if row["memory"] < row["tripod"]:
                below.append(row)
    share = {}
    for f in suite.faults:
        sel = _cell(rows, memory, open_ground, f)
        if sel:
            share[f] = float(np.mean([sum(r.get(f"recalls_{g}") or 0.0 for g in turning)
                                      for r in sel]))
    falls = sum(int(r["fell"]) for r in rows if r["controller"] == memory)
    return {"cells": cells, "below": below, "turning_share": share, "falls": falls}


def turning_of(suite: Suite, controller: str) -> frozenset[str]:
    """The turning gaits of a controller's config in the suite."""
    plan = plan_suite(only_controllers(suite, [controller]))
    config = with_overrides(plan.base, plan.points[0], suite.source)
    return turning_gaits(config.gaits, config.layout)


__all__ = [
    "COT_SHARE",
    "TURNING_LIMIT",
    "check_touch_blind",
    "fault_target",
    "fill_touch_blind",
    "flat_bound",
    "ladder_target",
    "mixed_target",
    "read_runs",
    "turning_of",
]
