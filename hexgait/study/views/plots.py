"""Figures of a run: the top view of the paper's Fig. 6 and the similarity per step."""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.transforms import Affine2D

from hexgait.config import ObstacleConfig
from hexgait.gait.controller import StepRecord
from hexgait.gait.paths import after_start
from hexgait.gait.switching import gait_switches
from hexgait.names import LEGS
from hexgait.runs import atomic_write
from hexgait.study.views.trajectory_marks import time_marks, turning_spots


def _subplots(*args: Any, figsize: tuple[float, float], **kwargs: Any) -> tuple[Figure, Any]:
    """A Figure of its own, not pyplot's: no GUI backend, no global state, so the same
    figures are saved by the CLI and shown by a notebook (`Figure` displays inline)."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*args, **kwargs)


def save_figure(fig: Figure, stem: Path) -> None:
    """PNG and SVG, each written whole through a temporary file (never through a link). The
    suffix is appended, so a stem with a dot in its name (`steps_up_0.5x`) keeps it."""
    for suffix, options in ((".png", {"dpi": 150}), (".svg", {})):
        with atomic_write(stem.with_name(stem.name + suffix), "wb") as handle:
            fig.savefig(handle, format=suffix[1:], **options)


_save = save_figure


def draw_obstacles(ax, obstacles: Sequence[ObstacleConfig]) -> None:
    """The obstacle boxes (the config's `world.obstacles`) from above."""
    for obstacle in obstacles:
        (cx, cy), (sx, sy) = obstacle.center, obstacle.size
        patch = Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, facecolor="0.7", edgecolor="0.3",
                          label="obstacle")
        patch.set_transform(Affine2D().rotate_deg_around(cx, cy, obstacle.yaw_deg)
                            + ax.transData)
        ax.add_patch(patch)


def top_view_figure(obstacles: Sequence[ObstacleConfig], paths: dict[str, np.ndarray], *,
                    title: str = "", colors: dict[str, str] | None = None,
                    marks: dict[str, Sequence[tuple[float, float]]] | None = None,
                    heading_deg: float | None = None) -> Figure:
    """The one top view (the paper's Fig. 6): the obstacles, each (t, x, y, ...) path with a
    dot at its start, optional labelled marks (crosses) and an arrow for the start heading."""
    colors = colors or {}
    fig, ax = _subplots(figsize=(8, 6))
    draw_obstacles(ax, obstacles)
    palette = iter(["k", "tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple",
                    "tab:brown", "tab:pink", "tab:olive", "tab:cyan"] * 10)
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
    _start_arrow(ax, first, heading_deg)
    _finish_top_view(fig, ax, title)
    return fig


def _start_arrow(ax, path: np.ndarray | None, heading_deg: float | None) -> None:
    if heading_deg is not None and path is not None and len(path):
        heading = math.radians(heading_deg)
        x0, y0 = path[0, 1], path[0, 2]
        ax.annotate("", xy=(x0 + 0.15 * math.cos(heading), y0 + 0.15 * math.sin(heading)),
                    xytext=(x0, y0), arrowprops={"arrowstyle": "->", "color": "g"})


def _finish_top_view(fig: Figure, ax, title: str) -> None:
    from hexgait.study.views.figure_text import legend_beside

    ax.set_aspect("equal", adjustable="datalim")  # a straight walk keeps a square map
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    legend_beside(ax, fontsize=8)  # beside the map: it never covers the path
    fig.tight_layout()


def top_view(obstacles: Sequence[ObstacleConfig], paths: dict[str, np.ndarray], stem: Path,
             **options: Any) -> None:
    """`top_view_figure`, saved as stem.png and stem.svg."""
    save_figure(top_view_figure(obstacles, paths, **options), stem)


#: Colours of the gait families in the gait-coloured figures.
FORWARD_COLOR, TURNING_COLOR, NO_GAIT_COLOR = "tab:blue", "tab:orange", "0.6"


def gait_at(times: np.ndarray, recall_t: Sequence[float], gaits: Sequence[str]) -> list[str]:
    """The gait in force at each of `times`: that of the latest recall at or before it (""
    before the first recall)."""
    k = np.searchsorted(np.asarray(recall_t, dtype=float), np.asarray(times, dtype=float),
                        side="right") - 1
    return ["" if i < 0 else gaits[i] for i in k]


def gait_trajectory_figure(obstacles: Sequence[ObstacleConfig], path: np.ndarray,
                           recall_t: Sequence[float], gaits: Sequence[str],
                           turning: frozenset[str], *, heading_deg: float | None = None,
                           title: str = "", marks: Sequence[tuple[float, float]] = (),
                           time_mark_s: float = 5.0) -> Figure:
    """Top view of one run, the torso path (rows t, x, y, ...) coloured by the recalled gait
    in force (forward / turning of the controller's `turning` gaits; grey before the first
    recall or where unknown), a dot with its time every `time_mark_s` seconds, a cross at
    each switch to turning (`marks`) and an arrow for the start heading."""
    fig, ax = _subplots(figsize=(8, 6))
    draw_obstacles(ax, obstacles)
    path = np.asarray(path, dtype=float)
    if len(path):
        family = np.array([0 if not g else 2 if g in turning else 1
                           for g in gait_at(path[:, 0], recall_t, gaits)])
        colors = {0: NO_GAIT_COLOR, 1: FORWARD_COLOR, 2: TURNING_COLOR}
        labels = {0: "no recall yet / unknown", 1: "forward gait", 2: "turning gait"}
        # runs of one family, each drawn from its first sample to the next run's first
        cuts = [0, *np.flatnonzero(np.diff(family)) + 1, len(path)]
        for a, b in pairwise(cuts):
            seg = path[a:min(b + 1, len(path))]
            ax.plot(seg[:, 1], seg[:, 2], color=colors[family[a]], lw=2.0,
                    label=labels[family[a]])
        ax.plot(path[0, 1], path[0, 2], "o", color="k", ms=5, label="start")
        time_marks(ax, path, time_mark_s)
        turning_spots(ax, path, recall_t, gaits, turning, TURNING_COLOR)
    if len(marks):
        xs, ys = zip(*marks, strict=True)
        # small and on top: the turning colour around it shows (`turning_spots`)
        ax.plot(xs, ys, "x", color="darkred", ms=5, mew=1.2, label="turning selected",
                zorder=6)
    _start_arrow(ax, path if len(path) else None, heading_deg)
    _finish_top_view(fig, ax, title)
    return fig


def trajectory_figure(obstacles: Sequence[ObstacleConfig], path: np.ndarray,
                      records: Sequence[StepRecord], turning: frozenset[str], *,
                      heading_deg: float | None = None, title: str = "") -> Figure:
    """Top view of one run: torso path coloured by the recalled gait, time marks, obstacles,
    a cross where the turning gait was selected."""
    switches = gait_switches([r.gait for r in records], turning)
    return gait_trajectory_figure(obstacles, after_start(path), [r.t for r in records],
                                  [r.gait for r in records], turning, heading_deg=heading_deg,
                                  title=title,
                                  marks=[(records[k].x, records[k].y) for k in switches.steps])


def trajectory_plot(obstacles: Sequence[ObstacleConfig], path: np.ndarray,
                    records: Sequence[StepRecord], turning: frozenset[str], stem: Path, *,
                    heading_deg: float | None = None, title: str = "") -> None:
    save_figure(trajectory_figure(obstacles, path, records, turning, heading_deg=heading_deg,
                                  title=title), stem)


def gait_diagram_figure(t: np.ndarray, contact: np.ndarray, *,
                        recall_t: Sequence[float] = (), gaits: Sequence[str] = (),
                        turning: frozenset[str] = frozenset(), t_end: float | None = None,
                        title: str = "", ax=None) -> Figure:
    """The gait diagram: for each leg (names.LEGS, L1 on top) a bar wherever its foot is in
    stance (touch switch closed), from each sample `t` to the next (the last to `t_end`);
    `contact` (n, 6). With the recalls' times and gaits, a strip above shows the gait in
    force (forward / turning) and a red line marks each switch to turning."""
    t = np.asarray(t, dtype=float)
    contact = np.asarray(contact, dtype=bool).reshape(len(t), len(LEGS))
    if ax is None:
        fig, ax = _subplots(figsize=(8, 2.8))
    else:
        fig = ax.figure
    if len(t):
        end = float(t_end) if t_end is not None else (
            float(t[-1] + np.median(np.diff(t))) if len(t) > 1 else float(t[-1]) + 1.0)
        widths = np.diff(np.append(t, end))
        for row in range(len(LEGS)):
            y = len(LEGS) - 1 - row
            on = np.flatnonzero(contact[:, row])
            # merge runs of stance into single bars (fewer artists, crisp SVG)
            if on.size:
                breaks = np.flatnonzero(np.diff(on) > 1)
                starts = on[np.r_[0, breaks + 1]]
                stops = on[np.r_[breaks, on.size - 1]]
                ax.broken_barh([(t[a], t[b] + widths[b] - t[a]) for a, b in
                                zip(starts, stops, strict=True)], (y - 0.4, 0.8),
                               facecolors="0.15", label="stance")
        ax.set_xlim(float(t[0]), end)
    if len(recall_t):
        ends = [*list(recall_t[1:]), t_end if t_end is not None else
                (recall_t[-1] + (recall_t[-1] - recall_t[-2] if len(recall_t) > 1 else 1.0))]
        for a, b, g in zip(recall_t, ends, gaits, strict=True):
            ax.broken_barh([(a, b - a)], (len(LEGS) - 0.4, 0.5),
                           facecolors=TURNING_COLOR if g in turning else FORWARD_COLOR,
                           label="turning gait" if g in turning else "forward gait")
        for k in gait_switches(list(gaits), turning).steps:
            ax.axvline(recall_t[k], color="tab:red", lw=1.2, ls="--", label="turning selected")
    ax.set_yticks(range(len(LEGS)), list(reversed(LEGS)))
    ax.set_ylim(-0.6, len(LEGS) + 0.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("leg (bar: stance)")
    if title:
        ax.set_title(title, fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    if unique:
        ax.legend(unique.values(), unique.keys(), fontsize=7, loc="upper right",
                  bbox_to_anchor=(1.0, 1.32), ncol=4, frameon=False)
    fig.tight_layout()
    return fig


def similarity_figure(records: Sequence[StepRecord],
                      turning: frozenset[str] | None = None, title: str = "") -> Figure:
    """Similarity to the nearest stored pattern at each recall step, on an axis that shows
    its range; a line where the turning gait was selected (`title`: default what it is)."""
    steps = [r.step for r in records]
    whole = [100 * r.similarity for r in records]
    nxt = [100 * r.next_similarity for r in records]
    fig, ax = _subplots(figsize=(8.6, 3))
    similarity_axes(ax, steps, whole, nxt,
                    gait_switches([r.gait for r in records], turning).steps
                    if turning is not None else ())
    ax.set_title(title or f"similarity to the nearest stored pattern, {len(records)} recalls",
                 fontsize=10)
    fig.tight_layout()
    return fig


def similarity_axes(ax, steps: Sequence[int], whole: Sequence[float], nxt: Sequence[float] = (),
                    switch_steps: Sequence[int] = (), label: str = "whole pattern",
                    color: str | None = None, low: float | None = None) -> None:
    """Similarity curves [%] on `ax`; shared by one run's figure and compare-runs (`low`:
    the lowest value of every curve on the axes, for the range)."""
    ax.plot(steps, whole, lw=1.2, label=label, color=color)
    if len(nxt):
        ax.plot(steps, nxt, lw=1.0, ls="--", label="next angles", color=color)
    for k in switch_steps:
        ax.axvline(k, color="tab:red", lw=1, ls=":", label="turning selected")
    ax.set_xlabel("recall step")
    ax.set_ylabel("similarity (%)")
    if low is None:
        # a baseline controller recalls nothing: its similarity is NaN (docs/controllers.md)
        finite = [v for v in (*whole, *nxt) if np.isfinite(v)]
        low = min([*finite, 100.0]) if len(whole) else 0.0
    ax.set_ylim(max(-105.0, low - 0.1 * (105 - low) - 1), 102)
    from hexgait.study.views.figure_text import legend_beside

    ax.grid(True, alpha=0.3)
    legend_beside(ax, fontsize=8)  # the curves sit near 100 %, where a legend inside would


def similarity_plot(records: Sequence[StepRecord], stem: Path,
                    turning: frozenset[str] | None = None) -> None:
    save_figure(similarity_figure(records, turning), stem)


def recall_plot(similarity: np.ndarray, stem: Path, within_steps: int) -> None:
    """Like the paper's Fig. 5 from (poses, steps) similarities: one thin line per pose, the
    median and the 10-90 % band."""
    sim = 100 * np.asarray(similarity, dtype=float)
    steps = np.arange(sim.shape[1])
    fig, ax = _subplots(figsize=(8.6, 4))
    for row in sim:
        ax.plot(steps, row, color="0.6", lw=0.4, alpha=0.5)
    lo, med, hi = np.percentile(sim, [10, 50, 90], axis=0)
    ax.fill_between(steps, lo, hi, color="tab:blue", alpha=0.25, label="10-90 % of poses")
    ax.plot(steps, med, color="tab:blue", lw=2, label="median")
    ax.axvline(within_steps, color="tab:red", ls="--", lw=1, label=f"step {within_steps}")
    ax.set_xlabel("recall step")
    ax.set_ylabel("similarity to the nearest stored pattern (%)")
    # a baseline controller recalls nothing: its similarity is all NaN
    low = float(np.nanmin(sim)) if np.isfinite(sim).any() else 0.0
    ax.set_ylim(max(-105.0, low - 5), 102)
    ax.set_title(f"{sim.shape[0]} random initial poses", fontsize=10)
    ax.grid(True, alpha=0.3)
    from hexgait.study.views.figure_text import legend_beside

    legend_beside(ax, fontsize=8)
    fig.tight_layout()
    _save(fig, stem)


def contact_of(records: Sequence[StepRecord]) -> np.ndarray:
    """(n, 6) each foot's touch switch at each recall, before sensor faults (as joints.csv's
    `<leg>_contact`)."""
    return np.array([[a != b for a, b in zip(r.touch, r.touch_reversed, strict=True)]
                     for r in records], dtype=bool).reshape(-1, len(LEGS))


def write_run_figures(folder: Path, records: Sequence[StepRecord],
                      path: np.ndarray | None = None, motion: dict[str, np.ndarray] | None = None,
                      *, turning: frozenset[str], phase_s: float,
                      obstacles: Sequence[ObstacleConfig] = (), heading_deg: float | None = None,
                      title: str = "") -> list[str]:
    """The figures of every run folder with a robot: trajectory (the top view coloured by
    gait, where the torso's position is known), gait (the gait diagram: from the touch
    switches at the path samples of `motion` when there, else at each recall) and similarity
    (when there are recalls). Returns the stems written. The run's parts: the controller's
    `turning` gaits, simulation.phase_s, and for the top view world.obstacles and
    start.heading_deg."""
    written = []
    phase = phase_s
    recall_t = [r.t for r in records]
    gaits = [r.gait for r in records]
    if path is not None and len(after_start(path)) > 1:
        save_figure(trajectory_figure(obstacles, path, records, turning,
                                      heading_deg=heading_deg, title=title),
                    folder / "trajectory")
        written.append("trajectory")
    end = recall_t[-1] + phase if recall_t else None
    if motion is not None and len(motion["t"]):
        keep = motion["t"] >= 0 if records else np.ones(len(motion["t"]), dtype=bool)
        t, contact = motion["t"][keep], motion["contact"][keep]
        end = float(t[-1]) if len(t) else end
    else:
        t, contact = np.array(recall_t), contact_of(records)
    if len(t):
        save_figure(gait_diagram_figure(t, contact, recall_t=recall_t, gaits=gaits,
                                        turning=turning, t_end=end, title=title),
                    folder / "gait")
        written.append("gait")
    if records:
        save_figure(similarity_figure(records, turning, title), folder / "similarity")
        written.append("similarity")
    return written


# ---------------------------------------------------------------------------------------------
# A run folder's figures (`hexgait.load_run`)


def run_trajectory_figure(run, title: str = "") -> Figure:
    """The top view of a loaded run (`hexgait.load_run`) coloured by the recalled gait (as
    trajectory.png)."""
    from hexgait.gait.switching import gait_switches

    path = run.path_array()
    turning = run.turning
    t, gaits = run.recall_gaits()
    marks = []
    if run.trajectory is not None:
        x, y = np.asarray(run.trajectory["x_m"]), np.asarray(run.trajectory["y_m"])
        marks = [(float(x[k]), float(y[k])) for k in gait_switches(gaits, turning).steps]
    return gait_trajectory_figure(run.config.world.obstacles, path[path[:, 0] >= 0], t, gaits,
                                  turning, heading_deg=run.config.start.heading_deg,
                                  title=title or run.folder.name, marks=marks)


def run_gait_diagram(run, title: str = "", ax=None) -> Figure:
    """The gait diagram of a loaded run (as gait.png); on `ax` when given."""
    recall_t, gaits = run.recall_gaits()
    t, contact, end = run.contact_series()
    return gait_diagram_figure(t, contact, recall_t=recall_t, gaits=gaits,
                               turning=run.turning, t_end=end,
                               title=title or run.folder.name, ax=ax)
