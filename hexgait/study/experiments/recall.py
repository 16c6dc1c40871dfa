"""Paper E1 (section 4.1, Fig. 5): recall from many random initial poses, closed loop; the
step from which each pose's similarity stays at 100 %. Each pose is its own episode seed, with
the config's randomization when `randomization.in_experiments`."""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, config_from_mapping
from hexgait.gait.baselines import build_controller
from hexgait.names import JOINTS
from hexgait.runs import Run, atomic_write
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec, default_threads
from hexgait.study.engine.plan import Chunk
from hexgait.study.engine.records import Progress, claim
from hexgait.study.engine.runner import (
    ChunkOutput,
    EngineResult,
    Executor,
    Experiment,
    run_experiment,
)
from hexgait.study.engine.table import DataError, TableSpec, csv_rows, typed

COMMAND = "recall"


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


def run_config(config: ExperimentConfig) -> ExperimentConfig:
    """The config as the experiment runs it: without obstacles unless `with_obstacles`."""
    if config.experiments.recall.with_obstacles:
        return config
    return config.model_copy(update={"world": config.world.model_copy(
        update={"obstacles": ()})})


def recall_setup(config: ExperimentConfig):
    """(config as run, memory, model, episode specs) of the recall experiment."""
    from hexgait.sim.model import build_model

    config = run_config(config)
    memory = build_controller(config)
    model = build_model(config)
    joint_range = np.array([model.joint(j).range for j in JOINTS])
    return config, memory, model, random_pose_specs(config, joint_range)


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


SIMILARITY = TableSpec("similarity.csv", ("pose", "step", "similarity", "pattern"),
                       text=("similarity", "pattern"), order=("pose", "step"))


def recall_chunks(config: ExperimentConfig) -> list[Chunk]:
    """The experiment's plan: its poses in batches of `batch_poses`, each a chunk of the
    config as run (`recall_setup`: without obstacles unless `with_obstacles`)."""
    e = config.experiments.recall
    dump = run_config(config).model_dump(mode="json")
    return [Chunk(i, 0, dump, tuple(range(start, min(start + e.batch_poses, e.poses))))
            for i, start in enumerate(range(0, e.poses, e.batch_poses))]


def run_recall_chunk(chunk: Chunk, nthread: int | None = None) -> ChunkOutput:
    """The chunk's poses as one lockstep batch: a row per pose and step (similarity to 6
    decimals, the nearest pattern), and per pose its first full step, final pattern, fall
    and instability (the record). A pose's numbers do not depend on its batch."""
    config = config_from_mapping(chunk.config, f"recall chunk {chunk.id}")
    _, memory, model, specs = recall_setup(config)
    started = time.perf_counter()
    run = run_episodes(config, [specs[p] for p in chunk.seeds], memory,
                       steps=config.experiments.recall.steps,
                       nthread=nthread or config.experiments.threads or None, model=model)
    seconds = time.perf_counter() - started
    sim = np.array([s.similarity for s in run.steps]).T
    pat = np.array([s.patterns for s in run.steps]).T
    names = memory.patterns.names
    rows = [{"pose": p, "step": k, "similarity": f"{sim[j, k]:.6f}",
             "pattern": names[pat[j, k]]}
            for j, p in enumerate(chunk.seeds) for k in range(sim.shape[1])]
    first = [first_full_step(row) for row in sim]
    return ChunkOutput(rows, record={
        "first_full": first, "final_pattern": [names[pat[j, -1]] for j in range(len(first))],
        "fell": [int(v) for v in run.world.fell], "unstable": [int(v) for v in run.world.unstable],
        "physics_steps": int(run.world.physics_steps), "seconds": round(seconds, 6)})


def recall_experiment_preset(config: ExperimentConfig, *, threads: int | None = None
                             ) -> Experiment:
    """E1 as an engine experiment: chunks of poses, similarity.csv streamed; poses.csv, the
    figure and the claim derived."""
    e = config.experiments.recall
    chunks = recall_chunks(config)

    def finish(run: Run, result: EngineResult) -> list[str]:
        """poses.csv, the figure and the claim. One pass over the rows; the figure draws
        every pose's curve, so it holds every similarity as a (poses, steps) float array (8
        bytes a row, not the rows)."""
        from hexgait.study.views import plots

        per_pose: dict[int, tuple] = {}
        for chunk in chunks:
            rec = result.records[chunk.id]
            for j, p in enumerate(chunk.seeds):
                per_pose[p] = (rec["first_full"][j], rec["final_pattern"][j], rec["fell"][j],
                               rec["unstable"][j])
        first_full = [per_pose[p][0] for p in range(e.poses)]
        with atomic_write(run.path / "poses.csv", newline="") as f:
            w = csv.writer(f)
            w.writerow(["pose", "first_full_step", "final_pattern", "fell", "unstable"])
            for p in range(e.poses):
                first, final, fell, unstable = per_pose[p]
                w.writerow([p, "" if first is None else first, final, fell, unstable])
        sim = np.full((e.poses, e.steps), np.nan)
        for r in result.rows:
            sim[r["pose"], r["step"]] = float(r["similarity"])
        plots.recall_plot(sim, run.path / "similarity", e.within_steps)
        claims = recall_claims(config, first_full)
        physics = max((r["physics_steps"] for r in result.records.values()), default=0)
        seconds = sum(r["seconds"] for r in result.records.values())
        run.update(claims=claims, physics_steps=physics, experiment_seconds=round(seconds, 6),
                   # the batched loop alone, without writing files and figures
                   physics_steps_per_second=round(physics * e.poses / seconds) if seconds
                   else None,
                   threads=threads or config.experiments.threads or default_threads(),
                   falls=sum(v[2] for v in per_pose.values()),
                   unstable=sum(v[3] for v in per_pose.values()))
        reached = [f for f in first_full if f is not None]
        within = sum(1 for f in reached if f <= e.within_steps)
        median = np.median(reached) if reached else float("nan")
        return [f"recall: {within} of {e.poses} poses at 100 % by step {e.within_steps}"
                f" (median first step {median:g}; {e.poses - len(reached)} never); "
                f"claim {'PASS' if claims[0]['pass'] else 'FAIL'}"]

    runner = partial(run_recall_chunk, nthread=threads) if threads else run_recall_chunk
    return Experiment(COMMAND, config, chunks, runner, finish, table=SIMILARITY)


def run_recall(config: ExperimentConfig, out_dir: str | Path = "results", *,
               threads: int | None = None, progress: Progress | None = None,
               echo: Callable[[str], None] = print, resume: Path | None = None,
               executor: Executor | None = None) -> Path:
    """Run (or finish) E1; returns the run folder."""
    return run_experiment(recall_experiment_preset(config, threads=threads), out_dir,
                          resume=resume, executor=executor, progress=progress, echo=echo)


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




def total_episodes(config: ExperimentConfig) -> int:
    """Episodes (poses) the experiment runs (for progress bars)."""
    return config.experiments.recall.poses
