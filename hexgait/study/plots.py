"""Figures of a run: the top view of the paper's Fig. 6 and the similarity per step."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only; no screen on CI machines
import matplotlib.pyplot as plt
from matplotlib.patches import Rectangle
from matplotlib.transforms import Affine2D

from hexgait.config import ExperimentConfig
from hexgait.gait.controller import StepRecord
from hexgait.gait.paths import after_start
from hexgait.gait.switching import gait_switches, turning_gaits
from hexgait.runs import atomic_write
from hexgait.study.statistics import CONFIDENCE


def _save(fig, stem: Path) -> None:
    """PNG and SVG, each written whole through a temporary file (never through a link)."""
    for suffix, options in ((".png", {"dpi": 150}), (".svg", {})):
        with atomic_write(stem.with_suffix(suffix), "wb") as handle:
            fig.savefig(handle, format=suffix[1:], **options)
    plt.close(fig)


def draw_obstacles(ax, config: ExperimentConfig) -> None:
    for obstacle in config.world.obstacles:
        (cx, cy), (sx, sy) = obstacle.center, obstacle.size
        patch = Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, facecolor="0.7", edgecolor="0.3",
                          label="obstacle")
        patch.set_transform(Affine2D().rotate_deg_around(cx, cy, obstacle.yaw_deg)
                            + ax.transData)
        ax.add_patch(patch)


def top_view(config: ExperimentConfig, paths: dict[str, np.ndarray], stem: Path, *,
             title: str = "", colors: dict[str, str] | None = None,
             marks: dict[str, Sequence[tuple[float, float]]] | None = None,
             heading_deg: float | None = None) -> None:
    """The one top view (the paper's Fig. 6): the obstacles, each (t, x, y, ...) path with a
    dot at its start, optional labelled marks (crosses) and an arrow for the start heading."""
    colors = colors or {}
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_obstacles(ax, config)
    palette = iter(["k", "tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple"])
    first = None
    for label, path in paths.items():
        color = colors.get(label) or next(palette)
        ax.plot(path[:, 1], path[:, 2], color=color, lw=1.5, label=label)
        ax.plot(path[0, 1], path[0, 2], "o", color=color, ms=5)
        first = path if first is None else first
    for label, points in (marks or {}).items():
        if len(points):
            xs, ys = zip(*points, strict=True)
            ax.plot(xs, ys, "x", color="tab:red", ms=10, mew=2, label=label)
    if heading_deg is not None and first is not None and len(first):
        heading = math.radians(heading_deg)
        x0, y0 = first[0, 1], first[0, 2]
        ax.annotate("", xy=(x0 + 0.15 * math.cos(heading), y0 + 0.15 * math.sin(heading)),
                    xytext=(x0, y0), arrowprops={"arrowstyle": "->", "color": "g"})
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(unique.values(), unique.keys(), loc="best", fontsize=8)
    fig.tight_layout()
    _save(fig, stem)


def trajectory_plot(config: ExperimentConfig, path: np.ndarray, records: Sequence[StepRecord],
                    stem: Path, title: str = "") -> None:
    """Top view of one run: torso path, obstacles, a cross where the turning gait was
    selected."""
    switches = gait_switches([r.gait for r in records], turning_gaits(config))
    top_view(config, {"torso path": after_start(path)}, stem, title=title,
             marks={"turning selected": [(records[k].x, records[k].y) for k in switches.steps]},
             heading_deg=config.start.heading_deg)


def similarity_plot(records: Sequence[StepRecord], stem: Path,
                    turning: frozenset[str] | None = None) -> None:
    """Similarity to the nearest stored pattern at each recall step, on an axis that shows
    its range; a line where the turning gait was selected."""
    steps = [r.step for r in records]
    whole = [100 * r.similarity for r in records]
    nxt = [100 * r.next_similarity for r in records]
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(steps, whole, lw=1.2, label="whole pattern")
    ax.plot(steps, nxt, lw=1.0, ls="--", label="next angles")
    if turning is not None:
        for k in gait_switches([r.gait for r in records], turning).steps:
            ax.axvline(k, color="tab:red", lw=1, ls=":", label="turning selected")
    ax.set_xlabel("recall step")
    ax.set_ylabel("similarity [%]")
    # a baseline controller recalls nothing: its similarity is NaN (docs/controllers.md)
    low = min([v for v in (*whole, *nxt) if np.isfinite(v)] + [100.0]) if records else 0.0
    ax.set_ylim(max(-105.0, low - 0.1 * (105 - low) - 1), 102)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.grid(True, alpha=0.3)
    ax.legend(unique.values(), unique.keys(), fontsize=8)
    fig.tight_layout()
    _save(fig, stem)


def recall_plot(result, stem: Path, within_steps: int) -> None:
    """Like the paper's Fig. 5: one thin line per pose, the median and the 10-90 % band."""
    sim = 100 * result.similarity
    steps = np.arange(sim.shape[1])
    fig, ax = plt.subplots(figsize=(7, 4))
    for row in sim:
        ax.plot(steps, row, color="0.6", lw=0.4, alpha=0.5)
    lo, med, hi = np.percentile(sim, [10, 50, 90], axis=0)
    ax.fill_between(steps, lo, hi, color="tab:blue", alpha=0.25, label="10-90 % of poses")
    ax.plot(steps, med, color="tab:blue", lw=2, label="median")
    ax.axvline(within_steps, color="tab:red", ls="--", lw=1, label=f"step {within_steps}")
    ax.set_xlabel("recall step")
    ax.set_ylabel("similarity to the nearest stored pattern [%]")
    # a baseline controller recalls nothing: its similarity is all NaN
    low = float(np.nanmin(sim)) if np.isfinite(sim).any() else 0.0
    ax.set_ylim(max(-105.0, low - 5), 102)
    ax.set_title(f"{sim.shape[0]} random initial poses", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    _save(fig, stem)


MODE_TEXT = {"count": ("k", "faulty touch sensors k"),
             "interval": ("interval", "fault interval n [recalls]")}


def sweep_plots(config: ExperimentConfig, run_dir: Path, rows: Sequence[dict[str, Any]],
                conditions: Sequence[dict[str, Any]], claims: Sequence[dict[str, Any]],
                episodes: dict[str, dict[str, Any]], modes: Sequence[tuple[str, Any]],
                reference: Any) -> None:
    """For each fault model and mode: the trajectory overlays (Figs. 7 and 8), each seed's
    faulted path over its own fault-free run (the path its deviation is measured against),
    and the deviation trend with Student-t intervals, Spearman's rho, p and the threshold.
    `rows`: the episodes; `conditions`: their per-condition statistics; `episodes`: the
    paths by condition key; `modes`: (mode, condition) pairs, each condition with `model`,
    `count`, `interval` and `runs_as()`; `reference`: the fault-free condition."""
    s = config.experiments.sweep
    base = episodes[reference.key]["paths"]
    for model in s.fault_models:
        for mode in ("count", "interval"):
            chosen = [c for m, c in modes if m == mode and c.model == model]
            if not chosen:
                continue
            _overlay(config, run_dir / f"trajectories_{model}_{mode}", chosen, episodes, base,
                     f"{model} faults: " + (f"k sensors, n = {s.count_interval}"
                                            if mode == "count" else
                                            f"{s.interval_count} sensors, every n recalls"),
                     mode)
            cond = [r for r in conditions if r["fault_model"] == model and r["mode"] == mode]
            found = [c for c in claims if c.get("fault_model") == model
                     and c["name"].startswith("E3" if mode == "count" else "E4")]
            _trend(run_dir / f"deviation_{model}_{mode}", cond, found[0] if found else None,
                   mode, model)
    for mode in ("count", "interval"):
        _trend_by_model(run_dir / f"deviation_{mode}_models", conditions, claims, mode)


def _overlay(config: ExperimentConfig, stem: Path, chosen: Sequence[Any],
             episodes: dict[str, dict[str, Any]], base: Sequence[np.ndarray], title: str,
             mode: str) -> None:
    fig, axes = plt.subplots(1, len(chosen), figsize=(2.6 * len(chosen), 3.4), sharey=True,
                             squeeze=False)
    for ax, c in zip(axes[0], chosen, strict=True):
        draw_obstacles(ax, config)
        for path in base:
            ref = after_start(path)
            ax.plot(ref[:, 1], ref[:, 2], color="k", lw=0.5, alpha=0.5,
                    label="each seed's fault-free run")
        for path in episodes[c.runs_as().key]["paths"]:
            p = after_start(path)
            ax.plot(p[:, 1], p[:, 2], color="tab:red", lw=0.6, alpha=0.6,
                    label=f"with faults ({len(base)} seeds)")
        ax.set_title(f"k = {c.count}" if mode == "count" else f"n = {c.interval}", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [m]")
    axes[0][0].set_ylabel("y [m]")
    handles, labels = axes[0][0].get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    fig.legend(unique.values(), unique.keys(), loc="lower center", ncol=3, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    _save(fig, stem)


def _claim_text(claim: dict[str, Any] | None) -> str:
    if claim is None:
        return ""
    return (f"rho = {claim['value']:+.2f} (p = {claim['p']:.2g}) over {claim['n']} episodes; "
            f"threshold {claim['threshold']:+.2f}: {'PASS' if claim['pass'] else 'FAIL'}\n"
            f"rho over condition means {claim['rho_condition_means']:+.2f} "
            f"(p = {claim['p_condition_means']:.2g})")


def _trend(stem: Path, cond: Sequence[dict[str, Any]], claim: dict[str, Any] | None, mode: str,
           model: str) -> None:
    var, label = MODE_TEXT[mode]
    cond = sorted(cond, key=lambda r: r[var])
    xs = np.arange(len(cond))  # the values themselves as tick labels, evenly spaced
    means = np.array([r["mean_deviation_m"] for r in cond], dtype=float)
    low = means - np.array([r["ci_low_m"] for r in cond], dtype=float)
    high = np.array([r["ci_high_m"] for r in cond], dtype=float) - means
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    ax.errorbar(xs, means, yerr=np.nan_to_num(np.vstack([low, high])), fmt="o-", capsize=3,
                label=f"mean over seeds, {100 * CONFIDENCE:g} % t interval")
    ax.set_xticks(xs, [str(r[var]) for r in cond])
    ax.set_xlabel(label)
    ax.set_ylabel("mean deviation from the fault-free run [m]")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{'E3' if mode == 'count' else 'E4'}, {model} faults", fontsize=10)
    ax.text(0.02, 0.98, _claim_text(claim), transform=ax.transAxes, va="top", fontsize=7,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.8"})
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    _save(fig, stem)


def _trend_by_model(stem: Path, conditions: Sequence[dict[str, Any]],
                    claims: Sequence[dict[str, Any]], mode: str) -> None:
    var, label = MODE_TEXT[mode]
    models = list(dict.fromkeys(r["fault_model"] for r in conditions))
    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    for j, model in enumerate(models):
        cond = sorted((r for r in conditions if r["fault_model"] == model and r["mode"] == mode),
                      key=lambda r: r[var])
        if not cond:
            continue
        xs = np.arange(len(cond)) + 0.06 * (j - (len(models) - 1) / 2)
        means = np.array([r["mean_deviation_m"] for r in cond], dtype=float)
        err = np.nan_to_num(np.vstack([means - np.array([r["ci_low_m"] for r in cond]),
                                       np.array([r["ci_high_m"] for r in cond]) - means]))
        found = [c for c in claims if c.get("fault_model") == model
                 and c["name"].startswith("E3" if mode == "count" else "E4")]
        rho = f", rho {found[0]['value']:+.2f}" if found else ""
        ax.errorbar(xs, means, yerr=err, fmt="o-", capsize=2, ms=3, label=f"{model}{rho}")
        ax.set_xticks(np.arange(len(cond)), [str(r[var]) for r in cond])
    ax.set_xlabel(label)
    ax.set_ylabel("mean deviation from the fault-free run [m]")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{'E3' if mode == 'count' else 'E4'} by fault model "
                 f"({100 * CONFIDENCE:g} % t intervals)",
                 fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, stem)
