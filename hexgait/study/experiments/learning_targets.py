"""Issue 23's checks of a learned memory against what it learned from (docs/learning.md):
does it command the demonstrator's poses, step for step, on seeds it never saw?"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hexgait.config import ExperimentConfig, with_overrides


@dataclass(frozen=True)
class Agreement:
    """One seed: the recalls compared, the first whose command differs (None: none) and how
    many commands agree."""

    seed: int
    steps: int
    first_difference: int | None
    agreeing: int


def commands(config: ExperimentConfig) -> np.ndarray:
    """(steps, 12) joint targets an episode of the config commands (rad; nan: hold)."""
    from hexgait.study.experiments.simulate import run_episode

    return np.array([r.command for r in run_episode(config).records])


def same_command(a: np.ndarray, b: np.ndarray, tol_rad: float = 1e-9) -> np.ndarray:
    """Per step, whether two (n, 12) command arrays agree (a held joint, nan, only with nan)."""
    both_nan = np.isnan(a) & np.isnan(b)
    close = np.abs(np.nan_to_num(a, nan=1e9) - np.nan_to_num(b, nan=-1e9)) <= tol_rad
    return (both_nan | close).all(axis=1)


def agreement(demonstrator: ExperimentConfig, learned: ExperimentConfig, seeds: Iterable[int],
              *, randomized: bool = True) -> list[Agreement]:
    """For each seed, the demonstrator's episode and the learned memory's in the same world
    (the demonstrator's; each robot randomized as in the experiments when `randomized`),
    compared command by command over the shorter of the two."""
    out = []
    for seed in seeds:
        keys = {"seed": seed, "randomization.in_simulate": randomized}
        a = commands(with_overrides(demonstrator, keys))
        b = commands(with_overrides(learned, keys))
        n = min(len(a), len(b))
        same = same_command(a[:n], b[:n])
        differ = np.flatnonzero(~same)
        out.append(Agreement(seed, n, int(differ[0]) if len(differ) else None,
                             int(same.sum())))
    return out


def in_world_of(learned: ExperimentConfig, demonstrator: ExperimentConfig) -> ExperimentConfig:
    """The learned memory (its memory, layout, gaits, start pose and phase) in the
    demonstrator's world, sensors and episode length."""
    sim = demonstrator.simulation.model_copy(update={
        "phase_s": learned.simulation.phase_s,
        "recall_steps": max(1, round(demonstrator.simulation.recall_steps
                                     * demonstrator.simulation.phase_s
                                     / learned.simulation.phase_s))})
    return demonstrator.model_copy(update={
        "memory": learned.memory, "layout": learned.layout, "gaits": learned.gaits,
        "start": demonstrator.start.model_copy(update={"pose": learned.start.pose}),
        "controller": learned.controller, "sensing": learned.sensing, "simulation": sim})


__all__ = ["Agreement", "ProgressRatio", "agreement", "commands", "in_world_of", "progress_ratio",
           "same_command"]


@dataclass(frozen=True)
class ProgressRatio:
    """Mean progress of one controller over another's on one terrain, seed by seed paired,
    with a 95 % paired bootstrap interval (scipy.stats.bootstrap, BCa)."""

    controller: str
    reference: str
    terrain: str
    seeds: int
    ratio: float
    low: float
    high: float


def progress_ratio(rows: list[dict[str, str]], controller: str, reference: str,
                   terrain: str, fault: str = "none", seed: int = 0) -> ProgressRatio:
    """The ratio of mean progress (benchmark.csv's `progress_m`) of `controller` to
    `reference` on `terrain`, over the seeds both ran."""
    from scipy import stats

    def progress(name: str) -> dict[int, float]:
        return {int(r["seed"]): float(r["progress_m"]) for r in rows
                if r["controller"] == name and r["terrain"] == terrain and r["fault"] == fault}

    a, b = progress(controller), progress(reference)
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        raise ValueError(f"{controller} and {reference} share {len(seeds)} seed(s) on "
                         f"{terrain}; a ratio needs at least 2")
    x = np.array([a[s] for s in seeds])
    y = np.array([b[s] for s in seeds])
    result = stats.bootstrap((x, y), lambda u, v, axis=-1: u.mean(axis=axis) / v.mean(axis=axis),
                             paired=True, vectorized=True, n_resamples=4000,
                             random_state=np.random.default_rng(seed))
    ci = result.confidence_interval
    return ProgressRatio(controller, reference, terrain, len(seeds), float(x.mean() / y.mean()),
                         float(ci.low), float(ci.high))
