"""The marks on a top view of one run (`plots.gait_trajectory_figure`): time labels that do
not pile up where the robot is pinned, and discs where it turned, which a turn in place
would otherwise hide (its stretch of path is a point)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: The least distance between two time labels, as a share of the path's extent (at least
#: TIME_LABEL_MIN_M): a robot pinned in place would pile its labels up.
TIME_LABEL_SPACING, TIME_LABEL_MIN_M = 0.06, 0.02


def time_marks(ax, path: np.ndarray, every_s: float) -> None:
    """A dot every `every_s` seconds along the path, labelled with its time unless the
    last label is nearer than the least spacing."""
    extent = float(max(np.ptp(path[:, 1]), np.ptp(path[:, 2]), 0.0))
    spacing = max(TIME_LABEL_SPACING * extent, TIME_LABEL_MIN_M)
    last = None
    t0 = max(0.0, float(path[0, 0]))
    for tm in np.arange(t0 + every_s, path[-1, 0] + 1e-9, every_s):
        i = int(np.searchsorted(path[:, 0], tm))
        if i >= len(path):
            continue
        x, y = path[i, 1], path[i, 2]
        ax.plot(x, y, ".", color="k", ms=6)
        if last is not None and math.hypot(x - last[0], y - last[1]) < spacing:
            continue  # the robot has hardly moved since the last label
        ax.annotate(f"{tm:g} s", (x, y), fontsize=7, xytext=(4, 4), textcoords="offset points",
                    gid="time label", zorder=7)
        last = (x, y)


def turning_spots(ax, path: np.ndarray, recall_t: Sequence[float], gaits: Sequence[str],
                  turning: frozenset[str], color: str) -> None:
    """A disc of the turning colour where each run of turning recalls began, its area by the
    run's recalls, drawn above the path: a turn in place moves the torso so little that its
    stretch of path would not show."""
    runs, start = [], None
    for k, gait in enumerate([*gaits, ""]):
        if gait in turning and start is None:
            start = k
        elif gait not in turning and start is not None:
            runs.append((start, k - start))
            start = None
    if not runs:
        return
    t = np.asarray(recall_t, dtype=float)
    at = [min(int(np.searchsorted(path[:, 0], t[k])), len(path) - 1) for k, _ in runs]
    counts = np.array([n for _, n in runs], dtype=float)
    ax.scatter(path[at, 1], path[at, 2], s=np.minimum(20 + 6 * counts, 600), color=color,
               edgecolors="k", linewidths=0.5, zorder=5, gid="turning spots")
    # the legend's disc at one size, whatever the runs' (a scatter's would be its first)
    ax.plot([], [], "o", color=color, mec="k", mew=0.5, ms=8,
            label="turning recalls (disc area: how many)")
