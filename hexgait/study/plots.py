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


def similarity_plot(records: Sequence[StepRecord], stem: Path) -> None:
    """Similarity to the nearest stored pattern at each recall step."""
    steps = [r.step for r in records]
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(steps, [100 * r.similarity for r in records], lw=1.2, label="whole pattern")
    ax.plot(steps, [100 * r.next_similarity for r in records], lw=1.0, ls="--",
            label="next angles")
    ax.set_xlabel("recall step")
    ax.set_ylabel("similarity [%]")
    ax.set_ylim(-105, 105)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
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
    ax.set_ylim(-105, 105)
    ax.set_title(f"{sim.shape[0]} random initial poses", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    _save(fig, stem)


def sweep_plots(config: ExperimentConfig, run_dir: Path, rows: list[dict],
                episodes: dict[str, dict], conditions: Sequence[tuple[str, Any]]) -> None:
    """Trajectory overlays per condition against the basic motion (Figs. 7 and 8), and the
    deviation against k and against the interval with 95 % confidence intervals.
    `conditions`: (mode, condition) pairs, the first the fault-free reference; each condition
    has `key`, `count` and `interval`."""
    reference = episodes[conditions[0][1].key]
    for mode, title in (("count", "k touch sensors reversed at every step"),
                        ("interval", f"{config.experiments.sweep.interval_count} sensors "
                                     "reversed every n steps")):
        chosen = [c for m, c in conditions if m == mode]
        fig, axes = plt.subplots(1, len(chosen), figsize=(2.6 * len(chosen), 3.2), sharey=True,
                                 squeeze=False)
        for ax, c in zip(axes[0], chosen, strict=True):
            draw_obstacles(ax, config)
            for path in episodes[c.key]["paths"]:
                p = path[path[:, 0] >= 0]
                ax.plot(p[:, 1], p[:, 2], color="tab:red", lw=0.6, alpha=0.6)
            ref = reference["paths"][0]
            ref = ref[ref[:, 0] >= 0]
            ax.plot(ref[:, 1], ref[:, 2], color="k", lw=1.2, label="basic motion")
            ax.set_title(f"k={c.count}" if mode == "count" else f"every {c.interval}",
                         fontsize=9)
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(True, alpha=0.3)
            ax.set_xlabel("x [m]")
        axes[0][0].set_ylabel("y [m]")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        _save(fig, run_dir / f"trajectories_{mode}")

        var = "k" if mode == "count" else "interval"
        sel = [r for r in rows if r["mode"] == mode]
        xs = sorted({r[var] for r in sel})
        means, halves = [], []
        for x in xs:
            d = np.array([r["mean_deviation_m"] for r in sel if r[var] == x])
            means.append(d.mean())
            halves.append(1.96 * d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else 0.0)
        fig, ax = plt.subplots(figsize=(4.5, 3.2))
        ax.errorbar(xs, means, yerr=halves, fmt="o-", capsize=3)
        ax.set_xlabel("reversed sensors k" if mode == "count" else "interval [steps]")
        ax.set_ylabel("mean deviation from basic motion [m]")
        if mode == "interval":
            ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
        ax.set_title("mean over seeds, 95 % confidence interval", fontsize=9)
        fig.tight_layout()
        _save(fig, run_dir / f"deviation_{mode}")
