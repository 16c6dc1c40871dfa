"""What makes a figure readable without the code, shared by the sweep and benchmark figures:
a legend beside the data (never over the error bars), a caption line under the axes that
says n and what the bars are, and a labelled pass line."""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.figure import Figure

from hexgait.study.measures.statistics import CONFIDENCE


def legend_beside(ax, **options) -> None:
    """The axes' legend (each label once) outside them, to the right: the data and their
    error bars stay uncovered."""
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    if unique:
        ax.legend(unique.values(), unique.keys(), loc="upper left", bbox_to_anchor=(1.02, 1),
                  borderaxespad=0.0, fontsize=options.pop("fontsize", 7), **options)


def caption(fig: Figure, text: str) -> None:
    """One line under the axes: n and what the error bars are (the figure's x label, so a
    constrained layout keeps room for it)."""
    fig.supxlabel(text, x=0.01, ha="left", fontsize=7, color="0.25")


def interval_caption(n: Sequence[int] | int, unit: str = "seeds", what: str = "") -> str:
    """"bars: 95 % t interval, n = 30 seeds" (`what`: which interval; n one value or a range
    when the points differ)."""
    values = sorted({int(v) for v in ([n] if isinstance(n, int) else n)})
    count = (f"{values[0]}" if len(values) == 1 else f"{values[0]} to {values[-1]}"
             ) if values else "0"
    return f"bars: {100 * CONFIDENCE:g} % {what or 'interval'}, n = {count} {unit} a point"


def pass_line(ax, rate_pct: float) -> None:
    """The success rate a level must reach, drawn and named in the legend."""
    ax.axhline(rate_pct, color="0.45", lw=0.9, ls="--", zorder=1,
               label=f"pass line: success {rate_pct:g} %")
