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

from hexgait.config import ObstacleConfig, SweepExperimentConfig
from hexgait.gait.controller import StepRecord
from hexgait.gait.paths import after_start
from hexgait.gait.switching import gait_switches
from hexgait.names import LEGS
from hexgait.runs import atomic_write
from hexgait.study.measures.statistics import CONFIDENCE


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
    fig, ax = _subplots(figsize=(6, 6))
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
    fig, ax = _subplots(figsize=(6, 6))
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
        t0 = max(0.0, float(path[0, 0]))
        for tm in np.arange(t0 + time_mark_s, path[-1, 0] + 1e-9, time_mark_s):
            i = int(np.searchsorted(path[:, 0], tm))
            if i < len(path):
                ax.plot(path[i, 1], path[i, 2], ".", color="k", ms=6)
                ax.annotate(f"{tm:g} s", (path[i, 1], path[i, 2]), fontsize=7,
                            xytext=(4, 4), textcoords="offset points")
    if len(marks):
        xs, ys = zip(*marks, strict=True)
        ax.plot(xs, ys, "x", color="tab:red", ms=10, mew=2, label="turning selected")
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
    ax.set_xlabel("t [s]")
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
                      turning: frozenset[str] | None = None) -> Figure:
    """Similarity to the nearest stored pattern at each recall step, on an axis that shows
    its range; a line where the turning gait was selected."""
    steps = [r.step for r in records]
    whole = [100 * r.similarity for r in records]
    nxt = [100 * r.next_similarity for r in records]
    fig, ax = _subplots(figsize=(7, 3))
    similarity_axes(ax, steps, whole, nxt,
                    gait_switches([r.gait for r in records], turning).steps
                    if turning is not None else ())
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
    ax.set_ylabel("similarity [%]")
    if low is None:
        # a baseline controller recalls nothing: its similarity is NaN (docs/controllers.md)
        finite = [v for v in (*whole, *nxt) if np.isfinite(v)]
        low = min([*finite, 100.0]) if len(whole) else 0.0
    ax.set_ylim(max(-105.0, low - 0.1 * (105 - low) - 1), 102)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.grid(True, alpha=0.3)
    ax.legend(unique.values(), unique.keys(), fontsize=8)


def similarity_plot(records: Sequence[StepRecord], stem: Path,
                    turning: frozenset[str] | None = None) -> None:
    save_figure(similarity_figure(records, turning), stem)


def recall_plot(similarity: np.ndarray, stem: Path, within_steps: int) -> None:
    """Like the paper's Fig. 5 from (poses, steps) similarities: one thin line per pose, the
    median and the 10-90 % band."""
    sim = 100 * np.asarray(similarity, dtype=float)
    steps = np.arange(sim.shape[1])
    fig, ax = _subplots(figsize=(7, 4))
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
    low = means - np.array([r["mean_deviation_ci_low_m"] for r in cond], dtype=float)
    high = np.array([r["mean_deviation_ci_high_m"] for r in cond], dtype=float) - means
    fig, ax = _subplots(figsize=(5.2, 3.6))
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
    fig, ax = _subplots(figsize=(5.6, 3.8))
    for j, model in enumerate(models):
        cond = sorted((r for r in conditions if r["fault_model"] == model and r["mode"] == mode),
                      key=lambda r: r[var])
        if not cond:
            continue
        xs = np.arange(len(cond)) + 0.06 * (j - (len(models) - 1) / 2)
        means = np.array([r["mean_deviation_m"] for r in cond], dtype=float)
        low = np.array([r["mean_deviation_ci_low_m"] for r in cond])
        high = np.array([r["mean_deviation_ci_high_m"] for r in cond])
        err = np.nan_to_num(np.vstack([means - low, high - means]))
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
        save_figure(similarity_figure(records, turning), folder / "similarity")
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
