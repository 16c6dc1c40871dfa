"""How far one torso trajectory is from another: the paper's "similar" (section 5, Fig. 10)
made a number. Used by `hexgait compare` (a measured real-robot trajectory against a
simulated run) and by the experiments (a run against the basic motion). The one home of
deviation measures.

Two measures, both in metres:

- `time_aligned`: both trajectories linearly interpolated onto common times (a uniform grid
  of `dt` over the time both cover); at each time the distance between the two positions;
  their mean and maximum, and the distance at the last common time ("final-position error").
  This is the measure of the experiments: it sees a robot that walks the same line but
  slower.
- `sample_aligned`: the same for two simulated paths sampled on one clock (every episode of
  a sweep is), sample by sample without interpolation; its mean and final distance are what
  `hexgait sweep-sensor-errors` reports against the basic motion.
- `path_distance`: for every point of one path the distance to the nearest point of the
  other path's polyline, mean and max. It ignores timing: the shape of the path alone, for
  when the clocks of the two cannot be aligned (a video without a time reference)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Deviation:
    mean_m: float
    max_m: float
    final_m: float  # distance between the two positions at the last common time
    t_start_s: float  # the common time window
    t_end_s: float
    samples: int

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _as_txy(track: np.ndarray, name: str) -> np.ndarray:
    track = np.asarray(track, dtype=float)
    if track.ndim != 2 or track.shape[1] < 3:
        raise ValueError(f"{name}: expected rows of t, x, y, got shape {track.shape}")
    if len(track) < 2:
        raise ValueError(f"{name}: needs at least 2 samples, got {len(track)}")
    if not np.all(np.isfinite(track[:, :3])):
        raise ValueError(f"{name}: holds non-finite values")
    if np.any(np.diff(track[:, 0]) <= 0):
        raise ValueError(f"{name}: times must increase strictly")
    return track[:, :3]


def time_aligned(a: np.ndarray, b: np.ndarray, dt: float = 0.02) -> Deviation:
    """Deviation of trajectory b from a, both (n, >=3) arrays of t, x, y (seconds, metres),
    on a uniform grid of `dt` over the times both cover (ValueError when they do not
    overlap)."""
    a, b = _as_txy(a, "first trajectory"), _as_txy(b, "second trajectory")
    if dt <= 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    t0, t1 = max(a[0, 0], b[0, 0]), min(a[-1, 0], b[-1, 0])
    if t1 <= t0:
        raise ValueError(f"the trajectories do not overlap in time (first {a[0, 0]:g}.."
                         f"{a[-1, 0]:g} s, second {b[0, 0]:g}..{b[-1, 0]:g} s)")
    n = int(np.floor((t1 - t0) / dt + 1e-9)) + 1
    times = t0 + dt * np.arange(n)
    if times[-1] < t1:
        times = np.append(times, t1)  # the last common time is always a sample
    da = np.column_stack([np.interp(times, a[:, 0], a[:, i]) for i in (1, 2)])
    db = np.column_stack([np.interp(times, b[:, 0], b[:, i]) for i in (1, 2)])
    d = np.linalg.norm(da - db, axis=1)
    return Deviation(float(d.mean()), float(d.max()), float(d[-1]), float(t0), float(t1),
                     len(times))


def distances_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """For each (x, y) point, its distance to the nearest point of the polyline."""
    pts = np.asarray(points, dtype=float)[:, None, :]  # (n, 1, 2)
    start = np.asarray(polyline, dtype=float)[:-1][None]  # (1, m-1, 2)
    seg = np.diff(np.asarray(polyline, dtype=float), axis=0)[None]
    length2 = np.maximum((seg**2).sum(-1), 1e-18)
    u = np.clip(((pts - start) * seg).sum(-1) / length2, 0.0, 1.0)
    nearest = start + u[..., None] * seg
    return np.linalg.norm(pts - nearest, axis=-1).min(axis=1)


@dataclass(frozen=True)
class PathDistance:
    mean_m: float
    max_m: float
    samples: int

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def path_distance(a: np.ndarray, b: np.ndarray) -> PathDistance:
    """Distance of path b's points from path a's polyline (rows of t, x, y; t unused)."""
    a, b = _as_txy(a, "first path"), _as_txy(b, "second path")
    d = distances_to_polyline(b[:, 1:3], a[:, 1:3])
    return PathDistance(float(d.mean()), float(d.max()), len(d))


def sample_aligned(reference: np.ndarray, path: np.ndarray) -> tuple[float, float]:
    """The experiments' measure: `time_aligned` for two simulated paths sampled on the same
    clock, without interpolation: (mean, final) distance (m) between the torso positions of
    equal times (rows t, x, y, yaw; t < 0 is settling and ignored). Only the common span
    counts: an episode that stopped early (unstable) is compared up to where it stopped."""
    a = reference[reference[:, 0] >= 0]
    b = path[path[:, 0] >= 0]
    n = min(len(a), len(b))
    if n == 0:
        return float("nan"), float("nan")
    if not np.allclose(a[:n, 0], b[:n, 0]):
        raise ValueError("paths are not sampled at the same times")
    d = np.linalg.norm(a[:n, 1:3] - b[:n, 1:3], axis=1)
    return float(d.mean()), float(d[-1])


def index_aligned_mean(reference: np.ndarray, path: np.ndarray) -> float:
    """The robustness table's measure (docs/robustness.md, target 2): the mean distance (m)
    between the torso positions of equal sample index over the samples both have (rows t, x,
    y, yaw), settling included. Unlike `sample_aligned` it keeps the t < 0 samples, so the
    table's published numbers stay as they were measured."""
    n = min(len(path), len(reference))
    return float(np.linalg.norm(path[:n, 1:3] - reference[:n, 1:3], axis=1).mean())
