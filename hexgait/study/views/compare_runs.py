"""`hexgait compare-runs RUN_DIR...`: several runs side by side in a new run folder.

Each run is named by its label (the manifest's `label`: --label, else its config file's
stem; a run of an older hexgait without one: its folder's name), and two runs with the
same label by the label and their folder's name (`run_labels`).

runs.csv (a row per run: its folder, label, command, status and every number of its
summary), config_diff.csv (the config keys whose values differ between the runs, a column
per run folder), deviations.csv
(each run's torso path against the first's, with the measures of `compare`:
`deviation.time_aligned` and `deviation.path_distance`), trajectories.png/.svg (the paths
overlaid on the first run's world), similarity.png/.svg (the runs with recalls) and
gait.png/.svg (a gait diagram per run)."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.study.engine.table import write_csv
from hexgait.study.measures.deviation import path_distance, time_aligned
from hexgait.study.rundata.data import RunData, RunDataError, load_run


def flatten(value: Any, prefix: str = "", lists: bool = True) -> dict[str, Any]:
    """Nested mappings as dotted keys; lists as JSON text (one cell), or with `lists`
    False left out (a table of numbers: one value a cell, docs/tables.md)."""
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for key, item in value.items():
            out |= flatten(item, f"{prefix}.{key}" if prefix else str(key), lists)
        return out
    if isinstance(value, list | tuple):
        return {prefix: json.dumps(value)} if lists else {}
    return {prefix: value}


def config_differences(runs: Sequence[RunData]) -> list[dict[str, Any]]:
    """A row per config key whose value is not the same in every run."""
    flat = [flatten(r.manifest.get("config", {})) for r in runs]
    keys = sorted(set().union(*flat))
    return [{"key": k, **{r.folder.name: f.get(k, "") for r, f in zip(runs, flat, strict=True)}}
            for k in keys if len({json.dumps(f.get(k), default=str) for f in flat}) > 1]


def run_labels(runs: Sequence[RunData]) -> list[str]:
    """Each run's name in the tables, legends and titles: its manifest's label (none: the
    folder's name); a label that two runs share gets the folder's name added, so every name
    is different."""
    labels = [label if isinstance(label := r.manifest.get("label"), str) and label.strip()
              else r.folder.name for r in runs]
    return [f"{label} ({r.folder.name})" if labels.count(label) > 1 else label
            for label, r in zip(labels, runs, strict=True)]


def summary_rows(runs: Sequence[RunData]) -> list[dict[str, Any]]:
    rows = []
    for r, label in zip(runs, run_labels(runs), strict=True):
        numbers = {k: v for k, v in flatten(r.summary, lists=False).items()
                   if isinstance(v, int | float | str | bool) or v is None}
        rows.append({"run": r.folder.name, "label": label, "command": r.command,
                     "status": r.manifest.get("status"), "seed": r.manifest.get("seed"),
                     **numbers})
    return rows


def _walked(run: RunData) -> np.ndarray | None:
    if run.path is None:
        return None
    path = run.path_array()
    path = path[path[:, 0] >= 0]
    return path if len(path) >= 2 and np.isfinite(path[:, 1:3]).all() else None


def deviation_rows(runs: Sequence[RunData]) -> list[dict[str, Any]]:
    """Each run's torso path against the first's (blank where either has none)."""
    reference = _walked(runs[0])
    rows = []
    for r, label in zip(runs, run_labels(runs), strict=True):
        row: dict[str, Any] = {"run": r.folder.name, "label": label}
        path = _walked(r)
        if reference is not None and path is not None:
            try:
                aligned = time_aligned(reference, path)
                row |= {f"time_aligned_{k}": v for k, v in aligned.as_dict().items()}
            except ValueError as exc:
                row["note"] = str(exc)
            row |= {f"path_distance_{k}": v for k, v in path_distance(reference, path)
                    .as_dict().items()}
        else:
            row["note"] = "no torso path to compare" if path is None else (
                "the first run has no torso path")
        rows.append(row)
    return rows


def _write_csv(path: Path, rows: Sequence[dict[str, Any]], free: Sequence[str] = ()) -> None:
    """The rows as a table, their columns in order of first appearance; `free`: columns
    named by the runs (a manifest's summary keys, run folders), not by this module."""
    fields = list(dict.fromkeys(k for row in rows for k in row)) or ["run"]
    write_csv(path, fields, [{k: row.get(k) for k in fields} for row in rows], free=free)


def compare_runs(run_dirs: Sequence[str | Path], out_dir: str | Path = "results", *,
                 echo: Callable[[str], None] = print,
                 progress: Callable[[int], None] | None = None) -> Path:
    """Read the runs, write the compare-runs folder; returns its path."""
    from hexgait.runs import open_run
    from hexgait.study.views import plots

    runs = []
    for d in run_dirs:
        runs.append(load_run(d))
        if progress is not None:
            progress(1)
    names = [r.folder.name for r in runs]
    if len(set(names)) != len(names):
        raise RunDataError("compare-runs: a run folder is named twice")
    extra = {"runs": [str(Path(d)) for d in run_dirs]}
    with open_run(out_dir, "compare-runs", runs[0].config, extra=extra) as run:
        table, diffs, deviations = (summary_rows(runs), config_differences(runs),
                                    deviation_rows(runs))
        fixed = ("run", "command", "status", "seed")
        _write_csv(run.path / "runs.csv", table,
                   free=[k for row in table for k in row if k not in fixed])
        _write_csv(run.path / "config_diff.csv", diffs, free=names)
        _write_csv(run.path / "deviations.csv", deviations)
        name = dict(zip((r.folder for r in runs), run_labels(runs), strict=True))
        paths = {name[r.folder]: p for r in runs if (p := _walked(r)) is not None}
        if paths:
            first = runs[0].config
            plots.save_figure(plots.top_view_figure(
                first.world.obstacles, paths,
                title=f"{' vs '.join(paths)} (world of {name[runs[0].folder]})",
                heading_deg=first.start.heading_deg), run.path / "trajectories")
        with_recalls = [r for r in runs if "trajectory" in r.tables]
        if with_recalls:
            fig, ax = plots._subplots(figsize=(8.6, 3))
            low = min([100.0, *(100 * float(np.min(r.trajectory["similarity"]))
                                for r in with_recalls)])
            for r in with_recalls:
                rows = r.trajectory
                plots.similarity_axes(ax, np.asarray(rows["step"]).tolist(),
                                      (100 * np.asarray(rows["similarity"])).tolist(),
                                      label=name[r.folder],
                                      low=low)
            ax.set_title(f"similarity to the nearest stored pattern, {len(with_recalls)} runs",
                         fontsize=10)
            fig.tight_layout()
            plots.save_figure(fig, run.path / "similarity")
        with_gait = [r for r in runs if r.has_gait_data()]
        if with_gait:
            fig, axes = plots._subplots(len(with_gait), 1, squeeze=False, sharex=True,
                                        figsize=(8, 2.6 * len(with_gait)))
            for r, ax in zip(with_gait, axes[:, 0], strict=True):
                plots.run_gait_diagram(r, title=name[r.folder], ax=ax)
            plots.save_figure(fig, run.path / "gait")
        run.update(summary={"runs": table, "deviations": deviations,
                            "config_differences": len(diffs)})
    for row in deviations:
        if "time_aligned_mean_m" in row:
            echo(f"{row['label']}: mean deviation from the first {_cm(row['time_aligned_mean_m'])},"
                 f" final {_cm(row['time_aligned_final_m'])}, path shape "
                 f"{_cm(row['path_distance_mean_m'])}")
        else:
            echo(f"{row['label']}: {row.get('note', '')}")
    echo(f"{len(diffs)} config key(s) differ" + (": " + ", ".join(d["key"] for d in diffs[:6])
                                                  + (" ..." if len(diffs) > 6 else "")
                                                  if diffs else ""))
    echo(f"run folder: {run.path}")
    return run.path


def _cm(value: float) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value * 100:.1f} cm"
