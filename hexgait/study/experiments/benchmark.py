"""`hexgait benchmark`: controllers x terrains x sensor faults x seeds on open ground, each
episode scored by the engine's standard metrics (`experiments.metrics`), summarised per cell
with confidence intervals and, seed by seed, against a reference controller (docs/benchmark.md).

The suite is config data (configs/benchmark/default.yaml, parsed by `benchmark_suite`). Files
of a run: `benchmark.csv` (a row per episode, appended as chunks finish), `cells.csv` (a row
per controller x terrain x fault, with the paired differences to the reference),
`benchmark.md` (the tables), `benchmark_success.png`, `benchmark_progress.png` (bars with 95 %
intervals) and `pareto/<terrain>.png` (success against cost of transport)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.reading import ConfigError
from hexgait.runs import MANIFEST, Run, RunFolderError, atomic_write, read_manifest
from hexgait.study.engine.plan import first_problem, plan_chunks
from hexgait.study.engine.records import Progress
from hexgait.study.engine.runner import EngineResult, Executor, Experiment, Rows, run_experiment
from hexgait.study.engine.table import write_csv
from hexgait.study.experiments.benchmark_suite import (  # noqa: F401 - the suite's API, here too
    AXES,
    Plan,
    Suite,
    default_suite_path,
    load_suite,
    only_controllers,
    only_faults,
    only_terrains,
    parse_suite,
    plan_suite,
    quick_suite,
    total_episodes,
)
from hexgait.study.experiments.metrics import (
    check_world,
    chunk_runner,
    grid_prefix,
    grid_table,
    recall_field,
    runs_of,
)
from hexgait.study.measures.statistics import (
    CONFIDENCE,
    bootstrap_ci,
    mean_ci,
    paired_mean,
    paired_success,
    proportion_ci,
)
from hexgait.study.views.benchmark_report import figures, markdown

COMMAND = "benchmark"
DATA_FILE = "benchmark.csv"
CELLS_FILE = "cells.csv"
REPORT_FILE = "benchmark.md"
LABELS = ("controller", "terrain", "fault")  # the label column of each axis


# ---------------------------------------------------------------------------------------------
# Cells

CELL_FIELDS = ("controller", "terrain", "fault", "n", "successes", "success_rate",
               "success_ci_low", "success_ci_high", "goal_region_rate", "goal_region_ci_low",
               "goal_region_ci_high", "progress_mean_m", "progress_sd_m",
               "progress_ci_low_m", "progress_ci_high_m", "speed_mean_m_s", "fell", "collided",
               "unstable", "cost_of_transport_median", "cost_of_transport_ci_low",
               "cost_of_transport_ci_high", "heading_drift_mean_deg",
               "deviation_mean_m", "deviation_ci_low_m", "deviation_ci_high_m",
               "mean_similarity", "reference", "pairs", "success_diff", "success_diff_ci_low",
               "success_diff_ci_high", "mcnemar_p", "progress_diff_m",
               "progress_diff_ci_low_m", "progress_diff_ci_high_m", "progress_diff_p",
               "separated")


def _r(value: float, digits: int = 4) -> float | None:
    return round(float(value), digits) if math.isfinite(value) else None


def _values(rows: Iterable[Mapping[str, Any]], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows if r[key] is not None], dtype=float)


def _cell_summary(sel: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One cell's own figures: success and reaching the goal region (Wilson), progress and
    deviation (t), CoT (median with a seeded BCa bootstrap interval), the other means."""
    ok = proportion_ci(sum(r["success"] for r in sel), len(sel))
    region = proportion_ci(sum(r["reached_goal"] for r in sel), len(sel))
    progress = mean_ci(_values(sel, "progress_m"))
    deviation = mean_ci(_values(sel, "deviation_m"))
    cot = _values(sel, "cost_of_transport")
    cot_low, cot_high = bootstrap_ci(cot) if cot.size else (math.nan, math.nan)
    speed, drift, sim = (_values(sel, k) for k in
                         ("mean_speed_m_s", "heading_drift_deg", "mean_similarity"))
    return {
        "n": len(sel), "successes": ok.k, "success_rate": _r(ok.rate),
        "success_ci_low": _r(ok.ci_low), "success_ci_high": _r(ok.ci_high),
        "goal_region_rate": _r(region.rate), "goal_region_ci_low": _r(region.ci_low),
        "goal_region_ci_high": _r(region.ci_high),
        "progress_mean_m": _r(progress.mean), "progress_sd_m": _r(progress.sd),
        "progress_ci_low_m": _r(progress.ci_low), "progress_ci_high_m": _r(progress.ci_high),
        "speed_mean_m_s": _r(speed.mean()) if speed.size else None,
        "fell": sum(r["fell"] for r in sel), "collided": sum(r["collided"] for r in sel),
        "unstable": sum(r["unstable"] for r in sel),
        "cost_of_transport_median": _r(float(np.median(cot)), 3) if cot.size else None,
        "cost_of_transport_ci_low": _r(cot_low, 3), "cost_of_transport_ci_high": _r(cot_high, 3),
        "heading_drift_mean_deg": _r(drift.mean(), 2) if drift.size else None,
        "deviation_mean_m": _r(deviation.mean), "deviation_ci_low_m": _r(deviation.ci_low),
        "deviation_ci_high_m": _r(deviation.ci_high),
        "mean_similarity": _r(sim.mean()) if sim.size else None}


_PAIRED_EMPTY = {"pairs": None, "success_diff": None, "success_diff_ci_low": None,
                 "success_diff_ci_high": None, "mcnemar_p": None, "progress_diff_m": None,
                 "progress_diff_ci_low_m": None, "progress_diff_ci_high_m": None,
                 "progress_diff_p": None, "separated": None}


def paired_summary(sel: Sequence[Mapping[str, Any]], ref: Sequence[Mapping[str, Any]]
                   ) -> dict[str, Any]:
    """The cell against the reference controller's cell, seed by seed (the same seeds, so the
    same randomization, sensor noise and faults: common random numbers): the success
    difference by McNemar's exact test with its exact conditional interval, the progress
    difference by the paired t interval; `separated` when either interval excludes 0."""
    by_seed = {r["seed"]: r for r in ref}
    pairs = [(r, by_seed[r["seed"]]) for r in sel if r["seed"] in by_seed]
    if not pairs:
        return dict(_PAIRED_EMPTY)
    success = paired_success([a["success"] for a, _ in pairs], [b["success"] for _, b in pairs])
    nan = math.nan
    progress = paired_mean([nan if a["progress_m"] is None else a["progress_m"] for a, _ in pairs],
                           [nan if b["progress_m"] is None else b["progress_m"] for _, b in pairs])
    return {"pairs": len(pairs), "success_diff": _r(success.diff),
            "success_diff_ci_low": _r(success.ci_low), "success_diff_ci_high": _r(success.ci_high),
            "mcnemar_p": _r(success.p, 6), "progress_diff_m": _r(progress.diff),
            "progress_diff_ci_low_m": _r(progress.ci_low),
            "progress_diff_ci_high_m": _r(progress.ci_high),
            "progress_diff_p": _r(progress.p, 6),
            "separated": int(success.separated or progress.separated)}


def _cell_key(row: Mapping[str, Any]) -> tuple[str, str, str]:
    return row["controller"], row["terrain"], row["fault"]


def cell_rows(rows: Iterable[Mapping[str, Any]], suite: Suite) -> list[dict[str, Any]]:
    """A row per controller x terrain x fault (suite order): its own figures and, for every
    controller but the reference, the paired differences to the reference's cell. Two passes
    over the rows (re-iterable, in plan order: a cell's rows together): the reference's
    seeds first (only what the pairing reads), then each cell as its rows end
    (`metrics.runs_of`), so that one cell's rows are held at a time."""
    reference: dict[tuple[str, str], Rows] = {}
    for r in rows:
        if r["controller"] == suite.reference:
            reference.setdefault((r["terrain"], r["fault"]), []).append(
                {"seed": r["seed"], "success": r["success"], "progress_m": r["progress_m"]})
    found: dict[Any, dict[str, Any]] = {}
    for key, sel in runs_of(rows, _cell_key):
        found[key] = _cell(key, sel, reference, suite)
    return [found.get((c, t, f)) or _cell((c, t, f), [], reference, suite)
            for c in suite.controllers for t in suite.terrains for f in suite.faults]


def _cell(key: tuple[str, str, str], sel: Sequence[Mapping[str, Any]],
          reference: Mapping[tuple[str, str], Rows], suite: Suite) -> dict[str, Any]:
    c, t, f = key
    paired = (dict(_PAIRED_EMPTY) if c == suite.reference
              else paired_summary(sel, reference.get((t, f), [])))
    return {"controller": c, "terrain": t, "fault": f, **_cell_summary(sel),
            "reference": suite.reference, **paired}


def level_rows(cells: Sequence[dict[str, Any]], suite: Suite) -> list[dict[str, Any]]:
    """Per level group (a ladder), controller and fault: the highest level (in the suite's
    order) passed at `pass_rate` or above, the first level that was not, and whether every
    easier level passed too."""
    by = {(c["controller"], c["terrain"], c["fault"]): c for c in cells}
    out = []
    for group, names in suite.levels.items():
        for c in suite.controllers:
            for f in suite.faults:
                rates = [by[(c, t, f)]["success_rate"] for t in names]
                passed = [(rate or 0) >= suite.pass_rate for rate in rates]
                best = max((i for i, p in enumerate(passed) if p), default=None)
                first_fail = next((i for i, p in enumerate(passed) if not p), None)
                out.append({"levels": group, "controller": c, "fault": f,
                            "highest_passed": names[best] if best is not None else None,
                            "first_failed": names[first_fail] if first_fail is not None
                            else None,
                            "all_easier_passed": best is not None and all(passed[:best + 1]),
                            "rates": rates})
    return out


def ladder_verdicts(levels: Sequence[dict[str, Any]], suite: Suite) -> list[dict[str, Any]]:
    """Per ladder and fault condition: whether every controller passes its bottom level and
    none passes its top one (the ladder spans the controllers: "highest level passed" can
    rank them)."""
    out = []
    for group, names in suite.levels.items():
        for f in suite.faults:
            sel = [r for r in levels if r["levels"] == group and r["fault"] == f]
            bottom = all((r["rates"][0] or 0) >= suite.pass_rate for r in sel)
            top = all((r["rates"][-1] or 0) < suite.pass_rate for r in sel)
            out.append({"levels": group, "fault": f, "bottom": names[0], "top": names[-1],
                        "bottom_passed_by_all": bottom, "top_defeats_all": top,
                        "spans": bottom and top})
    return out


def gait_rows(rows: Iterable[Mapping[str, Any]], plan: Plan, suite: Suite
              ) -> list[dict[str, Any]]:
    """For each Associatron controller, terrain and fault: the mean share of its recalls
    that fell in each gait (every gait of the base config). One pass over the rows in plan
    order, a cell at a time (`metrics.runs_of`)."""
    kind_of = {lab["controller"]: k for lab, k in zip(plan.labels, plan.kinds, strict=True)}
    gaits = [g.name for g in plan.base.gaits]

    def shares(key: tuple[str, str, str], sel: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        means = {g: _values(sel, recall_field(g)) for g in gaits}
        return {"controller": key[0], "terrain": key[1], "fault": key[2],
                **{g: _r(v.mean()) if v.size else None for g, v in means.items()}}

    wanted = [(c, t, f) for c in suite.controllers if kind_of.get(c) == "associatron"
              for t in suite.terrains for f in suite.faults]
    associatron = set(wanted)
    found = {key: shares(key, sel) for key, sel in runs_of(rows, _cell_key)
             if key in associatron}
    return [found.get(key) or shares(key, []) for key in wanted]



# ---------------------------------------------------------------------------------------------
# Running it


def resume_suite(run_dir: str | Path) -> Suite:
    """The suite of the benchmark run in `run_dir` (for `--resume` without a FILE)."""
    manifest = read_manifest(run_dir)
    source = str(Path(run_dir) / MANIFEST)
    data = manifest.get("suite")
    if manifest.get("command") != COMMAND or not isinstance(data, dict):
        raise RunFolderError(f"--resume {run_dir}: not a benchmark run")
    try:
        return parse_suite(data, f"{source}: suite")
    except ConfigError as exc:
        raise RunFolderError(first_problem(exc)) from None


def benchmark_experiment(suite: Suite, *, threads: int | None = None,
                         print_report: bool = True) -> Experiment:
    """The suite as an engine experiment: a chunk per cell and `chunk_size` seeds, the
    standard metrics a row (benchmark.csv), the cells, levels, report and figures derived.
    The lines it prints: the report (without `print_report`: where it is) and a summary."""
    plan = plan_suite(suite)
    chunks = plan_chunks(plan.base, plan.points, suite.seed_list, suite.chunk_size,
                         source=suite.source, labels=[" x ".join(lab.values())
                                                      for lab in plan.labels],
                         check=check_world)

    def finish(run: Run, result: EngineResult) -> list[str]:
        cells = cell_rows(result.rows, suite)
        levels = level_rows(cells, suite)
        verdicts = ladder_verdicts(levels, suite)
        gaits = gait_rows(result.rows, plan, suite)
        label = str(run.manifest.get("label") or COMMAND)  # tells concatenated tables apart
        write_csv(run.path / CELLS_FILE, ("label", *CELL_FIELDS),
                  [{"label": label, **cell} for cell in cells])
        text = markdown(suite, cells, levels, verdicts, gaits, [g.name for g in plan.base.gaits],
                        plan.base.experiments.grid.goal_m, result.wall_s)
        with atomic_write(run.path / REPORT_FILE) as handle:
            handle.write(text)
        named = suite.name if label in (COMMAND, suite.name) else f"{suite.name} ({label})"
        figures(run.path, suite, cells, title=f"benchmark {named}")
        separated = sum(1 for c in cells if c["separated"])
        run.update(confidence=CONFIDENCE, episodes=len(result.rows), levels=levels,
                   ladders=verdicts, separated_cells=separated, chunks_run=result.ran)
        report = text if print_report else f"report: {run.path / REPORT_FILE}"
        return [report, f"benchmark: {len(result.rows)} episodes in {result.wall_s:.0f} s; "
                      f"{separated} cells differ from {suite.reference} beyond their paired "
                      "intervals"]

    return Experiment(COMMAND, plan.base, chunks, chunk_runner(threads), finish,
                      table=grid_table(DATA_FILE, chunks, LABELS),
                      row_prefix=grid_prefix(plan.labels), record={"suite": suite.as_json()},
                      mismatch="the suite differs from the one that run started with; resume "
                               "with the same suite and options")


def run_benchmark(suite: Suite, out_dir: str | Path = "results", *,
                  resume: Path | None = None, threads: int | None = None,
                  progress: Progress | None = None, echo: Callable[[str], None] = print,
                  executor: Executor | None = None, print_report: bool = True) -> Path:
    """Run (or finish) the suite; returns the run folder. `print_report`: the whole report on
    `echo` (else only where it is, for --quiet)."""
    return run_experiment(benchmark_experiment(suite, threads=threads,
                                               print_report=print_report),
                          out_dir, resume=resume, executor=executor, progress=progress,
                          echo=echo)
