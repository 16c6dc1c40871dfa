"""Figures readable without the code (docs/seeing.md): a title, axes in words with units, n
and what the error bars are, legends clear of the data, the pass line named, the turn in
place visible, time labels that do not pile up, terrain maps with a hillshade and a scale
bar. Checked on figures built from small data, through matplotlib's object API."""

from __future__ import annotations

import itertools
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.transforms import Bbox

from hexgait.study.views import labels

UNIT = re.compile(r"\((m|s|%|°|m/s|count|points|dimensionless|share of episodes)\)")


def _drawn(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _errorbar_boxes(ax, renderer):
    """Display-space boxes of every error bar segment and cap on the axes."""
    boxes = []
    for container in ax.containers:
        bars = getattr(container, "errorbar", None) or container
        if not hasattr(bars, "lines"):
            continue
        _, caps, cols = bars.lines
        for cap in caps:
            boxes.append(cap.get_window_extent(renderer))
        for col in cols:
            for seg in col.get_segments():
                pts = ax.transData.transform(seg)
                boxes.append(Bbox.from_extents(*pts.min(axis=0), *pts.max(axis=0)))
    return boxes


def _legend_clear_of_error_bars(fig, ax):
    renderer = _drawn(fig)
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert legends, "no legend"
    boxes = _errorbar_boxes(ax, renderer)
    assert boxes, "no error bars drawn"
    for legend in legends:
        frame = legend.get_window_extent(renderer)
        assert not any(frame.overlaps(b) for b in boxes)
    return legends


def _suptitle(fig) -> str:
    return fig._suptitle.get_text() if fig._suptitle is not None else ""


def _caption(fig) -> str:
    return fig._supxlabel.get_text() if fig._supxlabel is not None else ""


# -- the words -------------------------------------------------------------------------------


def test_config_keys_and_columns_are_said_in_words_with_units():
    assert labels.config_key_label("world.terrain.rise_m") == "step rise (m)"
    assert labels.config_key_label("world.terrain.slope_deg") == "slope (°)"
    assert labels.config_key_label("gaits.0.speed_m_s") == "speed (m/s)"  # from its ending
    assert labels.config_key_label("controller.cpg.duty") == "duty (value)"
    assert labels.metric_label("progress_m") == "progress along the start heading (m)"
    assert labels.metric_label("recalls_F4") == "recalls of gait F4 (share of recalls)"
    assert labels.short_name("world.terrain.rise_m") == "step rise"


# -- the sweep ---------------------------------------------------------------------------------


def _sweep_summary(grid, n=30):
    from hexgait.study.experiments import grid_sweep as g

    rows = []
    for i, v in enumerate(grid.values[0]):
        for j, w in enumerate(grid.values[1]):
            rows.append({grid.columns[0]: g.value_text(v), grid.columns[1]: g.value_text(w),
                         "n": n, "progress_mean_m": 0.5 + 0.1 * i + 0.05 * j,
                         "progress_ci_low_m": 0.4 + 0.1 * i,
                         "progress_ci_high_m": 0.65 + 0.1 * i + 0.05 * j,
                         "success_rate": 0.9 - 0.2 * i, "success_ci_low": 0.7 - 0.2 * i,
                         "success_ci_high": 0.97 - 0.2 * i})
    return rows


def test_a_sweep_figure_says_what_it_shows():
    from hexgait.study.experiments import grid_sweep as g

    grid = g.parse_grid(["world.terrain.rise_m=0.01,0.02,0.03",
                         "memory.learning=orthogonal,correlation"])
    fig = g.sweep_figure(grid, 0, _sweep_summary(grid), ["progress_m", "success"])
    progress, success = fig.axes[:2]
    assert _suptitle(fig) == "sweep of step rise"
    assert progress.get_xlabel() == "step rise (m)" and UNIT.search(progress.get_xlabel())
    assert progress.get_ylabel() == "mean progress along the start heading (m)"
    assert UNIT.search(success.get_ylabel())
    assert "." not in progress.get_xlabel().split(" (")[0]  # no dotted config key
    assert _caption(fig) == ("bars: 95 % t interval of the mean and Wilson interval of the "
                             "rate, n = 30 seeds a point")
    (legend,) = _legend_clear_of_error_bars(fig, success)
    assert [t.get_text() for t in legend.get_texts()] == ["correlation", "orthogonal"]
    assert legend.get_title().get_text() == "learning rule"
    _legend_clear_of_error_bars(fig, progress)
    titled = g.sweep_figure(grid, 0, _sweep_summary(grid), ["progress_m"], title="walsh63")
    assert _suptitle(titled) == "walsh63: sweep of step rise"  # the run label first


# -- the benchmark -----------------------------------------------------------------------------


def _suite_and_cells(n=30):
    suite = SimpleNamespace(name="tiny", reference="tripod", pass_rate=0.8,
                            controllers=("tripod", "associatron", "cpg"),
                            terrains=("flat", "steps_up_1x"), faults=("none",))
    cells = {}
    for i, c in enumerate(suite.controllers):
        for j, t in enumerate(suite.terrains):
            rate = 0.95 - 0.1 * i - 0.2 * j
            cells[(c, t, "none")] = {
                "n": n, "pairs": n if c != "tripod" else None,
                "success_rate": rate, "success_ci_low": rate - 0.15,
                "success_ci_high": min(rate + 0.04, 1.0),
                "progress_mean_m": 0.9 - 0.1 * i, "progress_ci_low_m": 0.8 - 0.1 * i,
                "progress_ci_high_m": 1.0 - 0.1 * i,
                "success_diff": None if c == "tripod" else -0.1 * i,
                "success_diff_ci_low": None if c == "tripod" else -0.1 * i - 0.1,
                "success_diff_ci_high": None if c == "tripod" else -0.1 * i + 0.1,
                "progress_diff_m": None if c == "tripod" else -0.1 * i,
                "progress_diff_ci_low_m": None if c == "tripod" else -0.1 * i - 0.05,
                "progress_diff_ci_high_m": None if c == "tripod" else -0.1 * i + 0.05,
                "cost_of_transport_median": 3.0 + i, "cost_of_transport_ci_low": 2.5 + i,
                "cost_of_transport_ci_high": 3.6 + i}
    return suite, cells


def test_benchmark_bars_keep_the_legend_off_the_error_bars_and_name_the_pass_line():
    from hexgait.study.views.benchmark_report import bar_figures

    suite, by = _suite_and_cells()
    made = bar_figures(suite, by, list(suite.terrains), list(suite.controllers))
    assert set(made) == {"benchmark_success", "benchmark_progress", "benchmark_paired_success",
                         "benchmark_paired_progress"}
    for stem, fig in made.items():
        ax = fig.axes[0]
        assert _suptitle(fig).startswith("benchmark tiny: ")
        assert UNIT.search(ax.get_ylabel()), (stem, ax.get_ylabel())
        assert "n = 30 seeds a bar" in _caption(fig) and _caption(fig).startswith("bars: 95 %")
        _legend_clear_of_error_bars(fig, ax)
    success = made["benchmark_success"].axes[0]
    texts = [t.get_text() for t in success.get_legend().get_texts()]
    assert "pass line: success 80 %" in texts
    (line,) = [a for a in success.get_lines() if a.get_label().startswith("pass line")]
    assert line.get_ydata()[0] == pytest.approx(80)
    titled = bar_figures(suite, by, list(suite.terrains), list(suite.controllers), "walsh63")
    assert _suptitle(titled["benchmark_success"]) == "walsh63: success rate (%)"


def test_the_pareto_figure_keeps_its_legend_beside_the_points():
    from hexgait.study.views.benchmark_report import pareto_figure

    suite, by = _suite_and_cells(n=12)
    fig = pareto_figure(suite, by, "flat", list(suite.controllers))
    ax = fig.axes[0]
    assert ax.get_title() and UNIT.search(ax.get_xlabel()) and UNIT.search(ax.get_ylabel())
    assert "n = 12 seeds a point" in _caption(fig)
    (legend,) = _legend_clear_of_error_bars(fig, ax)
    assert "pass line: success 80 %" in [t.get_text() for t in legend.get_texts()]


# -- trajectories ------------------------------------------------------------------------------


def _pinned_run():
    """Walks 0.5 m along -x in 10 s, then turns in place for 20 s (67 recalls)."""
    t = np.arange(0, 30, 0.1)
    x = np.where(t < 10, -0.05 * t, -0.5 + 0.002 * np.sin(t))
    y = np.where(t < 10, 0.0, 0.001 * np.cos(t))
    path = np.c_[t, x, y, np.zeros_like(t)]
    recall_t = list(np.arange(0, 30, 0.3))
    gaits = ["F" if r < 10 else "T" for r in recall_t]
    return path, recall_t, gaits


def test_a_turn_in_place_shows_above_the_path():
    from hexgait.study.views.plots import TURNING_COLOR, gait_trajectory_figure

    path, recall_t, gaits = _pinned_run()
    fig = gait_trajectory_figure((), path, recall_t, gaits, frozenset({"T"}),
                                 heading_deg=180.0, marks=[(-0.5, 0.0)], title="pinned")
    ax = fig.axes[0]
    (spots,) = [c for c in ax.collections if c.get_gid() == "turning spots"]
    assert np.allclose(spots.get_facecolor()[0], to_rgba(TURNING_COLOR))
    assert list(spots.get_offsets()[0]) == pytest.approx([path[100, 1], path[100, 2]], abs=0.01)
    turns = sum(g == "T" for g in gaits)
    assert spots.get_sizes()[0] == pytest.approx(min(20 + 6 * turns, 600))
    path_lines = [ln for ln in ax.get_lines() if ln.get_label() in ("forward gait",
                                                                    "turning gait")]
    assert path_lines and spots.get_zorder() > max(ln.get_zorder() for ln in path_lines)
    (cross,) = [ln for ln in ax.get_lines() if ln.get_label() == "turning selected"]
    assert cross.get_markersize() < math.sqrt(spots.get_sizes()[0])  # the colour shows round it
    assert ax.get_xlabel() == "x (m)" and ax.get_title() == "pinned"
    renderer = _drawn(fig)
    frame = ax.get_legend().get_window_extent(renderer)
    assert not frame.overlaps(ax.get_window_extent(renderer))  # beside the map


def test_time_labels_of_a_pinned_robot_do_not_pile_up():
    from hexgait.study.views.plots import gait_trajectory_figure
    from hexgait.study.views.trajectory_marks import TIME_LABEL_MIN_M, TIME_LABEL_SPACING

    path, recall_t, gaits = _pinned_run()
    fig = gait_trajectory_figure((), path, recall_t, gaits, frozenset({"T"}), time_mark_s=2.0)
    ax = fig.axes[0]
    texts = [a for a in ax.texts if a.get_gid() == "time label"]
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "." and ln.get_label()[:1] == "_"]
    assert len(dots) == 14  # a dot every 2 s, labelled or not
    spacing = max(TIME_LABEL_SPACING * 0.5, TIME_LABEL_MIN_M)
    points = [a.xy for a in texts]
    assert all(math.dist(p, q) >= spacing for p, q in itertools.combinations(points, 2))
    # the walk's labels (2 to 10 s) and none of the 10 pinned ones
    assert [a.get_text() for a in texts] == ["2 s", "4 s", "6 s", "8 s", "10 s"]


# -- terrain pictures --------------------------------------------------------------------------


def test_a_terrain_map_has_a_hillshade_contours_and_a_scale_bar():
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from hexgait.config import default_config, with_overrides
    from hexgait.sim.model import robot_scale
    from hexgait.sim.terrain import generate
    from hexgait.study.views.terrain_map import height_grid, scale_length, terrain_figure

    config = with_overrides(default_config(), {"world.terrain.kind": "steps"})
    ground = generate(config.world.terrain, config.start, config.seed, robot_scale())
    heights, extent = height_grid(ground, (-0.5, 0.0), 1.0, samples=81)
    assert np.ptp(heights) > 0.01  # the steps rise
    fig = terrain_figure(np.zeros((20, 30, 3), dtype=np.uint8), heights, extent,
                         title="steps", start=(0.0, 0.0), heading_deg=180.0)
    ax = fig.axes[1]
    (bar,) = [a for a in ax.artists if isinstance(a, AnchoredSizeBar)]
    assert bar.txt_label.get_text() == f"{scale_length(2.0):g} m" == "0.5 m"
    assert ax.get_images() and ax.collections  # the shaded heights and the contours
    shaded = ax.get_images()[0].get_array()
    assert shaded.ndim == 3 and np.ptp(np.asarray(shaded)[..., :3]) > 0.2
    assert UNIT.search(ax.get_xlabel()) and "relief" in ax.get_title()
    assert any(a.get_ylabel() == "height (m)" for a in fig.axes[2:])  # the colour bar
    assert _suptitle(fig) == "steps"
