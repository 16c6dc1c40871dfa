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
import io
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ConfigError, ExperimentConfig, config_from_mapping
from hexgait.gait.memory import GaitMemory
from hexgait.gait.sensors import TouchFaults
from hexgait.names import JOINTS
from hexgait.runs import (
    COMPLETED,
    MANIFEST,
    Run,
    RunFolderError,
    atomic_write,
    file_record,
    open_run,
    read_manifest,
    read_regular,
    resume_run,
    run_subdir,
    verify_folder,
)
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


def recall_claims(config: ExperimentConfig, first_full: list[int | None]
                  ) -> list[dict[str, Any]]:
    """The E1 claim from each pose's first step at 100 % (`first_full_step`)."""
    within_steps = config.experiments.recall.within_steps
    reached = [f for f in first_full if f is not None]
    within = sum(1 for f in reached if f <= within_steps)
    worst = max(reached) if reached and len(reached) == len(first_full) else None
    return [_claim(
        f"every pose reaches 100 % similarity within {within_steps} steps and stays there",
        within / len(first_full), 1.0, within == len(first_full),
        unit="fraction of poses", worst_first_step=worst,
        never_reached=len(first_full) - len(reached))]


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


EPISODES = "episodes"
SWEEP_FIELDS = ("mode", "k", "interval", "seed", "mean_deviation_m", "final_error_m", "collided",
                "fell", "unstable", "min_clearance_m")
_EPISODE_ARRAYS = ("paths", "lengths", "collided", "fell", "unstable", "min_clearance")


def _episode_file(run_dir: Path, c: Condition) -> Path:
    return run_dir / EPISODES / f"{c.key}.npz"


def _episode_rel(c: Condition) -> str:
    return f"{EPISODES}/{c.key}.npz"


def _save_condition(run_dir: Path, c: Condition, run: BatchRun, ids: list[int]
                    ) -> dict[str, Any]:
    """Write the condition's episodes whole (or not at all); returns the file's record."""
    world = run.world
    paths = [world.path(i) for i in ids]
    n = max(len(p) for p in paths)
    padded = np.full((len(ids), n, 4), np.nan)
    for j, p in enumerate(paths):
        padded[j, : len(p)] = p
    run_subdir(run_dir, EPISODES)
    target = _episode_file(run_dir, c)
    with atomic_write(target, "wb") as handle:  # a condition is on disk whole or not at all
        np.savez(handle, paths=padded, lengths=np.array([len(p) for p in paths]),
                 collided=world.collided[ids], fell=world.fell[ids],
                 unstable=world.unstable[ids], min_clearance=world.min_clearance[ids])
    return file_record(target)


def _load_condition(run_dir: Path, c: Condition, seeds: int | None = None
                    ) -> dict[str, np.ndarray]:
    """The condition's episodes; ValueError (one line) when the file is not a whole condition
    of `seeds` episodes."""
    path = _episode_file(run_dir, c)
    try:
        with np.load(io.BytesIO(read_regular(path)), allow_pickle=False) as data:
            out = {k: data[k] for k in _EPISODE_ARRAYS}
    except Exception as exc:  # zipfile, numpy and OS errors alike: the file is unusable
        raise ValueError(f"{path}: cannot be read ({type(exc).__name__}: "
                         f"{_one_line(str(exc))})") from None
    lengths, paths = out["lengths"], out["paths"]
    n = len(lengths)
    if (paths.ndim != 3 or paths.shape[0] != n or paths.shape[2] != 4
            or lengths.ndim != 1 or not np.issubdtype(lengths.dtype, np.integer)
            or (n and (lengths.min() < 0 or lengths.max() > paths.shape[1]))
            or any(out[k].shape != (n,) for k in _EPISODE_ARRAYS[2:])
            or (seeds is not None and n != seeds)):
        raise ValueError(f"{path}: not a whole condition"
                         + (f" of {seeds} episodes" if seeds is not None else ""))
    out["paths"] = [paths[j, : lengths[j]] for j in range(n)]
    return out


def sweep_rows(config: ExperimentConfig, run_dir: Path) -> list[dict[str, Any]]:
    """One row per finished condition and seed, deviations against the basic motion."""
    conditions = sweep_conditions(config)
    seeds = config.experiments.sweep.seeds
    reference = _load_condition(run_dir, conditions[0][1], seeds)
    rows = []
    for mode, c in conditions:
        if not _episode_file(run_dir, c).exists():
            continue
        data = _load_condition(run_dir, c, seeds)
        for seed, path in enumerate(data["paths"]):
            mean, final = sample_aligned(reference["paths"][seed], path)
            rows.append({"mode": mode, "k": c.count, "interval": c.interval, "seed": seed,
                         "mean_deviation_m": round(mean, 6), "final_error_m": round(final, 6),
                         "collided": int(data["collided"][seed]), "fell": int(data["fell"][seed]),
                         "unstable": int(data["unstable"][seed]),
                         "min_clearance_m": round(float(data["min_clearance"][seed]), 6)})
    return rows


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    with atomic_write(path, newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(SWEEP_FIELDS))
        w.writeheader()
        w.writerows(rows)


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


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def manifest_config(manifest: dict[str, Any], source: str) -> ExperimentConfig:
    """The config a run was made with, or RunFolderError (one line)."""
    data = manifest.get("config")
    if not isinstance(data, dict):
        raise RunFolderError(f"{source}: 'config' is missing or not a mapping")
    try:
        return config_from_mapping(data, source)
    except ConfigError as exc:
        more = len(exc.problems) - 1
        first = _one_line(exc.problems[0] if exc.problems else str(exc))
        raise RunFolderError(f"{first} (the run's config is not valid"
                             + (f"; {more} more problem(s))" if more > 0 else ")")) from None


def sweep_resume_config(run_dir: str | Path) -> ExperimentConfig:
    """The config of the sweep run in `run_dir` (for `--resume` without a config)."""
    return manifest_config(read_manifest(run_dir), str(Path(run_dir) / MANIFEST))


def _number(manifest: dict[str, Any], key: str, source: str) -> float:
    value = manifest.get(key, 0)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RunFolderError(f"{source}: '{key}' is not a number: {_one_line(repr(value), 60)}")
    return value


def _verify_episodes(run: Run, unique: dict[str, Condition], seeds: int) -> list[str]:
    """On resume: keep an episode file only when its SHA-256 is the one the manifest recorded
    when the condition finished and it loads as a whole condition; remove the others (they
    are run again). Returns one line per removed file."""
    recorded = run.manifest.get("episodes")
    recorded = recorded if isinstance(recorded, dict) else {}
    notes = []
    for c in unique.values():
        path = _episode_file(run.path, c)
        if not path.exists():
            continue
        reason = None
        if recorded.get(c.key) is None:
            reason = "no SHA-256 recorded for it in the manifest"
        else:
            try:
                if file_record(path) != recorded[c.key]:
                    reason = "its SHA-256 differs from the one recorded when it was written"
                else:
                    _load_condition(run.path, c, seeds)
            except (OSError, ValueError) as exc:
                reason = _one_line(str(exc))
        if reason is not None:
            path.unlink()
            recorded.pop(c.key, None)
            notes.append(f"{_episode_rel(c)}: {reason}; running the condition again")
    run.update(episodes=recorded)
    return notes


def run_sweep(config: ExperimentConfig, out_dir: str | Path = "results", *,
              resume: Path | None = None, threads: int | None = None,
              progress: Progress | None = None, echo: Callable[[str], None] = print) -> Path:
    """Run (or finish) the sweep; returns the run folder."""
    from hexgait.sim.model import model_file
    from hexgait.study import plots

    if resume is not None:
        source = str(Path(resume) / MANIFEST)
        manifest = read_manifest(resume)
        if manifest.get("command") != "sweep-sensor-errors":
            raise RunFolderError(f"--resume {resume}: not a sweep-sensor-errors run "
                                 f"(command {_one_line(repr(manifest.get('command')), 60)})")
        if manifest.get("config") != config.model_dump(mode="json"):
            manifest_config(manifest, source)  # an invalid recorded config says so first
            raise RunFolderError(f"--resume {resume}: the config differs from the one that run "
                                 "started with; resume with the same config")
        if manifest.get("status") == COMPLETED:
            echo(f"{resume}: already complete")
            return Path(resume)
        for key in ("physics_steps", "wall_seconds"):
            _number(manifest, key, source)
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
        if resume is not None:
            for note in _verify_episodes(run, unique, s.seeds):
                echo(f"resume: {note}")
        recorded: dict[str, Any] = dict(run.manifest.get("episodes") or {})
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
                recorded[c.key] = _save_condition(run_dir, c, batch,
                                                  list(range(j * s.seeds, (j + 1) * s.seeds)))
            physics_steps += batch.world.physics_steps * len(specs)
            rows = sweep_rows(config, run_dir)
            _write_rows(run_dir / "sweep.csv", rows)
            run.update(conditions_done=len(unique) - len(pending) + start + len(group),
                       physics_steps=physics_steps, episodes=recorded)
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

#: The file each command's claims are recomputed from; a command not listed makes no claims.
CLAIMS_FROM = {"recall": "similarity.csv", "sweep-sensor-errors": "sweep.csv"}


class _DataError(ValueError):
    """A data file whose content cannot give the claims (one line)."""


def _csv_rows(run_dir: Path, name: str, fields: tuple[str, ...]) -> list[dict[str, str]]:
    try:
        text = read_regular(run_dir / name).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise _DataError(f"{name}: cannot be read ({_one_line(str(exc), 80)})") from None
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        if tuple(reader.fieldnames or ()) != fields:
            raise _DataError(f"{name}: the header is not {','.join(fields)}")
        rows = list(reader)
    except csv.Error as exc:
        raise _DataError(f"{name}: not CSV ({_one_line(str(exc), 80)})") from None
    for line, row in enumerate(rows, start=2):
        if None in row or any(v is None for v in row.values()):
            raise _DataError(f"{name}: line {line}: not {len(fields)} columns")
    return rows


def _typed(name: str, line: int, value: str, kind: type) -> Any:
    try:
        return kind(value)
    except ValueError:
        raise _DataError(f"{name}: line {line}: {value!r} is not {kind.__name__}") from None


def recall_claims_from_csv(config: ExperimentConfig, run_dir: Path) -> list[dict[str, Any]]:
    """The E1 claim recomputed from similarity.csv (a row per pose and step)."""
    e = config.experiments.recall
    name = "similarity.csv"
    rows = _csv_rows(run_dir, name, ("pose", "step", "similarity", "pattern"))
    sim = np.full((e.poses, e.steps), np.nan)
    for line, row in enumerate(rows, start=2):
        pose, step = _typed(name, line, row["pose"], int), _typed(name, line, row["step"], int)
        value = _typed(name, line, row["similarity"], float)
        if not (0 <= pose < e.poses and 0 <= step < e.steps) or not np.isnan(sim[pose, step]):
            raise _DataError(f"{name}: line {line}: pose {pose}, step {step} is outside the "
                             f"{e.poses} poses x {e.steps} steps of the config or repeated")
        if not math.isfinite(value):
            raise _DataError(f"{name}: line {line}: similarity {row['similarity']!r}")
        sim[pose, step] = value
    if np.isnan(sim).any():
        raise _DataError(f"{name}: {int(np.isnan(sim).sum())} of the {e.poses} poses x "
                         f"{e.steps} steps of the config are missing")
    return recall_claims(config, [first_full_step(row) for row in sim])


def sweep_claims_from_csv(config: ExperimentConfig, run_dir: Path) -> list[dict[str, Any]]:
    """The E3 and E4 claims recomputed from sweep.csv, after checking that sweep.csv holds
    exactly the rows recomputed from episodes/*.npz (every condition and seed)."""
    name = "sweep.csv"
    kinds = {"mode": str, "k": int, "interval": int, "seed": int, "collided": int, "fell": int,
             "unstable": int}
    rows = [{key: _typed(name, line, row[key], kinds.get(key, float)) for key in SWEEP_FIELDS}
            for line, row in enumerate(_csv_rows(run_dir, name, SWEEP_FIELDS), start=2)]
    try:
        expected = sweep_rows(config, run_dir)
    except ValueError as exc:
        raise _DataError(_one_line(str(exc).replace(f"{run_dir}/", ""))) from None
    want = {(m, c.count, c.interval, seed) for m, c in sweep_conditions(config)
            for seed in range(config.experiments.sweep.seeds)}
    have = {(r["mode"], r["k"], r["interval"], r["seed"]) for r in expected}
    if have != want:
        raise _DataError(f"{EPISODES}/: {len(want - have)} of the config's "
                         f"{len(want)} episodes are missing")
    if len(rows) != len(expected):
        raise _DataError(f"{name}: {len(rows)} rows, the episodes give {len(expected)}")
    for line, (got, made) in enumerate(zip(rows, expected, strict=True), start=2):
        if any(not _same(got[k], made[k]) for k in SWEEP_FIELDS):
            raise _DataError(f"{name}: line {line} differs from the row recomputed from "
                             f"{EPISODES}/k{made['k']}_i{made['interval']}.npz")
    return sweep_claims(config, rows)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return type(a) is type(b) and a == b


def _recorded_claims(manifest: dict[str, Any], source: str) -> dict[str, dict[str, Any]]:
    claims = manifest.get("claims")
    if not isinstance(claims, list):
        raise RunFolderError(f"{source}: 'claims' is missing or not a list")
    out: dict[str, dict[str, Any]] = {}
    for i, claim in enumerate(claims):
        ok = (isinstance(claim, dict) and isinstance(claim.get("name"), str)
              and isinstance(claim.get("pass"), bool)
              and all(isinstance(claim.get(k), int | float) and not isinstance(claim.get(k), bool)
                      for k in ("value", "threshold")))
        if not ok:
            raise RunFolderError(f"{source}: claims[{i}] is not a claim (a name, a numeric value "
                                 "and threshold, a true/false pass)")
        if claim["name"] in out:
            raise RunFolderError(f"{source}: claims[{i}] repeats {claim['name']!r}")
        out[claim["name"]] = claim
    return out


def _compare_claims(recorded: dict[str, dict[str, Any]], recomputed: list[dict[str, Any]],
                    data_file: str) -> list[str]:
    lines = []
    verdict = {True: "PASS", False: "FAIL"}
    for claim in recomputed:
        name = claim["name"]
        mine = recorded.get(name)
        if not claim["pass"]:
            lines.append(f"FAIL: {name}: measured {claim['value']}, threshold "
                         f"{claim['threshold']} (recomputed from {data_file})")
        if mine is None:
            lines.append(f"FAIL: {name}: missing from the manifest's claims")
            continue
        if mine["pass"] is not claim["pass"]:
            lines.append(f"FAIL: {name}: the manifest says {verdict[mine['pass']]}, "
                         f"{data_file} gives {verdict[claim['pass']]} (value {claim['value']})")
            continue
        for key, value in claim.items():
            if key not in mine or not _same(mine[key], value):
                lines.append(f"FAIL: {name}: the manifest's {key} is "
                             f"{_one_line(repr(mine.get(key)), 60)}, {data_file} gives "
                             f"{value!r}")
                break
    names = {c["name"] for c in recomputed}
    lines += [f"FAIL: {_one_line(name, 100)}: a claim in the manifest that this command does "
              "not make" for name in recorded if name not in names]
    return lines


def check_run(run_dir: str | Path) -> tuple[int, list[str]]:
    """(exit code, lines): 0 everything verified (every file as recorded, every claim of the
    command recomputed from its data file, agreeing with the manifest, and holding); 1 a claim
    or a file fails, or the run did not complete (then one line); 2 not a hexgait run or a
    malformed manifest (one line). Never raises."""
    run_dir = Path(run_dir)
    try:
        return _check(run_dir)
    except RunFolderError as exc:
        return 2, [_one_line(str(exc), 400)]
    except Exception as exc:  # pragma: no cover - a last line of defence: never a traceback
        return 2, [f"{run_dir}: cannot be checked ({type(exc).__name__}: "
                   f"{_one_line(str(exc), 120)})"]


def _check(run_dir: Path) -> tuple[int, list[str]]:
    manifest = read_manifest(run_dir)
    source = str(run_dir / MANIFEST)
    if manifest["status"] != COMPLETED:
        return 1, [f"{run_dir}: run status is {_one_line(manifest['status'], 40)}, not "
                   f"{COMPLETED}"]
    command = manifest["command"]
    file_lines, bad = verify_folder(run_dir, manifest)
    lines: list[str] = []
    data_file = CLAIMS_FROM.get(command)
    if data_file is None:
        if manifest.get("claims") not in (None, []):
            lines.append(f"FAIL: {source}: lists claims, but {_one_line(command, 40)} makes none "
                         "that check can recompute")
        return (1 if lines + file_lines else 0), lines + file_lines
    config = manifest_config(manifest, source)
    recorded = _recorded_claims(manifest, source)
    needs = {data_file} | ({_episode_rel(c) for _, c in sweep_conditions(config)}
                           if command == "sweep-sensor-errors" else set())
    broken = sorted(needs & bad)
    if broken:
        lines.append(f"FAIL: claims not recomputed: {', '.join(broken[:3])} "
                     f"{'is' if len(broken) == 1 else 'are'} not as the run wrote "
                     f"{'it' if len(broken) == 1 else 'them'}")
    else:
        try:
            recomputed = (recall_claims_from_csv if command == "recall"
                          else sweep_claims_from_csv)(config, run_dir)
        except _DataError as exc:
            lines.append(f"FAIL: claims not recomputed: {exc}")
        else:
            lines += _compare_claims(recorded, recomputed, data_file)
    lines += file_lines
    return (1 if lines else 0), lines


__all__ = ["Run", "check_run", "run_recall", "run_sweep"]
