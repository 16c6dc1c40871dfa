"""The benchmark's report and figures (docs/benchmark.md), from its cells: `benchmark.md`,
the success and progress bars and a Pareto figure per terrain (success against cost of
transport, one point per controller and fault condition, with intervals). The suite is read
by duck typing (its axes, levels, ladder_levels, reference, pass_rate): views import no
experiment."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.study.measures.statistics import CONFIDENCE

PARETO_DIR = "pareto"


def _pct(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.0f}"


def _m(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _signed_pct(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:+.0f}"


def _p(value: float | None) -> str:
    return "–" if value is None else (f"{value:.2g}" if value >= 0.001 else "<0.001")


def _ladder_lines(suite: Any, levels: Sequence[dict[str, Any]],
                  verdicts: Sequence[dict[str, Any]]) -> list[str]:
    lines = []
    if suite.ladder_levels:
        lines += ["", "## Ladders: what each level is anchored to", "",
                  "| ladder | sets | anchor (measured) | levels (x anchor = value) |",
                  "|---|---|---|---|"]
        for name, info in suite.ladder_levels.items():
            values = ", ".join(f"{v['level']:g} = {v['value']:g}"
                               for v in info["levels"].values())
            lines.append(f"| {name} | `{info['key']}` | {info['anchor_meaning']} "
                         f"(`{info['anchor']}` = {info['anchor_value']:g}) | {values} |")
    if levels:
        lines += ["", f"## Highest level passed (success >= {suite.pass_rate:.0%})", "",
                  "| ladder | controller | faults | highest passed | first below | success % "
                  "by level |", "|---|---|---|---|---|---|"]
        for r in levels:
            best = r["highest_passed"] or "none"
            if r["highest_passed"] and not r["all_easier_passed"]:
                best += " (an easier level failed)"
            lines.append(f"| {r['levels']} | {r['controller']} | {r['fault']} | {best} | "
                         f"{r['first_failed'] or 'none'} | "
                         + ", ".join(_pct(v) for v in r["rates"]) + " |")
    if verdicts:
        spanning: dict[str, list[str]] = {}
        for v in verdicts:
            spanning.setdefault(v["fault"], [])
            if v["spans"]:
                spanning[v["fault"]].append(v["levels"])
        spans = [f"{f}: {', '.join(names) or 'none'}" for f, names in spanning.items()]
        lines += ["", "## Do the ladders span the controllers?", "",
                  "A ladder spans them when every controller passes its bottom level and "
                  f"none passes its top one. Spanning, per fault condition: {'; '.join(spans)}.",
                  "",
                  "| ladder | faults | bottom passed by all | top defeats all |",
                  "|---|---|---|---|"]
        for v in verdicts:
            lines.append(f"| {v['levels']} | {v['fault']} | "
                         f"{'yes' if v['bottom_passed_by_all'] else 'no'} ({v['bottom']}) | "
                         f"{'yes' if v['top_defeats_all'] else 'no'} ({v['top']}) |")
    return lines


def _paired_lines(suite: Any, cells: Sequence[dict[str, Any]]) -> list[str]:
    paired = [c for c in cells if c["pairs"]]
    if not paired:
        return []
    separated = sum(1 for c in paired if c["separated"])
    lines = ["", f"## Against the reference `{suite.reference}`, seed by seed", "",
             f"The same seeds for every controller (common random numbers). Success difference "
             f"(points): McNemar's exact test and its exact conditional {CONFIDENCE:.0%} "
             "interval; progress difference: the paired t interval. "
             f"{separated} of {len(paired)} cells differ beyond their intervals (*).", "",
             "| controller | terrain | faults | Δ success % [CI] | McNemar p | Δ progress m "
             "[CI] |", "|---|---|---|---|---:|---|"]
    for c in paired:
        mark = " *" if c["separated"] else ""
        lines.append(
            f"| {c['controller']} | {c['terrain']} | {c['fault']} | "
            f"{_signed_pct(c['success_diff'])} [{_signed_pct(c['success_diff_ci_low'])}, "
            f"{_signed_pct(c['success_diff_ci_high'])}] | {_p(c['mcnemar_p'])} | "
            f"{_m(c['progress_diff_m'])} [{_m(c['progress_diff_ci_low_m'])}, "
            f"{_m(c['progress_diff_ci_high_m'])}]{mark} |")
    return lines


def markdown(suite: Any, cells: Sequence[dict[str, Any]], levels: Sequence[dict[str, Any]],
             verdicts: Sequence[dict[str, Any]], gaits: Sequence[dict[str, Any]],
             gait_names: Sequence[str], goal_m: float, wall_s: float) -> str:
    by = {(c["controller"], c["terrain"], c["fault"]): c for c in cells}
    n = sum(c["n"] for c in cells)
    limit = (f"{suite.duration_s:g} s" if suite.duration_s is not None
             else "each point's recall_steps x phase_s")
    lines = [f"# Benchmark `{suite.name}`", "",
             f"{n} episodes ({len(suite.controllers)} controllers x {len(suite.terrains)} "
             f"terrains x {len(suite.faults)} fault conditions x {suite.seeds} seeds), "
             f"success = {goal_m:g} m along the start heading within {limit} without a "
             f"fall or collision; {wall_s:.0f} s wall. Intervals: {CONFIDENCE:.0%} (success: "
             "Wilson; progress: Student t; cost of transport: BCa bootstrap of the median).",
             "", "## Success rate (%)", "",
             "| terrain | " + " | ".join(f"{c} / {f}" for c in suite.controllers
                                       for f in suite.faults) + " |",
             "|---|" + "---:|" * (len(suite.controllers) * len(suite.faults))]
    for t in suite.terrains:
        lines.append(f"| {t} | " + " | ".join(_pct(by[(c, t, f)]["success_rate"])
                                             for c in suite.controllers
                                             for f in suite.faults) + " |")
    lines += _ladder_lines(suite, levels, verdicts)
    lines += _paired_lines(suite, cells)
    lines += ["", "## Every cell", "",
              "| controller | terrain | faults | n | success % [CI] | goal region % | progress m "
              "[CI] | fell | collided | CoT median [CI] | deviation m |",
              "|---|---|---|---:|---|---:|---|---:|---:|---|---:|"]
    for c in cells:
        lines.append(
            f"| {c['controller']} | {c['terrain']} | {c['fault']} | {c['n']} | "
            f"{_pct(c['success_rate'])} [{_pct(c['success_ci_low'])}, "
            f"{_pct(c['success_ci_high'])}] | {_pct(c['goal_region_rate'])} | "
            f"{_m(c['progress_mean_m'])} [{_m(c['progress_ci_low_m'])}, "
            f"{_m(c['progress_ci_high_m'])}] | {c['fell']} | {c['collided']} | "
            f"{_m(c['cost_of_transport_median'])} [{_m(c['cost_of_transport_ci_low'])}, "
            f"{_m(c['cost_of_transport_ci_high'])}] | {_m(c['deviation_mean_m'])} |")
    if gaits:
        lines += ["", "## Which gait the Associatron recalled where (% of recalls)", "",
                  "| controller | terrain | faults | " + " | ".join(gait_names) + " |",
                  "|---|---|---|" + "---:|" * len(gait_names)]
        for r in gaits:
            lines.append(f"| {r['controller']} | {r['terrain']} | {r['fault']} | "
                         + " | ".join(_pct(r[g]) for g in gait_names) + " |")
    return "\n".join(lines) + "\n"


def _column(sel: Sequence[dict[str, Any]], key: str, scale: float = 1.0) -> np.ndarray:
    return np.array([s[key] if s[key] is not None else np.nan for s in sel], dtype=float) * scale


#: What each benchmark figure's error bars are (the cells' intervals, docs/benchmark.md).
BAR_INTERVALS = {"success_rate": "Wilson interval", "progress_mean_m": "Student t interval",
                 "success_diff": "exact conditional (McNemar) interval",
                 "progress_diff_m": "paired t interval"}


def bar_figures(suite: Any, by: dict, terrains: list[str], controllers: list[str],
                title: str = "") -> dict[str, Any]:
    """The bar figures by file stem: success, progress and, against the reference, the
    paired differences; a panel per fault condition, bars per terrain and controller with
    their intervals. `title`: what each figure's title starts with (default "benchmark
    <suite name>")."""
    from matplotlib.figure import Figure

    from hexgait.study.views.figure_text import caption, interval_caption, legend_beside
    from hexgait.study.views.figure_text import pass_line as draw_pass_line

    x = np.arange(len(terrains))
    others = [c for c in controllers if c != suite.reference]
    ref = suite.reference
    made = {}
    for stem, key, low, high, scale, label, shown in (
            ("benchmark_success", "success_rate", "success_ci_low", "success_ci_high", 100,
             "success rate (%)", controllers),
            ("benchmark_progress", "progress_mean_m", "progress_ci_low_m", "progress_ci_high_m",
             1, "progress along the start heading (m)", controllers),
            ("benchmark_paired_success", "success_diff", "success_diff_ci_low",
             "success_diff_ci_high", 100, f"success minus {ref}'s, paired (points)", others),
            ("benchmark_paired_progress", "progress_diff_m", "progress_diff_ci_low_m",
             "progress_diff_ci_high_m", 1, f"progress minus {ref}'s, paired (m)", others)):
        if not shown:
            continue
        width = 0.8 / len(shown)
        fig = Figure(figsize=(max(6.0, 0.45 * len(terrains) * len(controllers) / 3 + 3) + 1.8,
                              3.2 * len(suite.faults) + 0.5), layout="constrained")
        axes = np.atleast_1d(fig.subplots(len(suite.faults), 1, squeeze=False)[:, 0])
        n = []
        for ax, f in zip(axes, suite.faults, strict=True):
            for i, c in enumerate(shown):
                sel = [by[(c, t, f)] for t in terrains]
                n += [cell.get("pairs") or cell["n"] if key in ("success_diff",
                                                                 "progress_diff_m")
                      else cell["n"] for cell in sel]
                mid, lo, hi = (_column(sel, k, scale) for k in (key, low, high))
                err = np.nan_to_num(np.vstack([mid - lo, hi - mid]), nan=0.0).clip(min=0)
                ax.bar(x + (i - (len(shown) - 1) / 2) * width, np.nan_to_num(mid), width,
                       yerr=err, capsize=1.5, label=c, color=f"C{controllers.index(c) % 10}")
            ax.set_xticks(x, terrains, rotation=45, ha="right", fontsize=7)
            ax.set_xlabel("terrain (ladder level x its anchor)", fontsize=8)
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(f"faults: {f}", fontsize=9)
            if key == "success_rate":
                ax.set_ylim(0, 105)
                ax.set_yticks(range(0, 101, 20))
                draw_pass_line(ax, 100 * suite.pass_rate)
            elif key in ("success_diff", "progress_diff_m"):
                ax.axhline(0, color="0.3", lw=0.8)
        legend_beside(axes[0], title="controller", title_fontsize=7)
        fig.suptitle(f"{title or f'benchmark {suite.name}'}: {label}", fontsize=10)
        caption(fig, interval_caption(n, "seeds", BAR_INTERVALS[key]).replace(
            "a point", "a bar"))
        made[stem] = fig
    return made


def _bars(run_dir: Path, suite: Any, by: dict, terrains: list[str],
          controllers: list[str], title: str = "") -> None:
    from hexgait.study.views.plots import save_figure

    for stem, fig in bar_figures(suite, by, terrains, controllers, title).items():
        save_figure(fig, run_dir / stem)


def pareto_figure(suite: Any, by: dict, terrain: str, controllers: list[str],
                  title: str = ""):
    """Success rate against the median cost of transport on one terrain, a point per
    controller (colour) and fault condition (marker), with the Wilson and bootstrap
    intervals; the better corner is top left."""
    from matplotlib.figure import Figure

    from hexgait.study.views.figure_text import caption, legend_beside
    from hexgait.study.views.figure_text import pass_line as draw_pass_line

    fig = Figure(figsize=(6.8, 4.0), layout="constrained")
    ax = fig.subplots()
    markers = "os^Dv<>p"
    colours = [f"C{i % 10}" for i in range(len(controllers))]
    n = []
    for j, f in enumerate(suite.faults):
        for i, c in enumerate(controllers):
            cell = by[(c, terrain, f)]
            y, x = _column([cell], "success_rate", 100), _column([cell],
                                                                  "cost_of_transport_median")
            if not np.isfinite(x[0]):
                continue  # no episode made progress: no cost of transport to place it at
            n.append(cell["n"])
            ylo, yhi = _column([cell], "success_ci_low", 100), _column([cell],
                                                                       "success_ci_high", 100)
            xlo = _column([cell], "cost_of_transport_ci_low")
            xhi = _column([cell], "cost_of_transport_ci_high")
            xerr = np.nan_to_num(np.vstack([x - xlo, xhi - x]), nan=0.0).clip(min=0)
            yerr = np.nan_to_num(np.vstack([y - ylo, yhi - y]), nan=0.0).clip(min=0)
            ax.errorbar(x, y, xerr=xerr, yerr=yerr, fmt=markers[j % len(markers)],
                        color=colours[i], mfc=colours[i] if j == 0 else "white", capsize=2,
                        label=f"{c} / {f}")
    draw_pass_line(ax, 100 * suite.pass_rate)
    ax.set_ylim(-5, 105)
    ax.set_xlabel("median cost of transport (dimensionless)", fontsize=8)
    ax.set_ylabel("success rate (%)", fontsize=8)
    ax.set_title(f"{title or f'benchmark {suite.name}'}: {terrain}, success against cost",
                 fontsize=9)
    legend_beside(ax, fontsize=6, title="controller / faults", title_fontsize=6)
    counts = sorted(set(n))
    shown = "-" if not counts else (f"{counts[0]}" if len(counts) == 1
                                    else f"{counts[0]} to {counts[-1]}")
    caption(fig, f"bars: {CONFIDENCE:.0%} intervals (success: Wilson; cost: BCa bootstrap of "
                 f"the median), n = {shown} seeds a point")
    return fig


def pareto(run_dir: Path, suite: Any, by: dict, terrain: str, controllers: list[str],
           title: str = "") -> None:
    """pareto/<terrain>: `pareto_figure`, saved."""
    from hexgait.study.views.plots import save_figure

    save_figure(pareto_figure(suite, by, terrain, controllers, title),
                run_dir / PARETO_DIR / terrain)


def figures(run_dir: Path, suite: Any, cells: Sequence[dict[str, Any]],
            title: str = "") -> None:
    """benchmark_success and benchmark_progress (a panel per fault condition, bars per terrain
    and controller with their intervals) and a Pareto figure per terrain (`title`: what the
    titles start with; default "benchmark <suite name>")."""
    by = {(c["controller"], c["terrain"], c["fault"]): c for c in cells}
    terrains, controllers = list(suite.terrains), list(suite.controllers)
    _bars(run_dir, suite, by, terrains, controllers, title)
    (run_dir / PARETO_DIR).mkdir(exist_ok=True)
    for terrain in terrains:
        pareto(run_dir, suite, by, terrain, controllers, title)
