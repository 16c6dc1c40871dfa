"""Figures of a run: the top view of the paper's Fig. 6 and the similarity per step."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")  # files only; no screen on CI machines
import itertools

import matplotlib.pyplot as plt
from matplotlib.patches import Rectangle
from matplotlib.transforms import Affine2D

from hexgait.config import ExperimentConfig

if TYPE_CHECKING:
    from hexgait.study.episode import EpisodeResult


def _save(fig, stem: Path) -> None:
    fig.savefig(stem.with_suffix(".png"), dpi=150)
    fig.savefig(stem.with_suffix(".svg"))
    plt.close(fig)


def draw_obstacles(ax, config: ExperimentConfig) -> None:
    for obstacle in config.world.obstacles:
        (cx, cy), (sx, sy) = obstacle.center, obstacle.size
        patch = Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, facecolor="0.7", edgecolor="0.3",
                          label="obstacle")
        patch.set_transform(Affine2D().rotate_deg_around(cx, cy, obstacle.yaw_deg)
                            + ax.transData)
        ax.add_patch(patch)


def trajectory_plot(config: ExperimentConfig, result: EpisodeResult, stem: Path) -> None:
    """Top view: torso path, obstacles, a cross where the turning gait was selected."""
    from hexgait.study.episode import obstacle_gaits

    turning = obstacle_gaits(config)
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_obstacles(ax, config)
    path = result.path[result.path[:, 0] >= 0]
    ax.plot(path[:, 1], path[:, 2], color="k", lw=1.5, label="torso path")
    ax.plot(path[0, 1], path[0, 2], "o", color="tab:green", label="start")
    recs = result.records
    switch_xy = [(b.x, b.y) for a, b in itertools.pairwise(recs)
                 if b.gait in turning and a.gait not in turning]
    if switch_xy:
        xs, ys = zip(*switch_xy, strict=True)
        ax.plot(xs, ys, "x", color="tab:red", ms=10, mew=2, label="turning selected")
    heading = math.radians(config.start.heading_deg)
    ax.annotate("", xy=(path[0, 1] + 0.15 * math.cos(heading),
                        path[0, 2] + 0.15 * math.sin(heading)),
                xytext=(path[0, 1], path[0, 2]), arrowprops={"arrowstyle": "->", "color": "g"})
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    s = result.summary
    ax.set_title(f"walked {s.distance_walked_m:.2f} m, collision: {'yes' if s.collided else 'no'}"
                 f", fall: {'yes' if s.fell else 'no'}", fontsize=10)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(unique.values(), unique.keys(), loc="best", fontsize=8)
    fig.tight_layout()
    _save(fig, stem)


def similarity_plot(result: EpisodeResult, stem: Path) -> None:
    """Similarity to the nearest stored pattern at each recall step."""
    steps = [r.step for r in result.records]
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(steps, [100 * r.similarity for r in result.records], lw=1.2, label="whole pattern")
    ax.plot(steps, [100 * r.next_similarity for r in result.records], lw=1.0, ls="--",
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
    import numpy as np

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
                episodes: dict[str, dict]) -> None:
    """Trajectory overlays per condition against the basic motion (Figs. 7 and 8), and the
    deviation against k and against the interval with 95 % confidence intervals."""
    import numpy as np

    from hexgait.study.experiments import sweep_conditions

    conditions = sweep_conditions(config)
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
