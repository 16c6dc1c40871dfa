"""The paper's experiments at batch speed, with their claims checked by numbers.

- `run_recall` (E1, section 4.1, Fig. 5): random initial poses, closed-loop recall, the step
  from which each pose's similarity stays at 100 %.
- `run_sweep` (E3 and E4, section 4.3, Figs. 7 and 8): reversed touch sensors, by count and by
  interval, against the basic motion of the same seed.

Every episode of an experiment advances in lockstep with the others on `mujoco.batch.Batch`
(`hexgait.sim.runner`); an episode's numbers do not depend on its batch (tests/test_batch.py), so a
sweep can be cut into batches, interrupted and resumed without changing a number."""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.memory import GaitMemory
from hexgait.gait.sensors import TouchFaults
from hexgait.names import JOINTS
from hexgait.runs import COMPLETED, Run, open_run, read_manifest, resume_run
from hexgait.sim.runner import BatchRun, run_episodes
from hexgait.sim.world import EpisodeSpec, default_threads
from hexgait.study.deviation import sample_aligned

Progress = Callable[[int], None]  # called with the number of recall steps just finished


# ---------------------------------------------------------------------------------------------
# Measures


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation (average ranks for ties); nan when a side is constant."""
    def ranks(v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        order = np.argsort(v, kind="stable")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for value in np.unique(v):  # ties share their mean rank
            tie = v == value
            r[tie] = r[tie].mean()
        return r

    rx, ry = ranks(x), ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def first_full_step(similarity: np.ndarray) -> int | None:
    """The first step from which the similarity stays at 100 % to the end; None if never."""
    full = np.asarray(similarity) >= 1.0
    if not full[-1]:
        return None
    not_full = np.flatnonzero(~full)
    return int(not_full[-1] + 1) if not_full.size else 0


def _claim(name: str, value: float, threshold: float, passed: bool, **extra: Any
           ) -> dict[str, Any]:
    return {"name": name, "value": value, "threshold": threshold, "pass": bool(passed), **extra}


# ---------------------------------------------------------------------------------------------
# E1: recall from random initial poses


def random_pose_specs(config: ExperimentConfig, joint_range: np.ndarray) -> list[EpisodeSpec]:
    """The experiment's random initial poses: joint angles uniform within the joint limits,
    from a stream of the config's seed, one episode seed per pose."""
    e = config.experiments.recall
    rng = np.random.default_rng([config.seed, 2])
    angles = rng.uniform(joint_range[:, 0], joint_range[:, 1], size=(e.poses, len(joint_range)))
    return [EpisodeSpec(seed=(config.seed, p), joint_angles=angles[p], drop_m=e.drop_m,
                        label=f"pose {p}") for p in range(e.poses)]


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
    memory = GaitMemory.from_config(config)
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


def run_recall(config: ExperimentConfig, out_dir: str | Path = "results", *,
               threads: int | None = None, progress: Progress | None = None,
               echo: Callable[[str], None] = print) -> Path:
    from hexgait.sim.model import model_file
    from hexgait.study import plots

    e = config.experiments.recall
    started = time.perf_counter()
    with open_run(out_dir, "recall", config, model_path=model_file()) as run:
        result = recall_experiment(config, threads=threads, progress=progress)
        experiment_s = time.perf_counter() - started
        with (run.path / "similarity.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["pose", "step", "similarity", "pattern"])
            for p in range(result.similarity.shape[0]):
                for k in range(result.similarity.shape[1]):
                    w.writerow([p, k, f"{result.similarity[p, k]:.6f}",
                                result.names[result.patterns[p, k]]])
        with (run.path / "poses.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["pose", "first_full_step", "final_pattern", "fell", "unstable"])
            for p, first in enumerate(result.first_full):
                w.writerow([p, "" if first is None else first,
                            result.names[result.patterns[p, -1]], int(result.fell[p]),
                            int(result.unstable[p])])
        plots.recall_plot(result, run.path / "similarity", e.within_steps)
        reached = [f for f in result.first_full if f is not None]
        within = sum(1 for f in result.first_full if f is not None and f <= e.within_steps)
        worst = max(reached) if len(reached) == len(result.first_full) else None
        claims = [_claim(
            f"every pose reaches 100 % similarity within {e.within_steps} steps and stays there",
            within / len(result.first_full), 1.0, within == len(result.first_full),
            unit="fraction of poses", worst_first_step=worst,
            never_reached=len(result.first_full) - len(reached))]
        wall = time.perf_counter() - started
        run.update(claims=claims, physics_steps=result.physics_steps, wall_seconds=round(wall, 3),
                   experiment_seconds=round(experiment_s, 6),
                   # the batched loop alone, without writing files and figures
                   physics_steps_per_second=round(result.physics_steps
                                                  * result.similarity.shape[0] / experiment_s),
                   threads=threads or config.experiments.threads or default_threads(),
                   falls=int(result.fell.sum()), unstable=int(result.unstable.sum()))
    median = np.median([f for f in reached]) if reached else float("nan")
    echo(f"recall: {within} of {len(result.first_full)} poses at 100 % by step {e.within_steps}"
         f" (median first step {median:g}; {len(result.first_full) - len(reached)} never); "
         f"claim {'PASS' if claims[0]['pass'] else 'FAIL'}")
    echo(f"run folder: {run.path}")
    return run.path


# ---------------------------------------------------------------------------------------------
# E3 and E4: reversed touch sensors


@dataclass(frozen=True)
class Condition:
    count: int  # sensors reversed
    interval: int  # every n-th recall step

    @property
    def key(self) -> str:
        return f"k{self.count}_i{self.interval}"


def sweep_conditions(config: ExperimentConfig) -> list[tuple[str, Condition]]:
    """(mode, condition) rows: "count" for E3, "interval" for E4. The basic motion (k = 0)
    comes first: every deviation is measured against it."""
    s = config.experiments.sweep
    rows = [("count", Condition(k, 1)) for k in sorted(s.counts)]
    rows += [("interval", Condition(s.interval_count, n)) for n in s.intervals]
    return rows


def _faults(config: ExperimentConfig, c: Condition) -> TouchFaults:
    legs = config.experiments.sweep.fixed_legs
    return TouchFaults(reversed=c.count, interval_steps=c.interval,
                       legs=None if legs is None else tuple(legs[:c.count]))


def _episode_file(run_dir: Path, c: Condition) -> Path:
    return run_dir / "episodes" / f"{c.key}.npz"


def _save_condition(run_dir: Path, c: Condition, run: BatchRun, ids: list[int]) -> None:
    world = run.world
    paths = [world.path(i) for i in ids]
    n = max(len(p) for p in paths)
    padded = np.full((len(ids), n, 4), np.nan)
    for j, p in enumerate(paths):
        padded[j, : len(p)] = p
    folder = run_dir / "episodes"
    folder.mkdir(exist_ok=True)
    tmp = folder / f"{c.key}.tmp.npz"
    np.savez(tmp, paths=padded, lengths=np.array([len(p) for p in paths]),
             collided=world.collided[ids], fell=world.fell[ids],
             unstable=world.unstable[ids], min_clearance=world.min_clearance[ids])
    tmp.replace(_episode_file(run_dir, c))  # a condition is on disk whole or not at all


def _load_condition(run_dir: Path, c: Condition) -> dict[str, np.ndarray]:
    with np.load(_episode_file(run_dir, c)) as data:
        out = {k: data[k] for k in data.files}
    out["paths"] = [out["paths"][j, : out["lengths"][j]] for j in range(len(out["lengths"]))]
    return out


def sweep_rows(config: ExperimentConfig, run_dir: Path) -> list[dict[str, Any]]:
    """One row per finished condition and seed, deviations against the basic motion."""
    conditions = sweep_conditions(config)
    reference = _load_condition(run_dir, conditions[0][1])
    rows = []
    for mode, c in conditions:
        if not _episode_file(run_dir, c).exists():
            continue
        data = _load_condition(run_dir, c)
        for seed, path in enumerate(data["paths"]):
            mean, final = sample_aligned(reference["paths"][seed], path)
            rows.append({"mode": mode, "k": c.count, "interval": c.interval, "seed": seed,
                         "mean_deviation_m": round(mean, 6), "final_error_m": round(final, 6),
                         "collided": int(data["collided"][seed]), "fell": int(data["fell"][seed]),
                         "unstable": int(data["unstable"][seed]),
                         "min_clearance_m": round(float(data["min_clearance"][seed]), 6)})
    return rows


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["mode", "k", "interval", "seed", "mean_deviation_m",
                                          "final_error_m", "collided", "fell", "unstable",
                                          "min_clearance_m"])
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def sweep_claims(config: ExperimentConfig, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    threshold = config.experiments.sweep.min_rank_correlation
    claims = []
    for mode, var, sign, text in (
        ("count", "k", 1, "deviation grows with the number of reversed sensors (E3)"),
        ("interval", "interval", -1, "deviation shrinks as the reversal interval grows (E4)"),
    ):
        sel = [r for r in rows if r["mode"] == mode]
        rho = spearman(np.array([r[var] for r in sel]),
                       np.array([r["mean_deviation_m"] for r in sel])) if sel else float("nan")
        passed = bool(np.isfinite(rho) and sign * rho >= threshold)
        claims.append(_claim(text, round(rho, 4), sign * threshold, passed,
                             measure=f"Spearman rho of {var} against mean_deviation_m over "
                                     f"{len(sel)} episodes", need="rho >= threshold"
                             if sign > 0 else "rho <= threshold"))
    return claims


def run_sweep(config: ExperimentConfig, out_dir: str | Path = "results", *,
              resume: Path | None = None, threads: int | None = None,
              progress: Progress | None = None, echo: Callable[[str], None] = print) -> Path:
    """Run (or finish) the sweep; returns the run folder."""
    from hexgait.sim.model import model_file
    from hexgait.study import plots

    if resume is not None:
        manifest = read_manifest(resume)
        if manifest.get("command") != "sweep-sensor-errors":
            raise ValueError(f"--resume {resume}: not a sweep-sensor-errors run "
                             f"(command {manifest.get('command')!r})")
        if manifest.get("config") != config.model_dump(mode="json"):
            raise ValueError(f"--resume {resume}: the config differs from the one that run "
                             "started with; resume with the same config")
        if manifest.get("status") == COMPLETED:
            echo(f"{resume}: already complete")
            return Path(resume)
        context = resume_run(resume)
    else:
        context = open_run(out_dir, "sweep-sensor-errors", config, model_path=model_file())
    s = config.experiments.sweep
    memory = GaitMemory.from_config(config)
    started = time.perf_counter()
    with context as run:
        run_dir = run.path
        unique: dict[str, Condition] = {}
        for _, c in sweep_conditions(config):
            unique.setdefault(c.key, c)
        pending = [c for c in unique.values() if not _episode_file(run_dir, c).exists()]
        run.update(conditions_total=len(unique), conditions_done=len(unique) - len(pending))
        per_batch = max(1, s.batch_episodes // s.seeds)
        physics_steps = run.manifest.get("physics_steps", 0)
        for start in range(0, len(pending), per_batch):
            group = pending[start:start + per_batch]
            specs = [EpisodeSpec(seed=(config.seed, seed), faults=_faults(config, c),
                                 label=c.key) for c in group for seed in range(s.seeds)]
            batch = run_episodes(config, specs, memory,
                                 nthread=threads or config.experiments.threads or None,
                                 on_step=(lambda _s: progress(1)) if progress else None)
            for j, c in enumerate(group):
                _save_condition(run_dir, c, batch, list(range(j * s.seeds, (j + 1) * s.seeds)))
            physics_steps += batch.world.physics_steps * len(specs)
            rows = sweep_rows(config, run_dir)
            _write_rows(run_dir / "sweep.csv", rows)
            run.update(conditions_done=len(unique) - len(pending) + start + len(group),
                       physics_steps=physics_steps)
        if not pending:  # a resume with nothing left to run: the rows were never made here
            rows = sweep_rows(config, run_dir)
            _write_rows(run_dir / "sweep.csv", rows)
        claims = sweep_claims(config, rows)
        plots.sweep_plots(config, run_dir, rows, {c.key: _load_condition(run_dir, c)
                                                  for c in unique.values()},
                          sweep_conditions(config))
        run.update(claims=claims, wall_seconds=round(time.perf_counter() - started
                                                     + run.manifest.get("wall_seconds", 0), 3))
    for claim in claims:
        echo(f"claim: {claim['name']}: rho = {claim['value']:+.3f} "
             f"(threshold {claim['threshold']:+.2f}) {'PASS' if claim['pass'] else 'FAIL'}")
    collided = sum(r["collided"] for r in rows)
    echo(f"sweep: {len(rows)} episodes, {collided} collided, {sum(r['fell'] for r in rows)} fell,"
         f" {sum(r['unstable'] for r in rows)} unstable")
    echo(f"run folder: {run_dir}")
    return run_dir


def total_recall_steps(config: ExperimentConfig, command: str) -> int:
    """Recall steps a command will run (for progress bars)."""
    if command == "recall":
        return config.experiments.recall.steps
    s = config.experiments.sweep
    unique = {c.key for _, c in sweep_conditions(config)}
    batches = math.ceil(len(unique) / max(1, s.batch_episodes // s.seeds))
    return batches * config.simulation.recall_steps


# ---------------------------------------------------------------------------------------------
# hexgait check


def check_run(run_dir: str | Path) -> tuple[int, list[str]]:
    """(exit code, lines): 0 every claim holds, 1 a claim fails or the run did not complete,
    2 not a hexgait run."""
    from hexgait.runs import is_run

    run_dir = Path(run_dir)
    if not is_run(run_dir):
        return 2, [f"{run_dir}: not a hexgait run (no readable manifest.json with a command "
                   "and a status)"]
    manifest = json.loads((run_dir / "manifest.json").read_text())
    lines = []
    if manifest["status"] != COMPLETED:
        lines.append(f"{run_dir}: run status is {manifest['status']}, not COMPLETED")
    for claim in manifest.get("claims", []):
        if not claim.get("pass"):
            lines.append(f"FAIL: {claim['name']}: measured {claim['value']}, threshold "
                         f"{claim['threshold']}")
    return (1 if lines else 0), lines


__all__ = ["Run", "check_run", "run_recall", "run_sweep"]
