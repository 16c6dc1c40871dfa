"""`hexgait benchmark`: controllers x terrains x sensor faults x seeds on open ground, each
episode scored by the grid engine's standard metrics (`hexgait.study.engine.grid`), summarised per
cell with confidence intervals (docs/benchmark.md).

The suite is config data (configs/benchmark/default.yaml): each axis a mapping of names to
override dicts. Files of a run: `benchmark.csv` (a row per episode, appended as chunks
finish), `cells.csv` (a row per controller x terrain x fault), `benchmark.md` (the tables),
`benchmark_success.png` and `benchmark_progress.png` (bars with 95 % intervals)."""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, default_config, examples_dir, with_overrides
from hexgait.reading import ConfigError, read_yaml_mapping
from hexgait.runs import MANIFEST, Run, RunFolderError, atomic_write, read_manifest
from hexgait.study.engine.plan import first_problem, plan_chunks
from hexgait.study.engine.records import Progress, one_line
from hexgait.study.engine.runner import EngineResult, Executor, Experiment, Rows, run_experiment
from hexgait.study.experiments.metrics import (
    check_world,
    chunk_runner,
    grid_prefix,
    grid_table,
    recall_field,
)
from hexgait.study.measures.statistics import CONFIDENCE, mean_ci, proportion_ci

COMMAND = "benchmark"
DATA_FILE = "benchmark.csv"
CELLS_FILE = "cells.csv"
REPORT_FILE = "benchmark.md"
AXES = ("controllers", "terrains", "faults")
LABELS = ("controller", "terrain", "fault")  # the label column of each axis
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}$")
_KEYS = {"name", "seeds", "chunk_size", "duration_s", "pass_rate", "base", *AXES, "levels",
         "quick"}
_QUICK_KEYS = {"seeds", "chunk_size", "duration_s", "base", *AXES}
MAX_SEEDS = 10000


def default_suite_path() -> Path:
    return examples_dir() / "benchmark" / "default.yaml"


# ---------------------------------------------------------------------------------------------
# The suite


@dataclass(frozen=True)
class Suite:
    """A benchmark suite: plain data (the manifest records it as is)."""

    name: str
    seeds: int
    chunk_size: int
    duration_s: float | None  # None: each point's own simulation.recall_steps
    pass_rate: float
    base: dict[str, Any]
    controllers: dict[str, dict[str, Any]]
    terrains: dict[str, dict[str, Any]]
    faults: dict[str, dict[str, Any]]
    levels: dict[str, list[str]] = field(default_factory=dict)
    quick: dict[str, Any] = field(default_factory=dict)
    source: str = "suite"

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("source")
        return out


def _bad(source: str, key: str, message: str) -> ConfigError:
    return ConfigError([one_line(f"{source}: {key}: {message}", 400)])


def _number(data: Mapping[str, Any], key: str, source: str, default: Any, *, integer: bool,
            low: float, high: float, where: str = "") -> Any:
    value = data.get(key, default)
    if value is None and default is None:
        return None
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value) \
            or not low <= value <= high:
        what = "an integer" if integer else "a number"
        raise _bad(source, where + key, f"must be {what} in {low:g}..{high:g}, got "
                                        f"{one_line(repr(value), 60)}")
    return value


def _overrides(value: Any, source: str, key: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise _bad(source, key, "must be a mapping of dotted config keys to values, e.g. "
                                "{world.terrain.kind: steps}")
    return dict(value)


def _axis(data: Mapping[str, Any], key: str, source: str) -> dict[str, dict[str, Any]]:
    entries = data.get(key)
    if not isinstance(entries, Mapping) or not entries:
        raise _bad(source, key, "must be a non-empty mapping of names to override mappings")
    out = {}
    for name, value in entries.items():
        if not isinstance(name, str) or not _NAME.match(name):
            raise _bad(source, f"{key}.{name}", "a name must be 1-64 letters, digits or "
                                                "_ . + - (it names table rows and files)")
        out[name] = _overrides(value, source, f"{key}.{name}")
    return out


def parse_suite(data: Mapping[str, Any], source: str) -> Suite:
    """A suite from plain data; ConfigError (one line naming `source` and the key)."""
    unknown = sorted(str(k) for k in data if k not in _KEYS)
    if unknown:
        raise _bad(source, unknown[0], f"not a suite key (allowed: {', '.join(sorted(_KEYS))})")
    name = data.get("name", "suite")
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad(source, "name", "must be 1-64 letters, digits or _ . + -")
    axes = {key: _axis(data, key, source) for key in AXES}
    levels_raw = data.get("levels") or {}
    if not isinstance(levels_raw, Mapping):
        raise _bad(source, "levels", "must map a name to a list of terrain names")
    levels = {}
    for group, names in levels_raw.items():
        if (not isinstance(names, list) or not names
                or any(n not in axes["terrains"] for n in names)):
            raise _bad(source, f"levels.{group}", "must be a non-empty list of terrain names "
                       f"(terrains: {', '.join(axes['terrains'])}), got "
                       f"{one_line(repr(names), 80)}")
        levels[str(group)] = list(names)
    quick = data.get("quick") or {}
    if not isinstance(quick, Mapping):
        raise _bad(source, "quick", "must be a mapping")
    for key, value in quick.items():
        if key not in _QUICK_KEYS:
            raise _bad(source, f"quick.{key}", "not a quick key (allowed: "
                                               f"{', '.join(sorted(_QUICK_KEYS))})")
        if key == "base":
            _overrides(value, source, "quick.base")
        elif key in AXES and (not isinstance(value, list) or not value
                            or any(v not in axes[key] for v in value)):
            raise _bad(source, f"quick.{key}", f"must be a non-empty list of {key} names "
                       f"({', '.join(axes[key])}), got {one_line(repr(value), 80)}")
    number = partial(_number, source=source)
    for key, default, integer, low, high in (("seeds", 1, True, 1, MAX_SEEDS),
                                             ("chunk_size", 1, True, 1, 1000),
                                             ("duration_s", 1.0, False, 0.01, 3600)):
        if key in quick:
            number(quick, key, default=default, integer=integer, low=low, high=high,
                   where="quick.")
    return Suite(
        name=name,
        seeds=number(data, "seeds", default=30, integer=True, low=1, high=MAX_SEEDS),
        chunk_size=number(data, "chunk_size", default=30, integer=True, low=1, high=1000),
        duration_s=number(data, "duration_s", default=None, integer=False, low=0.01,
                          high=3600),
        pass_rate=number(data, "pass_rate", default=0.8, integer=False, low=0, high=1),
        base=_overrides(data.get("base"), source, "base"), levels=levels, quick=dict(quick),
        source=source, **axes)


def load_suite(path: str | Path | None = None) -> Suite:
    """The suite file at `path` (None: configs/benchmark/default.yaml); ConfigError."""
    path = Path(path) if path is not None else default_suite_path()
    data = read_yaml_mapping(path, empty="the file is empty; expected a benchmark suite "
                                         "(see configs/benchmark/default.yaml)")
    return parse_suite(data, str(path))


def quick_suite(suite: Suite) -> Suite:
    """The suite cut to its `quick` section (a tiny run for CI)."""
    q = suite.quick
    keep = {key: {n: getattr(suite, key)[n] for n in q[key]} for key in AXES if key in q}
    terrains = keep.get("terrains", suite.terrains)
    levels = {g: [n for n in names if n in terrains] for g, names in suite.levels.items()}
    return replace(suite, **{k: q[k] for k in ("seeds", "chunk_size", "duration_s") if k in q},
                   **keep, base={**suite.base, **(q.get("base") or {})},
                   levels={g: n for g, n in levels.items() if n},
                   name=f"{suite.name}-quick", quick={})


@dataclass(frozen=True)
class Plan:
    base: ExperimentConfig  # the embedded default with the suite's base
    points: list[dict[str, Any]]
    labels: list[dict[str, str]]  # controller, terrain, fault of each point
    kinds: list[str]  # controller.kind of each point


def plan_suite(suite: Suite) -> Plan:
    """Every point's overrides, each axis entry validated on its own first (so that an error
    names it); ConfigError of one line."""
    try:
        base = with_overrides(default_config(), suite.base, f"{suite.source}: base")
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None
    for axis in AXES:
        for name, entry in getattr(suite, axis).items():
            try:
                with_overrides(base, entry, f"{suite.source}: {axis}.{name}")
            except ConfigError as exc:
                raise ConfigError([first_problem(exc)]) from None
    points, labels, kinds = [], [], []
    for c, controller in suite.controllers.items():
        for t, terrain in suite.terrains.items():
            for f, fault in suite.faults.items():
                point = {**controller, **terrain, **fault}
                where = f"{suite.source}: {c} x {t} x {f}"
                try:
                    config = with_overrides(base, point, where)
                except ConfigError as exc:
                    raise ConfigError([first_problem(exc)]) from None
                if suite.duration_s is not None:
                    steps = max(1, round(suite.duration_s / config.simulation.phase_s))
                    point["simulation.recall_steps"] = steps
                points.append(point)
                labels.append({"controller": c, "terrain": t, "fault": f})
                kinds.append(config.controller.kind)
    return Plan(base, points, labels, kinds)


# ---------------------------------------------------------------------------------------------
# Cells, tables, figures

CELL_FIELDS = ("controller", "terrain", "fault", "n", "successes", "success_rate",
               "success_ci_low", "success_ci_high", "progress_mean_m", "progress_sd_m",
               "progress_ci_low_m", "progress_ci_high_m", "speed_mean_m_s", "fell", "collided",
               "unstable", "cost_of_transport_median", "heading_drift_mean_deg",
               "deviation_mean_m", "deviation_ci_low_m", "deviation_ci_high_m",
               "mean_similarity")


def _r(value: float, digits: int = 4) -> float | None:
    return round(float(value), digits) if math.isfinite(value) else None


def _values(rows: Rows, key: str) -> np.ndarray:
    return np.array([r[key] for r in rows if r[key] is not None], dtype=float)


def cell_rows(rows: Rows, suite: Suite) -> list[dict[str, Any]]:
    """A row per controller x terrain x fault (suite order): the success rate with its
    Wilson interval, the mean progress with its t interval, and the other means."""
    groups: dict[tuple[str, str, str], Rows] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["terrain"], r["fault"]), []).append(r)
    out = []
    for c in suite.controllers:
        for t in suite.terrains:
            for f in suite.faults:
                sel = groups.get((c, t, f), [])
                ok = proportion_ci(sum(r["success"] for r in sel), len(sel))
                progress = mean_ci(_values(sel, "progress_m"))
                deviation = mean_ci(_values(sel, "deviation_m"))
                cot = _values(sel, "cost_of_transport")
                speed, drift, sim = (_values(sel, k) for k in
                                     ("mean_speed_m_s", "heading_drift_deg", "mean_similarity"))
                out.append({
                    "controller": c, "terrain": t, "fault": f, "n": len(sel),
                    "successes": ok.k, "success_rate": _r(ok.rate),
                    "success_ci_low": _r(ok.ci_low), "success_ci_high": _r(ok.ci_high),
                    "progress_mean_m": _r(progress.mean), "progress_sd_m": _r(progress.sd),
                    "progress_ci_low_m": _r(progress.ci_low),
                    "progress_ci_high_m": _r(progress.ci_high),
                    "speed_mean_m_s": _r(speed.mean()) if speed.size else None,
                    "fell": sum(r["fell"] for r in sel),
                    "collided": sum(r["collided"] for r in sel),
                    "unstable": sum(r["unstable"] for r in sel),
                    "cost_of_transport_median": _r(float(np.median(cot)), 3) if cot.size
                    else None,
                    "heading_drift_mean_deg": _r(drift.mean(), 2) if drift.size else None,
                    "deviation_mean_m": _r(deviation.mean),
                    "deviation_ci_low_m": _r(deviation.ci_low),
                    "deviation_ci_high_m": _r(deviation.ci_high),
                    "mean_similarity": _r(sim.mean()) if sim.size else None})
    return out


def level_rows(cells: Sequence[dict[str, Any]], suite: Suite) -> list[dict[str, Any]]:
    """Per level group, controller and fault: the highest level (in the suite's order)
    passed at `pass_rate` or above, and whether every easier level passed too."""
    by = {(c["controller"], c["terrain"], c["fault"]): c for c in cells}
    out = []
    for group, names in suite.levels.items():
        for c in suite.controllers:
            for f in suite.faults:
                passed = [(by[(c, t, f)]["success_rate"] or 0) >= suite.pass_rate
                          for t in names]
                best = max((i for i, p in enumerate(passed) if p), default=None)
                out.append({"levels": group, "controller": c, "fault": f,
                            "highest_passed": names[best] if best is not None else None,
                            "all_easier_passed": best is not None and all(passed[:best + 1]),
                            "rates": [by[(c, t, f)]["success_rate"] for t in names]})
    return out


def gait_rows(rows: Rows, plan: Plan, suite: Suite) -> list[dict[str, Any]]:
    """For each Associatron controller, terrain and fault: the mean share of its recalls
    that fell in each gait (every gait of the base config)."""
    kind_of = {lab["controller"]: k for lab, k in zip(plan.labels, plan.kinds, strict=True)}
    gaits = [g.name for g in plan.base.gaits]
    out = []
    for c in suite.controllers:
        if kind_of.get(c) != "associatron":
            continue
        for t in suite.terrains:
            for f in suite.faults:
                sel = [r for r in rows if (r["controller"], r["terrain"], r["fault"]) == (c, t, f)]
                shares = {g: _values(sel, recall_field(g)) for g in gaits}
                out.append({"controller": c, "terrain": t, "fault": f,
                            **{g: _r(v.mean()) if v.size else None for g, v in shares.items()}})
    return out


def _pct(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.0f}"


def _m(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def markdown(suite: Suite, cells: Sequence[dict[str, Any]], levels: Sequence[dict[str, Any]],
             gaits: Sequence[dict[str, Any]], plan: Plan, wall_s: float) -> str:
    by = {(c["controller"], c["terrain"], c["fault"]): c for c in cells}
    n = sum(c["n"] for c in cells)
    goal = plan.base.experiments.grid.goal_m
    limit = (f"{suite.duration_s:g} s" if suite.duration_s is not None
             else "each point's recall_steps x phase_s")
    lines = [f"# Benchmark `{suite.name}`", "",
             f"{n} episodes ({len(suite.controllers)} controllers x {len(suite.terrains)} "
             f"terrains x {len(suite.faults)} fault conditions x {suite.seeds} seeds), open "
             f"ground, success = {goal:g} m along the start heading within {limit} without a "
             f"fall or collision; {wall_s:.0f} s wall. Intervals: {CONFIDENCE:.0%} (success: "
             "Wilson; progress: Student t).", "",
             "## Success rate (%)", "",
             "| terrain | " + " | ".join(f"{c} / {f}" for c in suite.controllers
                                       for f in suite.faults) + " |",
             "|---|" + "---:|" * (len(suite.controllers) * len(suite.faults))]
    for t in suite.terrains:
        lines.append(f"| {t} | " + " | ".join(_pct(by[(c, t, f)]["success_rate"])
                                             for c in suite.controllers
                                             for f in suite.faults) + " |")
    lines += ["", "## Every cell", "",
              "| controller | terrain | faults | n | success % [CI] | progress m [CI] | fell "
              "| CoT (median) | deviation m |",
              "|---|---|---|---:|---|---|---:|---:|---:|"]
    for c in cells:
        lines.append(
            f"| {c['controller']} | {c['terrain']} | {c['fault']} | {c['n']} | "
            f"{_pct(c['success_rate'])} [{_pct(c['success_ci_low'])}, "
            f"{_pct(c['success_ci_high'])}] | {_m(c['progress_mean_m'])} "
            f"[{_m(c['progress_ci_low_m'])}, {_m(c['progress_ci_high_m'])}] | {c['fell']} | "
            f"{_m(c['cost_of_transport_median'])} | {_m(c['deviation_mean_m'])} |")
    if levels:
        lines += ["", f"## Highest difficulty level passed (success >= {suite.pass_rate:.0%})",
                  "", "| levels | controller | faults | highest passed | success % by level |",
                  "|---|---|---|---|---|"]
        for r in levels:
            best = r["highest_passed"] or "none"
            if r["highest_passed"] and not r["all_easier_passed"]:
                best += " (an easier level failed)"
            lines.append(f"| {r['levels']} | {r['controller']} | {r['fault']} | {best} | "
                         + ", ".join(_pct(v) for v in r["rates"]) + " |")
    if gaits:
        names = [g.name for g in plan.base.gaits]
        lines += ["", "## Which gait the Associatron recalled where (% of recalls)", "",
                  "| controller | terrain | faults | " + " | ".join(names) + " |",
                  "|---|---|---|" + "---:|" * len(names)]
        for r in gaits:
            lines.append(f"| {r['controller']} | {r['terrain']} | {r['fault']} | "
                         + " | ".join(_pct(r[g]) for g in names) + " |")
    return "\n".join(lines) + "\n"


def figures(run_dir: Path, suite: Suite, cells: Sequence[dict[str, Any]]) -> None:
    """benchmark_success and benchmark_progress: a panel per fault condition, bars per
    terrain and controller with their 95 % intervals."""
    from matplotlib.figure import Figure

    from hexgait.study.views.plots import save_figure

    by = {(c["controller"], c["terrain"], c["fault"]): c for c in cells}
    terrains, controllers = list(suite.terrains), list(suite.controllers)
    x = np.arange(len(terrains))
    width = 0.8 / len(controllers)
    for stem, key, low, high, scale, label in (
            ("benchmark_success", "success_rate", "success_ci_low", "success_ci_high", 100,
             "success rate (%)"),
            ("benchmark_progress", "progress_mean_m", "progress_ci_low_m", "progress_ci_high_m",
             1, "progress along the start heading (m)")):
        fig = Figure(figsize=(max(6.0, 1.1 * len(terrains)), 3.2 * len(suite.faults)))
        axes = np.atleast_1d(fig.subplots(len(suite.faults), 1, squeeze=False)[:, 0])
        for ax, f in zip(axes, suite.faults, strict=True):
            for i, c in enumerate(controllers):
                sel = [by[(c, t, f)] for t in terrains]
                mid = np.array([s[key] if s[key] is not None else np.nan for s in sel]) * scale
                lo = np.array([s[low] if s[low] is not None else np.nan for s in sel]) * scale
                hi = np.array([s[high] if s[high] is not None else np.nan for s in sel]) * scale
                err = np.nan_to_num(np.vstack([mid - lo, hi - mid]), nan=0.0).clip(min=0)
                ax.bar(x + (i - (len(controllers) - 1) / 2) * width, np.nan_to_num(mid), width,
                       yerr=err, capsize=2, label=c)
            ax.set_xticks(x, terrains, rotation=30, ha="right", fontsize=8)
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(f"faults: {f}", fontsize=9)
            if key == "success_rate":
                ax.set_ylim(0, 125)  # room above 100 % for the legend
                ax.set_yticks(range(0, 101, 20))
                ax.axhline(100 * suite.pass_rate, color="0.5", lw=0.8, ls="--")
        axes[0].legend(fontsize=8, ncols=len(controllers), loc="upper center")
        fig.suptitle(f"benchmark {suite.name}: {label}, {CONFIDENCE:.0%} intervals",
                     fontsize=10)
        fig.tight_layout()
        save_figure(fig, run_dir / stem)


def _write_csv(path: Path, fields: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    with atomic_write(path, newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(fields))
        writer.writeheader()
        writer.writerows({k: "" if r[k] is None else r[k] for k in fields} for r in rows)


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


def total_episodes(suite: Suite) -> int:
    return len(suite.controllers) * len(suite.terrains) * len(suite.faults) * suite.seeds


def benchmark_experiment(suite: Suite, *, threads: int | None = None) -> Experiment:
    """The suite as an engine experiment: a chunk per cell and `chunk_size` seeds, the
    standard metrics a row (benchmark.csv), the cells, levels, report and figures derived."""
    plan = plan_suite(suite)
    chunks = plan_chunks(plan.base, plan.points, suite.seeds, suite.chunk_size,
                         source=suite.source, labels=[" x ".join(lab.values())
                                                      for lab in plan.labels],
                         check=check_world)

    def finish(run: Run, result: EngineResult) -> list[str]:
        cells = cell_rows(result.rows, suite)
        levels = level_rows(cells, suite)
        gaits = gait_rows(result.rows, plan, suite)
        _write_csv(run.path / CELLS_FILE, CELL_FIELDS, cells)
        text = markdown(suite, cells, levels, gaits, plan, result.wall_s)
        with atomic_write(run.path / REPORT_FILE) as handle:
            handle.write(text)
        figures(run.path, suite, cells)
        run.update(confidence=CONFIDENCE, episodes=len(result.rows), levels=levels,
                   chunks_run=result.ran)
        return [text, f"benchmark: {len(result.rows)} episodes in {result.wall_s:.0f} s"]

    return Experiment(COMMAND, plan.base, chunks, chunk_runner(threads), finish,
                      table=grid_table(DATA_FILE, chunks, LABELS),
                      row_prefix=grid_prefix(plan.labels), record={"suite": suite.as_json()},
                      mismatch="the suite differs from the one that run started with; resume "
                               "with the same suite and options")


def run_benchmark(suite: Suite, out_dir: str | Path = "results", *,
                  resume: Path | None = None, threads: int | None = None,
                  progress: Progress | None = None, echo: Callable[[str], None] = print,
                  executor: Executor | None = None) -> Path:
    """Run (or finish) the suite; returns the run folder."""
    return run_experiment(benchmark_experiment(suite, threads=threads), out_dir, resume=resume,
                          executor=executor, progress=progress, echo=echo)
