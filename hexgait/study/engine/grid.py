"""A grid of configs run as chunks of episodes, one row per episode: the engine of
`hexgait benchmark` (docs/benchmark.md).

A grid point is a dict of dotted-key overrides of a base config (`config.with_overrides`);
every point is validated before anything runs. `plan_chunks` cuts each point's seeds into
`Chunk`s: plain, picklable data (the point's config as JSON, its seeds), so that a chunk can
be shipped to another process or machine and rebuilt there. `run_chunk` runs one chunk as one
lockstep batch (one model) and returns one row of standard metrics per episode; a point with
touch faults runs each seed's fault-free reference in the same batch and reports the
deviation from it. Every episode's numbers are independent of its batch
(tests/test_batch.py), so the rows are the same however the seeds are chunked.

The executor is a `(chunks, fn)` callable yielding (chunk, rows) as chunks finish:
`execute_local` here, or `executors.bind("dask", ...)` for a Dask cluster (docs/cluster.md).
`run_grid` appends each finished chunk's rows to a CSV in the run folder (flushed and
fsynced) and then records the chunk id in the manifest, so an interrupted run resumes
from its finished chunks."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import (
    MAX_PHYSICS_STEPS,
    ExperimentConfig,
    config_from_mapping,
    episode_seconds,
    with_overrides,
)
from hexgait.reading import ConfigError
from hexgait.runs import Run, RunFolderError, atomic_write, create_exclusive

#: A grid point: dotted config keys and their values.
Point = Mapping[str, Any]
Rows = list[dict[str, Any]]
Executor = Callable[[Sequence["Chunk"], Callable[["Chunk"], Rows]],
                    Iterable[tuple["Chunk", Rows]]]


@dataclass(frozen=True)
class Chunk:
    """Episodes of one grid point, one batch: plain data only (picklable, JSON-able)."""

    id: int
    point: int  # index into the grid's points
    config: dict[str, Any]  # the point's config, `model_dump(mode="json")`
    seeds: tuple[int, ...]  # episode seeds: EpisodeSpec(seed=(config["seed"], s))

    def as_json(self) -> dict[str, Any]:
        return {"id": self.id, "point": self.point, "config": self.config,
                "seeds": list(self.seeds)}


def point_config(base: ExperimentConfig, point: Point, source: str) -> ExperimentConfig:
    """The base config with the point's overrides, validated; ConfigError of one line
    (the first problem, and how many more) naming `source`."""
    try:
        return with_overrides(base, dict(point), source)
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None


def first_problem(exc: ConfigError) -> str:
    more = len(exc.problems) - 1
    first = exc.problems[0] if exc.problems else str(exc)
    return first + (f" ({more} more problem(s))" if more > 0 else "")


def has_touch_faults(config: ExperimentConfig) -> bool:
    return config.sensors.touch_faults.reversed > 0


def episodes_per_seed(config: ExperimentConfig) -> int:
    """Episodes a seed costs: 2 with touch faults (the fault-free reference runs beside it)."""
    return 2 if has_touch_faults(config) else 1


def plan_chunks(base: ExperimentConfig, points: Sequence[Point], seeds: int | Sequence[int],
                chunk_size: int, *, source: str = "grid",
                labels: Sequence[str] | None = None) -> list[Chunk]:
    """Every point validated, then cut into chunks of at most `chunk_size` seeds (`seeds`: a
    count, 0..n-1, or the seeds themselves). ConfigError (one line) for a bad point or a grid
    whose physics work, summed over its episodes, passes config.MAX_PHYSICS_STEPS.
    `labels`: a name per point for the messages (default "point i")."""
    seed_list = list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]
    if not seed_list or len(set(seed_list)) != len(seed_list):
        raise ConfigError([f"{source}: seeds: need at least one, all different; got "
                           f"{seed_list[:10]}"])
    if chunk_size < 1:
        raise ConfigError([f"{source}: chunk_size: must be at least 1, got {chunk_size}"])
    names = list(labels) if labels is not None else [f"point {i}" for i in range(len(points))]
    configs = [point_config(base, p, f"{source}: {names[i]}") for i, p in enumerate(points)]
    steps = sum(len(seed_list) * episodes_per_seed(c)
                * episode_seconds(c.simulation, c.simulation.recall_steps)
                / c.simulation.timestep_s for c in configs)
    if steps > MAX_PHYSICS_STEPS:
        raise ConfigError([f"{source}: the grid would take {steps:.3g} physics steps "
                           f"({len(configs)} points x {len(seed_list)} seeds); at most "
                           f"{MAX_PHYSICS_STEPS:.0e} are allowed"])
    chunks: list[Chunk] = []
    for i, config in enumerate(configs):
        dump = config.model_dump(mode="json")
        for j in range(0, len(seed_list), chunk_size):
            chunks.append(Chunk(len(chunks), i, dump, tuple(seed_list[j:j + chunk_size])))
    return chunks


def plan_sha256(chunks: Sequence[Chunk]) -> str:
    """A digest of the plan: a resumed run must have the same chunks."""
    text = json.dumps([c.as_json() for c in chunks], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


# ---------------------------------------------------------------------------------------------
# One chunk

#: The columns of a row, before the per-gait recall fractions (`recalls_<gait>`).
METRIC_FIELDS = ("point", "seed", "episode_s", "goal_m", "progress_m", "mean_speed_m_s",
                 "success", "time_to_goal_s", "fell", "collided", "unstable",
                 "heading_drift_deg", "first_turn_recall", "mean_similarity",
                 "cost_of_transport", "work_j", "deviation_m")


def recall_field(gait: str) -> str:
    return f"recalls_{gait}"


def row_fields(configs: Iterable[Mapping[str, Any]]) -> list[str]:
    """METRIC_FIELDS and a recall column for every gait of the (JSON) configs, in order."""
    gaits: dict[str, None] = {}
    for c in configs:
        for g in c["gaits"]:
            gaits.setdefault(g["name"], None)
    return [*METRIC_FIELDS, *(recall_field(g) for g in gaits)]


def _num(value: float, digits: int = 6) -> float | None:
    """Rounded for the CSV (the same digits whatever the chunking); None when undefined."""
    value = float(value)
    return round(value, digits) if math.isfinite(value) else None


def run_chunk(chunk: Chunk, nthread: int | None = None) -> Rows:
    """Run the chunk's episodes as one batch; one row per seed (METRIC_FIELDS and the recall
    fraction of each gait). Undefined values (no turn, no goal, a baseline's similarity,
    the deviation of a fault-free point) are None."""
    from hexgait.gait.baselines import build_controller
    from hexgait.gait.sensors import SensorFaults, TouchFaults
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.measures.deviation import sample_aligned

    config = config_from_mapping(chunk.config, f"chunk {chunk.id}")
    faults = SensorFaults.from_config(config.sensors)
    randomize = config.randomization.in_experiments
    specs = [EpisodeSpec(seed=(config.seed, s), faults=faults, randomize=randomize)
             for s in chunk.seeds]
    faulty = has_touch_faults(config)
    if faulty:  # the same seeds without touch faults, in the same batch
        clean = SensorFaults(TouchFaults(), faults.distance)
        specs += [EpisodeSpec(seed=(config.seed, s), faults=clean, randomize=randomize,
                              label="reference") for s in chunk.seeds]
    memory = build_controller(config)
    run = run_episodes(config, specs, memory,
                       nthread=nthread or config.experiments.threads or None)
    world = run.world
    gaits = [g.name for g in config.gaits]
    turning = memory.turning
    n_patterns = sum(len(g.patterns) for g in config.gaits)
    gait_of = np.array([gaits.index(memory.gait_name(k)) for k in range(n_patterns)])
    is_turning = np.array([gaits[g] in turning for g in gait_of])
    patterns = np.array([s.patterns for s in run.steps]).reshape(len(run.steps), -1)
    similarity = np.array([s.similarity for s in run.steps], dtype=float
                          ).reshape(len(run.steps), -1)
    active = np.array([s.active for s in run.steps], dtype=bool).reshape(len(run.steps), -1)
    sim = config.simulation
    limit = sim.recall_steps * sim.phase_s
    goal = config.experiments.grid.goal_m
    weight = world.robot_mass * world.gravity
    rows = []
    for j, seed in enumerate(chunk.seeds):
        path = world.path(j)
        start = path[0]
        heading = start[3]
        along = (path[:, 1:3] - start[1:3]) @ np.array([math.cos(heading), math.sin(heading)])
        progress = float(along[-1])
        walked_s = float(path[-1, 0])  # the clock starts after settling
        fell, collided = bool(world.fell[j]), bool(world.collided[j])
        unstable = bool(world.unstable[j])
        reached = np.flatnonzero(along >= goal)
        success = reached.size > 0 and not (fell or collided or unstable)
        drift = math.degrees(math.remainder(path[-1, 3] - heading, 2 * math.pi))
        live = active[:, j]
        picked = patterns[live, j]
        turns = np.flatnonzero(is_turning[picked]) if picked.size else np.array([], int)
        sims = similarity[live, j]
        sims = sims[np.isfinite(sims)]
        work = float(world.work_j[j])
        deviation = None
        if faulty:
            deviation = _num(sample_aligned(world.path(len(chunk.seeds) + j), path)[0])
        row = {"point": chunk.point, "seed": seed, "episode_s": _num(limit),
               "goal_m": _num(goal), "progress_m": _num(progress),
               "mean_speed_m_s": _num(progress / walked_s) if walked_s > 0 else None,
               "success": int(success),
               "time_to_goal_s": _num(path[reached[0], 0]) if success else None,
               "fell": int(fell), "collided": int(collided), "unstable": int(unstable),
               "heading_drift_deg": _num(drift, 3),
               # the recall index of the episode's first turning-gait recall
               "first_turn_recall": int(np.flatnonzero(live)[turns[0]]) if turns.size else None,
               "mean_similarity": _num(sims.mean()) if sims.size else None,
               "cost_of_transport": _num(work / (weight * progress)) if progress > 0 else None,
               "work_j": _num(work, 4), "deviation_m": deviation}
        counts = np.bincount(gait_of[picked], minlength=len(gaits))
        for g, name in enumerate(gaits):
            row[recall_field(name)] = _num(counts[g] / picked.size) if picked.size else None
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------
# Executing and recording


def execute_local(chunks: Sequence[Chunk], fn: Callable[[Chunk], Rows]
                  ) -> Iterator[tuple[Chunk, Rows]]:
    """Run the chunks here, one after another (each batch uses every thread it is given),
    yielding each with its rows as it finishes: `executors.execute`'s local executor."""
    from hexgait.study.engine.executors import execute

    return execute(chunks, fn)


GRID_KEY = "grid"  # the manifest's record of the plan and the finished chunks


def _cell(value: Any) -> Any:
    return "" if value is None else value


def _parse(value: str, text: bool = False) -> Any:
    if text:
        return value
    if value == "":
        return None
    try:
        return int(value)
    except ValueError:
        pass
    try:
        return float(value)
    except ValueError:
        return value


def read_rows(path: Path, fields: Sequence[str], text: Sequence[str] = ()) -> Rows:
    """The CSV's rows, typed (int, float, None for empty; the `text` columns as written);
    RunFolderError when its header is not `fields`. A row of the wrong width (a torn last
    line) is left out."""
    from hexgait.runs import read_regular

    try:
        content = read_regular(path).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path}: cannot be read ({type(exc).__name__})") from None
    reader = csv.reader(content.splitlines())
    header = next(reader, None)
    if header != list(fields):
        raise RunFolderError(f"{path}: its columns are not the grid's")
    return [{k: _parse(v, k in text) for k, v in zip(fields, line, strict=True)}
            for line in reader if len(line) == len(fields)]


@dataclass
class GridResult:
    rows: Rows  # every episode's row, ordered by point, then seed
    ran: int  # chunks run by this call (the others were finished before a resume)


def run_grid(run: Run, chunks: Sequence[Chunk], *, data_file: str,
             labels: Sequence[Mapping[str, str]] = (), resume: bool = False,
             executor: Executor = execute_local, fn: Callable[[Chunk], Rows] = run_chunk,
             on_chunk: Callable[[Chunk, Rows], None] | None = None,
             echo: Callable[[str], None] = print) -> GridResult:
    """Run the chunks not yet finished in the run folder. Each chunk's rows (its point's
    `labels` first, then `chunk`, then the metrics) are appended to `data_file` and made
    durable before the chunk is recorded as finished in the manifest. With `resume`, the plan
    must be the one the run started with; rows of chunks not recorded as finished (an
    interruption between the two writes, a torn line) are dropped and those chunks run
    again."""
    label_keys = list(labels[0]) if labels else []
    fields = [*label_keys, "chunk", *row_fields(c.config for c in chunks)]
    path = run.path / data_file
    digest = plan_sha256(chunks)
    done: set[int] = set()
    if resume:
        record = run.manifest.get(GRID_KEY)
        if not isinstance(record, dict) or record.get("plan_sha256") != digest:
            raise RunFolderError(f"{run.path}: the grid differs from the one this run started "
                                 "with; resume with the same suite and options")
        sizes = {c.id: len(c.seeds) for c in chunks}
        recorded = {int(i) for i in record.get("chunks_done", []) if i in sizes}
        rows = read_rows(path, fields, label_keys) if path.exists() else []
        count: dict[int, int] = {}
        for r in rows:
            count[r["chunk"]] = count.get(r["chunk"], 0) + 1
        done = {i for i in recorded if count.get(i) == sizes[i]}
        kept = [r for r in rows if r["chunk"] in done]
        if len(kept) != len(rows):
            echo(f"resume: {data_file}: {len(rows) - len(kept)} row(s) of unfinished chunks "
                 "dropped; those chunks run again")
        with atomic_write(path, newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields)
            writer.writeheader()
            writer.writerows({k: _cell(v) for k, v in r.items()} for r in kept)
    else:
        with create_exclusive(path) as handle:
            csv.writer(handle).writerow(fields)
            handle.flush()
            os.fsync(handle.fileno())
    pending = [c for c in chunks if c.id not in done]
    run.update(**{GRID_KEY: {"plan_sha256": digest, "chunks_total": len(chunks),
                             "chunks_done": sorted(done), "data_file": data_file}})
    if on_chunk is not None:
        for c in chunks:
            if c.id in done:
                on_chunk(c, [])
    ran = 0
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0))
    with os.fdopen(fd, "a", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        for chunk, rows in executor(pending, fn):
            names = dict(labels[chunk.point]) if labels else {}
            writer.writerows({**names, "chunk": chunk.id, **{k: _cell(v) for k, v in r.items()}}
                             for r in rows)
            handle.flush()
            os.fsync(handle.fileno())  # the rows are on disk before the chunk counts as done
            done.add(chunk.id)
            ran += 1
            run.update(**{GRID_KEY: {**run.manifest[GRID_KEY], "chunks_done": sorted(done)}})
            if on_chunk is not None:
                on_chunk(chunk, rows)
    rows = sorted(read_rows(path, fields, label_keys), key=lambda r: (r["point"], r["seed"]))
    if len(done) == len(chunks):
        # chunks arrive in any order (a cluster, a resume): the finished file is written in
        # plan order, so the same grid gives the same file whichever executor ran it
        with atomic_write(path, newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields)
            writer.writeheader()
            writer.writerows({k: _cell(v) for k, v in r.items()} for r in rows)
    return GridResult(rows, ran)
