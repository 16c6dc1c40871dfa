"""`hexgait sweep --grid KEY=V1,V2 ...`: the Cartesian product of any dotted config keys, times
N seeds, run on the grid engine (`study.grid`: chunks of episodes, one row of standard metrics
an episode, CSV appended per chunk, resume) by the local executor or a Dask cluster
(`study.executors`), with the same numbers whichever ran it (docs/cluster.md).

The run folder holds sweep.csv (one row per episode, a column per grid key), summary.csv and
summary.md (per point: n, the mean of each metric with its t interval, the rates of success,
falls and collisions with Wilson intervals) and one figure per grid key (the chosen metrics
against the key's values, a line per combination of the other keys)."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hexgait.columns import stat_column
from hexgait.config import ExperimentConfig, config_from_mapping, parse_override
from hexgait.reading import ConfigError
from hexgait.runs import MANIFEST, Run, RunFolderError, atomic_write, read_manifest
from hexgait.study.engine.executors import bind
from hexgait.study.engine.plan import plan_chunks
from hexgait.study.engine.records import one_line
from hexgait.study.engine.runner import EngineResult, Experiment, run_experiment
from hexgait.study.engine.table import write_csv
from hexgait.study.experiments.metrics import (
    METRIC_FIELDS,
    check_world,
    chunk_runner,
    grid_prefix,
    grid_table,
    runs_of,
)
from hexgait.study.measures.statistics import CONFIDENCE, mean_ci, proportion_ci

COMMAND = "sweep"
DATA_FILE = "sweep.csv"
SUMMARY_FILE = "summary.csv"
REPORT_FILE = "summary.md"
SPEC_KEY = "sweep"  # the manifest's record of the grid (run_grid keeps its own under "grid")
#: Metrics summarised by mean and t interval; the 0/1 ones by rate and Wilson interval.
MEAN_METRICS = tuple(m for m in METRIC_FIELDS
                     if m not in ("point", "seed", "episode_s", "goal_m", "success",
                                  "reached_goal", "fell", "collided", "unstable"))
RATE_METRICS = ("success", "reached_goal", "fell", "collided", "unstable")
DEFAULT_METRICS = ("progress_m",)
MAX_POINTS = 10_000
MAX_SEEDS = 10_000
#: Columns of sweep.csv and summary.csv that a grid key's column must not repeat.
RESERVED = frozenset({*METRIC_FIELDS, "chunk", "n"})
MAX_SERIES = 12  # lines in one figure; more combinations are left out of the figure (said)

Progress = Callable[[int], None]


@dataclass(frozen=True)
class GridSpec:
    """The grid: its keys in the order given and each key's values."""

    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]

    def points(self) -> list[dict[str, Any]]:
        return [dict(zip(self.keys, combo, strict=True))
                for combo in itertools.product(*self.values)]

    @property
    def columns(self) -> tuple[str, ...]:
        """The table column of each key: the key, or `grid.<key>` for a key that is also a
        column of the rows (`seed`, say), so that no column is written twice."""
        return tuple(f"grid.{k}" if k in RESERVED or k.startswith("recalls_") else k
                     for k in self.keys)

    def labels(self) -> list[dict[str, str]]:
        return [{c: value_text(v) for c, v in zip(self.columns, p.values(), strict=True)}
                for p in self.points()]

    def as_json(self) -> dict[str, Any]:
        return {"keys": list(self.keys), "values": [list(v) for v in self.values]}


def value_text(value: Any) -> str:
    """A grid value as it goes into a CSV cell and a label: a string as it is, anything else
    as compact JSON (which YAML reads back: 2, 0.1, true, null, [-1.1,0.2])."""
    return value if isinstance(value, str) else json.dumps(value, separators=(",", ":"))


def parse_grid(texts: Sequence[str], source: str = "--grid") -> GridSpec:
    """Each 'dotted.key=V1,V2,...' (the values read as one YAML flow list, so a value may itself
    be a list: `world.obstacles.0.center=[-1.1,0.2],[-1.3,0.2]`). ConfigError of one line
    naming the option, the key and what is wrong."""
    if not texts:
        raise ConfigError([f"{source}: give at least one --grid KEY=V1,V2,..."])
    keys: list[str] = []
    values: list[tuple[Any, ...]] = []
    for text in texts:
        key = parse_override(text.partition("=")[0] + "=", source)[0]  # checks the key
        raw_text = text.partition("=")[2].strip()
        if key in keys:
            raise ConfigError([f"{source} {key}: the key is given twice; put all its values "
                               "in one --grid"])
        try:
            parsed = yaml.safe_load("[" + raw_text + "]") if raw_text else []
        except yaml.YAMLError as exc:
            reason = str(exc).splitlines()[0]
            raise ConfigError([f"{source} {key}: {raw_text!r} is not a comma-separated list "
                               f"of YAML values ({reason})"]) from None
        if not isinstance(parsed, list) or not parsed:
            raise ConfigError([f"{source} {key}: no values; expected KEY=V1,V2,..."])
        if len({json.dumps(v, sort_keys=True) for v in parsed}) != len(parsed):
            raise ConfigError([f"{source} {key}: a value is given twice: {raw_text!r}"])
        keys.append(key)
        values.append(tuple(parsed))
    total = int(np.prod([len(v) for v in values]))
    if total > MAX_POINTS:
        raise ConfigError([f"{source}: the grid has {total} points; at most {MAX_POINTS} are "
                           "allowed"])
    return GridSpec(tuple(keys), tuple(values))


def grid_from_json(data: Any, source: str) -> GridSpec:
    """The grid a manifest recorded, checked as a new --grid is: valid dotted keys, each
    once, at least one value each, at most MAX_POINTS points (RunFolderError, one line)."""
    try:
        keys = tuple(data["keys"])
        values = tuple(tuple(v) for v in data["values"])
    except (KeyError, TypeError) as exc:
        raise RunFolderError(f"{source}: sweep.grid: unreadable ({exc})") from None
    if (len(keys) != len(values) or not keys or not all(isinstance(k, str) for k in keys)
            or len(set(keys)) != len(keys) or not all(values)):
        raise RunFolderError(f"{source}: sweep.grid: not a grid of distinct keys, each with "
                             "values")
    try:
        for key in keys:
            parse_override(key + "=", f"{source}: sweep.grid")
    except ConfigError as exc:
        raise RunFolderError(exc.problems[0]) from None
    total = math.prod(len(v) for v in values)
    if total > MAX_POINTS:
        raise RunFolderError(f"{source}: sweep.grid: {total} points; at most {MAX_POINTS} are "
                             "allowed")
    return GridSpec(keys, values)


# ---------------------------------------------------------------------------------------------
# Summaries


def _r(value: float, digits: int = 4) -> float | None:
    return round(float(value), digits) if np.isfinite(value) else None


def mean_metrics(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The metrics summarised by their mean: MEAN_METRICS and each gait's recall share."""
    recalls = dict.fromkeys(k for r in rows for k in r if k.startswith("recalls_"))
    return [*MEAN_METRICS, *recalls]


def summary_rows(rows: Iterable[Mapping[str, Any]], grid: GridSpec
                 ) -> tuple[list[dict[str, Any]], list[str]]:
    """One row per grid point: its key values, n, each metric's mean and t interval, each
    rate and its Wilson interval (statistics.CONFIDENCE); and the metrics summarised by
    their mean (`mean_metrics` of all the rows). One pass over the rows in plan order,
    holding one point's rows at a time (`metrics.runs_of`)."""
    labels = grid.labels()
    means: dict[str, None] = {}
    by_point: dict[Any, tuple[int, dict[str, dict[str, Any]], dict[str, Any]]] = {}
    for point, sel in runs_of(rows, lambda r: r["point"]):
        means.update(dict.fromkeys(mean_metrics(sel)))
        by_point[point] = (len(sel), {m: _mean_stats(m, sel) for m in mean_metrics(sel)},
                           _rate_stats(sel))
    metrics = list(means) or list(MEAN_METRICS)
    out = []
    for i, label in enumerate(labels):
        # a metric no row of the point has (another point's gait) summarises no values
        n, stats, rates = by_point.get(i, (0, {}, _rate_stats([])))
        row: dict[str, Any] = {**label, "n": n}
        for m in metrics:
            row.update(stats[m] if m in stats else _mean_stats(m, []))
        row.update(rates)
        out.append(row)
    return out, metrics


def _mean_stats(metric: str, sel: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    ci = mean_ci([np.nan if r.get(metric) is None else r[metric] for r in sel])
    return {stat_column(metric, "mean"): _r(ci.mean), stat_column(metric, "ci_low"): _r(ci.ci_low),
            stat_column(metric, "ci_high"): _r(ci.ci_high), stat_column(metric, "n"): ci.n}


def _rate_stats(sel: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for m in RATE_METRICS:
        ci = proportion_ci(sum(int(r[m] or 0) for r in sel), len(sel))
        out.update({stat_column(m, s): _r(v) for s, v in
                    (("rate", ci.rate), ("ci_low", ci.ci_low), ("ci_high", ci.ci_high))})
    return out


def summary_fields(grid: GridSpec, metrics: Sequence[str]) -> list[str]:
    """The columns of summary.csv; `metrics`: those summarised by their mean."""
    fields = [*grid.columns, "n"]
    for m in metrics:
        fields += [stat_column(m, s) for s in ("mean", "ci_low", "ci_high", "n")]
    for m in RATE_METRICS:
        fields += [stat_column(m, s) for s in ("rate", "ci_low", "ci_high")]
    return fields


def _fmt(row: Mapping[str, Any], metric: str) -> str:
    if metric in RATE_METRICS:
        rate, low, high = (row[stat_column(metric, s)] for s in ("rate", "ci_low", "ci_high"))
        return "–" if rate is None else f"{rate:.0%} [{low:.0%}, {high:.0%}]"
    mean, low, high = (row[stat_column(metric, s)] for s in ("mean", "ci_low", "ci_high"))
    if mean is None:
        return "–"
    return f"{mean:.3g}" if low is None else f"{mean:.3g} [{low:.3g}, {high:.3g}]"


def markdown(grid: GridSpec, summary: Sequence[Mapping[str, Any]], metrics: Sequence[str],
             seeds: int, wall_s: float, where: str) -> str:
    shown = [*metrics, *(m for m in ("success", "fell", "collided") if m not in metrics)]
    lines = [f"# sweep: {len(summary)} points x {seeds} seeds ({where}, {wall_s:.0f} s)", "",
             f"Means with {CONFIDENCE:.0%} t intervals; rates with Wilson intervals.", "",
             "| " + " | ".join([*grid.keys, "n", *shown]) + " |",
             "|" + "---|" * (len(grid.keys) + 1 + len(shown))]
    for row in summary:
        cells = [str(row[k]) for k in grid.columns] + [str(row["n"])]
        cells += [_fmt(row, m) for m in shown]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figures(run_dir: Path, grid: GridSpec, summary: Sequence[Mapping[str, Any]],
            metrics: Sequence[str], title: str = "") -> list[str]:
    """sweep_<key>.png per grid key: each metric against the key's values (categorical), a
    line per combination of the other keys, with the intervals as error bars (`title`: what
    the figures' titles start with, e.g. the run's label; then "sweep of <key in words>")."""
    notes = []
    for k_index, (name, key) in enumerate(zip(grid.keys, grid.columns, strict=True)):
        others = [k for k in grid.columns if k != key]
        combos = sorted({tuple(r[o] for o in others) for r in summary})
        if len(combos) > MAX_SERIES:
            notes.append(f"sweep_{_file_part(name)}.png: the first {MAX_SERIES} of "
                         f"{len(combos)} combinations of the other keys")
            combos = combos[:MAX_SERIES]
        fig = sweep_figure(grid, k_index, summary, metrics, combos, title=title)
        fig.savefig(run_dir / f"sweep_{_file_part(name)}.png", dpi=110)
    return notes


def sweep_figure(grid: GridSpec, k_index: int, summary: Sequence[Mapping[str, Any]],
                 metrics: Sequence[str], combos: Sequence[tuple] | None = None, *,
                 title: str = ""):
    """One grid key's figure: a panel per metric against the key's values, a line per
    combination (`combos`, default all) of the other keys' values; axes in words with units
    (`views.labels`), n and the intervals said under the axes, the legend beside them."""
    from matplotlib.figure import Figure

    from hexgait.study.views.figure_text import caption, interval_caption, legend_beside
    from hexgait.study.views.labels import config_key_label, metric_label, short_name

    name, key = grid.keys[k_index], grid.columns[k_index]
    others = [k for k in grid.columns if k != key]
    other_names = [n for n, k in zip(grid.keys, grid.columns, strict=True) if k != key]
    if combos is None:
        combos = sorted({tuple(r[o] for o in others) for r in summary})
    fig = Figure(figsize=(4.2 * len(metrics) + (2.2 if others else 0.4), 3.8),
                 layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    xs = [value_text(v) for v in grid.values[k_index]]
    for ax, metric in zip(axes, metrics, strict=True):
        rate = metric in RATE_METRICS
        mid = stat_column(metric, "rate" if rate else "mean")
        col_low, col_high = stat_column(metric, "ci_low"), stat_column(metric, "ci_high")
        for combo in combos:
            sel = {r[key]: r for r in summary if tuple(r[o] for o in others) == combo}
            y = np.array([np.nan if sel[x][mid] is None else sel[x][mid] for x in xs])
            low = np.array([np.nan if sel[x][col_low] is None
                            else sel[x][col_low] for x in xs])
            high = np.array([np.nan if sel[x][col_high] is None
                             else sel[x][col_high] for x in xs])
            err = np.vstack([np.nan_to_num(y - low), np.nan_to_num(high - y)])
            label = ", ".join(str(c) for c in combo)  # the legend's title names the keys
            ax.errorbar(range(len(xs)), y, yerr=err, marker="o", capsize=3,
                        label=label or None)
        ax.set_xticks(range(len(xs)), xs)
        ax.set_xlabel(config_key_label(name))
        ax.set_ylabel(metric_label(metric) if rate else f"mean {metric_label(metric)}")
        ax.grid(alpha=0.3)
    if others:
        legend_beside(axes[-1], title=", ".join(short_name(n) for n in other_names),
                      title_fontsize=7)
    what = f"sweep of {short_name(name)}"
    fig.suptitle(f"{title}: {what}" if title else what, fontsize=10)
    kinds = {"rate" if m in RATE_METRICS else "mean" for m in metrics}
    what = " and ".join(w for k, w in (("mean", "t interval of the mean"),
                                       ("rate", "Wilson interval of the rate")) if k in kinds)
    caption(fig, interval_caption([int(r["n"]) for r in summary], "seeds", what))
    return fig


def _file_part(key: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in key)



# ---------------------------------------------------------------------------------------------
# Running it


@dataclass(frozen=True)
class SweepPlan:
    base: ExperimentConfig
    grid: GridSpec
    seeds: int
    chunk_size: int
    metrics: tuple[str, ...]

    def as_json(self) -> dict[str, Any]:
        return {"grid": self.grid.as_json(), "seeds": self.seeds, "chunk_size": self.chunk_size,
                "metrics": list(self.metrics)}


def check_metrics(metrics: Sequence[str], config: ExperimentConfig) -> tuple[str, ...]:
    """The --metric names, each a summarised metric or `recalls_<gait>` of the config's gaits."""
    allowed = (*MEAN_METRICS, *RATE_METRICS, *(f"recalls_{g.name}" for g in config.gaits))
    for m in metrics:
        if m not in allowed:
            raise ConfigError([f"--metric {m!r}: expected one of {', '.join(allowed)}"])
    return tuple(metrics) or DEFAULT_METRICS


def resume_plan(run_dir: str | Path) -> SweepPlan:
    """The plan of the sweep in `run_dir` (base config, grid, seeds, chunking) from its
    manifest, for `--resume`."""
    manifest = read_manifest(run_dir)
    source = str(Path(run_dir) / MANIFEST)
    spec = manifest.get(SPEC_KEY)
    if manifest.get("command") != COMMAND or not isinstance(spec, dict):
        raise RunFolderError(f"--resume {run_dir}: not a sweep run")
    try:
        base = config_from_mapping(manifest["config"], f"{source}: config")
    except (KeyError, TypeError) as exc:
        raise RunFolderError(f"{source}: config: unreadable ({exc})") from None
    except ConfigError as exc:
        raise RunFolderError(exc.problems[0]) from None
    grid = grid_from_json(spec.get("grid"), source)
    for key, high in (("seeds", MAX_SEEDS), ("chunk_size", MAX_SEEDS)):
        value = spec.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= high:
            raise RunFolderError(f"{source}: sweep.{key}: {one_line(repr(value), 40)}; expected "
                                 f"an integer 1..{high}")
    metrics = spec.get("metrics") or []
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise RunFolderError(f"{source}: sweep.metrics: expected a list of metric names")
    try:
        return SweepPlan(base, grid, spec["seeds"], spec["chunk_size"],
                         check_metrics(metrics, base))
    except ConfigError as exc:
        raise RunFolderError(f"{source}: sweep.metrics: {exc.problems[0]}") from None


def sweep_experiment(plan: SweepPlan, *, threads: int | None = None,
                     where: str = "local") -> Experiment:
    """The sweep as an engine experiment: a chunk per point and `chunk_size` seeds, the
    standard metrics a row (sweep.csv), the summary, report and figures derived."""
    labels = plan.grid.labels()
    chunks = plan_chunks(plan.base, plan.grid.points(), plan.seeds, plan.chunk_size,
                         source="--grid", labels=[" ".join(f"{k}={v}" for k, v in lab.items())
                                                  for lab in labels],
                         check=check_world)

    def finish(run: Run, result: EngineResult) -> list[str]:
        label = str(run.manifest.get("label") or COMMAND)  # tells concatenated tables apart
        summary, metrics = summary_rows(result.rows, plan.grid)
        write_csv(run.path / SUMMARY_FILE, ["label", *summary_fields(plan.grid, metrics)],
                  [{"label": label, **row} for row in summary])
        text = markdown(plan.grid, summary, plan.metrics, plan.seeds, result.wall_s, where)
        text = text.replace("# sweep:", f"# sweep {label}:", 1)
        with atomic_write(run.path / REPORT_FILE) as handle:
            handle.write(text)
        notes = figures(run.path, plan.grid, summary, plan.metrics, title=label)
        run.update(confidence=CONFIDENCE, episodes=len(result.rows), chunks_run=result.ran,
                   executor=where)
        return [*notes, text, f"sweep: {len(result.rows)} episodes in {result.wall_s:.0f} s"]

    return Experiment(COMMAND, plan.base, chunks, chunk_runner(threads), finish,
                      table=grid_table(DATA_FILE, chunks, plan.grid.columns),
                      row_prefix=grid_prefix(labels), record={SPEC_KEY: plan.as_json()},
                      mismatch="the grid differs from the one this run started with; resume "
                               "with the same suite and options")


def run_sweep(plan: SweepPlan, out_dir: str | Path = "results", *,
              resume: Path | None = None, threads: int | None = None,
              executor: str = "local", scheduler: str | None = None,
              workers: int | None = None, timeout_s: float | None = None,
              progress: Progress | None = None, echo: Callable[[str], None] = print,
              announce: bool = True) -> Path:
    """Run (or finish) the sweep; returns the run folder. `announce`: say on `echo` where
    the chunks run (not a result line: --quiet leaves it out)."""
    experiment = sweep_experiment(plan, threads=threads, where=executor)
    run_on = bind(executor, scheduler=scheduler, workers=workers, timeout_s=timeout_s,
                  echo=echo if announce else None)
    return run_experiment(experiment, out_dir, resume=resume, executor=run_on,
                          progress=progress, echo=echo)
