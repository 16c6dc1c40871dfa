"""The figures of `sweep-sensor-errors` (E3, E4): each fault model's trajectory overlays (the
paper's Figs. 7 and 8) and the deviation trends with their intervals, n and the claim."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ObstacleConfig, SweepExperimentConfig
from hexgait.gait.paths import after_start
from hexgait.study.measures.statistics import CONFIDENCE
from hexgait.study.views.plots import _subplots, draw_obstacles
from hexgait.study.views.plots import save_figure as _save

MODE_TEXT = {"count": ("k", "faulty touch sensors k (count)"),
             "interval": ("interval", "fault interval n (recalls)")}


def sweep_plots(s: SweepExperimentConfig, obstacles: Sequence[ObstacleConfig], run_dir: Path,
                rows: Sequence[dict[str, Any]], conditions: Sequence[dict[str, Any]],
                claims: Sequence[dict[str, Any]], episodes: dict[str, dict[str, Any]],
                modes: Sequence[tuple[str, Any]], reference: Any) -> None:
    """For each fault model and mode: the trajectory overlays (Figs. 7 and 8), each seed's
    faulted path over its own fault-free run (the path its deviation is measured against),
    and the deviation trend with Student-t intervals, Spearman's rho, p and the threshold.
    `rows`: the episodes; `conditions`: their per-condition statistics; `episodes`: the
    paths by condition key; `modes`: (mode, condition) pairs, each condition with `model`,
    `count`, `interval` and `runs_as()`; `reference`: the fault-free condition. `s`: the
    config's experiments.sweep; `obstacles`: its world.obstacles."""
    base = episodes[reference.key]["paths"]
    for model in s.fault_models:
        for mode in ("count", "interval"):
            chosen = [c for m, c in modes if m == mode and c.model == model]
            if not chosen:
                continue
            _overlay(obstacles, run_dir / f"trajectories_{model}_{mode}", chosen, episodes, base,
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


def _overlay(obstacles: Sequence[ObstacleConfig], stem: Path, chosen: Sequence[Any],
             episodes: dict[str, dict[str, Any]], base: Sequence[np.ndarray], title: str,
             mode: str) -> None:
    fig, axes = _subplots(1, len(chosen), figsize=(2.6 * len(chosen), 3.4), sharey=True,
                          squeeze=False)
    for ax, c in zip(axes[0], chosen, strict=True):
        draw_obstacles(ax, obstacles)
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
        ax.set_xlabel("x (m)")
    axes[0][0].set_ylabel("y (m)")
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
    low = means - np.array([r["mean_deviation_ci_low_m"] for r in cond], dtype=float)
    high = np.array([r["mean_deviation_ci_high_m"] for r in cond], dtype=float) - means
    fig, ax = _subplots(figsize=(7.4, 3.9))
    ax.errorbar(xs, means, yerr=np.nan_to_num(np.vstack([low, high])), fmt="o-", capsize=3,
                label=f"mean over seeds, {100 * CONFIDENCE:g} % t interval")
    ax.set_xticks(xs, [str(r[var]) for r in cond])
    ax.set_xlabel(label)
    ax.set_ylabel("mean deviation from the fault-free run (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{'E3' if mode == 'count' else 'E4'}, {model} faults", fontsize=10)
    ax.text(0.02, 0.98, _claim_text(claim), transform=ax.transAxes, va="top", fontsize=7,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.8"})
    from hexgait.study.views.figure_text import caption, interval_caption, legend_beside

    legend_beside(ax)
    caption(fig, interval_caption([int(r["n"]) for r in cond if r.get("n") is not None],
                                  "seeds", "t interval of the mean"))
    fig.tight_layout()
    _save(fig, stem)


def _trend_by_model(stem: Path, conditions: Sequence[dict[str, Any]],
                    claims: Sequence[dict[str, Any]], mode: str) -> None:
    var, label = MODE_TEXT[mode]
    models = list(dict.fromkeys(r["fault_model"] for r in conditions))
    fig, ax = _subplots(figsize=(7.6, 4.1))
    for j, model in enumerate(models):
        cond = sorted((r for r in conditions if r["fault_model"] == model and r["mode"] == mode),
                      key=lambda r: r[var])
        if not cond:
            continue
        xs = np.arange(len(cond)) + 0.06 * (j - (len(models) - 1) / 2)
        means = np.array([r["mean_deviation_m"] for r in cond], dtype=float)
        low = np.array([r["mean_deviation_ci_low_m"] for r in cond], dtype=float)
        high = np.array([r["mean_deviation_ci_high_m"] for r in cond], dtype=float)
        err = np.nan_to_num(np.vstack([means - low, high - means]))
        found = [c for c in claims if c.get("fault_model") == model
                 and c["name"].startswith("E3" if mode == "count" else "E4")]
        rho = f", rho {found[0]['value']:+.2f}" if found else ""
        ax.errorbar(xs, means, yerr=err, fmt="o-", capsize=2, ms=3, label=f"{model}{rho}")
        ax.set_xticks(np.arange(len(cond)), [str(r[var]) for r in cond])
    ax.set_xlabel(label)
    ax.set_ylabel("mean deviation from the fault-free run (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{'E3' if mode == 'count' else 'E4'} by fault model "
                 f"({100 * CONFIDENCE:g} % t intervals)",
                 fontsize=10)
    from hexgait.study.views.figure_text import caption, interval_caption, legend_beside

    legend_beside(ax, title="fault model", title_fontsize=7)
    caption(fig, interval_caption([int(r["n"]) for r in conditions if r["mode"] == mode
                                   and r.get("n") is not None], "seeds",
                                  "t interval of the mean"))
    fig.tight_layout()
    _save(fig, stem)
