"""Paper E1 (section 4.1, Fig. 5): recall from many random initial poses, closed loop; the
step from which each pose's similarity stays at 100 %. Each pose is its own episode seed, with
the config's randomization when `randomization.in_experiments`."""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.baselines import build_controller
from hexgait.names import JOINTS
from hexgait.runs import atomic_write, open_run
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec, default_threads
from hexgait.study.engine.records import Progress, claim
from hexgait.study.engine.table import DataError, csv_rows, typed


def first_full_step(similarity: np.ndarray) -> int | None:
    """The first step from which the similarity stays at 100 % to the end; None if never."""
    full = np.asarray(similarity) >= 1.0
    if not full[-1]:
        return None
    not_full = np.flatnonzero(~full)
    return int(not_full[-1] + 1) if not_full.size else 0


def random_pose_specs(config: ExperimentConfig, joint_range: np.ndarray) -> list[EpisodeSpec]:
    """The experiment's random initial poses: joint angles uniform within the joint limits,
    from a stream of the config's seed, one episode seed per pose."""
    e = config.experiments.recall
    rng = np.random.default_rng([config.seed, 2])
    angles = rng.uniform(joint_range[:, 0], joint_range[:, 1], size=(e.poses, len(joint_range)))
    return [EpisodeSpec(seed=(config.seed, p), joint_angles=angles[p], drop_m=e.drop_m,
                        label=f"pose {p}", randomize=config.randomization.in_experiments)
            for p in range(e.poses)]


@dataclass(frozen=True)
class RecallExperimentResult:
    similarity: np.ndarray  # (poses, steps)
    patterns: np.ndarray  # (poses, steps) indices
    first_full: list[int | None]
    fell: np.ndarray
    unstable: np.ndarray
    physics_steps: int
    names: tuple[str, ...]


def recall_setup(config: ExperimentConfig):
    """(config as run, memory, model, episode specs) of the recall experiment."""
    from hexgait.sim.model import build_model

    if not config.experiments.recall.with_obstacles:
        config = config.model_copy(update={"world": config.world.model_copy(
            update={"obstacles": ()})})
    memory = build_controller(config)
    model = build_model(config)
    joint_range = np.array([model.joint(j).range for j in JOINTS])
    return config, memory, model, random_pose_specs(config, joint_range)


def recall_experiment(config: ExperimentConfig, *, threads: int | None = None,
                      progress: Progress | None = None) -> RecallExperimentResult:
    config, memory, model, specs = recall_setup(config)
    steps = config.experiments.recall.steps
    run = run_episodes(config, specs, memory, steps=steps,
                       nthread=threads or config.experiments.threads or None,
                       on_step=(lambda _s: progress(1)) if progress else None, model=model)
    sim = np.array([s.similarity for s in run.steps]).T
    pat = np.array([s.patterns for s in run.steps]).T
    return RecallExperimentResult(sim, pat, [first_full_step(row) for row in sim],
                                  run.world.fell.copy(), run.world.unstable.copy(),
                                  run.world.physics_steps, memory.patterns.names)


def recall_claims(config: ExperimentConfig, first_full: list[int | None]
                  ) -> list[dict[str, Any]]:
    """The E1 claim from each pose's first step at 100 % (`first_full_step`)."""
    within_steps = config.experiments.recall.within_steps
    reached = [f for f in first_full if f is not None]
    within = sum(1 for f in reached if f <= within_steps)
    worst = max(reached) if reached and len(reached) == len(first_full) else None
    return [claim(
        f"every pose reaches 100 % similarity within {within_steps} steps and stays there",
        within / len(first_full), 1.0, within == len(first_full),
        unit="fraction of poses", worst_first_step=worst,
        never_reached=len(first_full) - len(reached))]


def run_recall(config: ExperimentConfig, out_dir: str | Path = "results", *,
               threads: int | None = None, progress: Progress | None = None,
               echo: Callable[[str], None] = print) -> Path:
    from hexgait.sim.model import model_file
    from hexgait.study.views import plots

    e = config.experiments.recall
    started = time.perf_counter()
    with open_run(out_dir, "recall", config, model_path=model_file()) as run:
        result = recall_experiment(config, threads=threads, progress=progress)
        experiment_s = time.perf_counter() - started
        with atomic_write(run.path / "similarity.csv", newline="") as f:
            w = csv.writer(f)
            w.writerow(["pose", "step", "similarity", "pattern"])
            for p in range(result.similarity.shape[0]):
                for k in range(result.similarity.shape[1]):
                    w.writerow([p, k, f"{result.similarity[p, k]:.6f}",
                                result.names[result.patterns[p, k]]])
        with atomic_write(run.path / "poses.csv", newline="") as f:
            w = csv.writer(f)
            w.writerow(["pose", "first_full_step", "final_pattern", "fell", "unstable"])
            for p, first in enumerate(result.first_full):
                w.writerow([p, "" if first is None else first,
                            result.names[result.patterns[p, -1]], int(result.fell[p]),
                            int(result.unstable[p])])
        plots.recall_plot(result, run.path / "similarity", e.within_steps)
        claims = recall_claims(config, result.first_full)
        wall = time.perf_counter() - started
        run.update(claims=claims, physics_steps=result.physics_steps, wall_seconds=round(wall, 3),
                   experiment_seconds=round(experiment_s, 6),
                   # the batched loop alone, without writing files and figures
                   physics_steps_per_second=round(result.physics_steps
                                                  * result.similarity.shape[0] / experiment_s),
                   threads=threads or config.experiments.threads or default_threads(),
                   falls=int(result.fell.sum()), unstable=int(result.unstable.sum()))
    reached = [f for f in result.first_full if f is not None]
    within = sum(1 for f in reached if f <= e.within_steps)
    median = np.median([f for f in reached]) if reached else float("nan")
    echo(f"recall: {within} of {len(result.first_full)} poses at 100 % by step {e.within_steps}"
         f" (median first step {median:g}; {len(result.first_full) - len(reached)} never); "
         f"claim {'PASS' if claims[0]['pass'] else 'FAIL'}")
    echo(f"run folder: {run.path}")
    return run.path


def recall_claims_from_csv(config: ExperimentConfig, run_dir: Path) -> list[dict[str, Any]]:
    """The E1 claim recomputed from similarity.csv (a row per pose and step)."""
    e = config.experiments.recall
    name = "similarity.csv"
    rows = csv_rows(run_dir, name, ("pose", "step", "similarity", "pattern"))
    sim = np.full((e.poses, e.steps), np.nan)
    for line, row in enumerate(rows, start=2):
        pose, step = typed(name, line, row["pose"], int), typed(name, line, row["step"], int)
        value = typed(name, line, row["similarity"], float)
        if not (0 <= pose < e.poses and 0 <= step < e.steps) or not np.isnan(sim[pose, step]):
            raise DataError(f"{name}: line {line}: pose {pose}, step {step} is outside the "
                             f"{e.poses} poses x {e.steps} steps of the config or repeated")
        if not math.isfinite(value):
            raise DataError(f"{name}: line {line}: similarity {row['similarity']!r}")
        sim[pose, step] = value
    if np.isnan(sim).any():
        raise DataError(f"{name}: {int(np.isnan(sim).sum())} of the {e.poses} poses x "
                         f"{e.steps} steps of the config are missing")
    return recall_claims(config, [first_full_step(row) for row in sim])




def total_recall_steps(config: ExperimentConfig) -> int:
    """Recall steps the experiment will run (for progress bars): one batch of all poses."""
    return config.experiments.recall.steps
