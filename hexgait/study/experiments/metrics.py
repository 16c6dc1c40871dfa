"""The standard metrics of an episode, a row each: what `hexgait sweep` and `hexgait
benchmark` record (docs/benchmark.md). `run_chunk` runs one chunk of a grid point as one
lockstep batch; a point with touch faults runs each seed's fault-free reference in the same
batch and reports the deviation from it. Every episode's numbers are independent of its
batch (tests/test_batch.py), so the rows are the same however the seeds are chunked."""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from functools import partial
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, config_from_mapping
from hexgait.study.engine.plan import Chunk, has_touch_faults
from hexgait.study.engine.runner import ChunkOutput
from hexgait.study.engine.table import TableSpec

#: The columns of a row, before the per-gait recall fractions (`recalls_<gait>`).
METRIC_FIELDS = ("point", "seed", "episode_s", "goal_m", "progress_m", "mean_speed_m_s",
                 "success", "reached_goal", "goal_distance_m", "time_to_goal_s", "fell",
                 "collided", "unstable",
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


def runs_of(rows: Iterable[Mapping[str, Any]], key: Callable[[Mapping[str, Any]], Hashable]
            ) -> Iterator[tuple[Hashable, list[Mapping[str, Any]]]]:
    """(key, rows) for each run of consecutive rows with the same key, holding one run at a
    time: a grid's rows in plan order come a point (a benchmark cell) after another, so a
    finish summarises a point as soon as its rows end. ValueError when a key comes back after
    its run ended (rows not in plan order), where a summary would split the point."""
    done: set[Hashable] = set()
    current: Hashable = None
    held: list[Mapping[str, Any]] = []
    for row in rows:
        k = key(row)
        if held and k != current:
            done.add(current)
            yield current, held
            held = []
        if not held:
            if k in done:
                raise ValueError(f"the rows of {k!r} are not consecutive (not in plan order)")
            current = k
        held.append(row)
    if held:
        yield current, held


def _num(value: float, digits: int = 6) -> float | None:
    """Rounded for the CSV (the same digits whatever the chunking); None when undefined."""
    value = float(value)
    return round(value, digits) if math.isfinite(value) else None


def run_chunk(chunk: Chunk, nthread: int | None = None) -> ChunkOutput:
    """Run the chunk's episodes as one batch; one row per seed (METRIC_FIELDS and the recall
    fraction of each gait). Undefined values (no turn, no goal, a baseline's similarity,
    the deviation of a fault-free point) are None."""
    from hexgait.gait.baselines import build_controller
    from hexgait.gait.paths import along_heading
    from hexgait.gait.sensors import SensorFaults, TouchFaults
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.measures.deviation import sample_aligned

    config = config_from_mapping(chunk.config, f"chunk {chunk.id}")
    faults = SensorFaults.from_config(config.sensors)
    randomize = config.randomization.in_experiments
    specs = [EpisodeSpec(seed=(config.seed, s), faults=faults, randomize=randomize)
             for s in chunk.seeds]
    faulty = has_touch_faults(config) and config.experiments.grid.fault_reference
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
    grid = config.experiments.grid
    goal = grid.goal_m
    weight = world.robot_mass * world.gravity
    rows = []
    for j, seed in enumerate(chunk.seeds):
        path = world.path(j)
        start = path[0]
        heading = start[3]
        along = along_heading(path)
        progress = float(along[-1])
        walked_s = float(path[-1, 0])  # the clock starts after settling
        fell, collided = bool(world.fell[j]), bool(world.collided[j])
        unstable = bool(world.unstable[j])
        reached = np.flatnonzero(along >= goal)
        success = reached.size > 0 and not (fell or collided or unstable)
        # the goal region: a disc around goal_point, else around the point goal_m ahead of
        # the torso's start along its start heading (where `success` measures to)
        target = (np.asarray(grid.goal_point, dtype=float) if grid.goal_point is not None
                  else start[1:3] + goal * np.array([math.cos(heading), math.sin(heading)]))
        closest = float(np.linalg.norm(path[:, 1:3] - target, axis=1).min())
        in_goal = closest <= grid.goal_radius_m and not (fell or collided or unstable)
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
               "success": int(success), "reached_goal": int(in_goal),
               "goal_distance_m": _num(closest),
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
    return ChunkOutput(rows)


def grid_table(file: str, chunks: Sequence[Chunk], label_keys: Sequence[str]) -> TableSpec:
    """The table of a grid experiment: the point's labels, the chunk, then the metrics;
    written in point and seed order."""
    return TableSpec(file, (*label_keys, "chunk", *row_fields(c.config for c in chunks)),
                     text=tuple(label_keys), order=("point", "seed"))


def grid_prefix(labels: Sequence[Mapping[str, str]]) -> Callable[[Chunk], dict[str, Any]]:
    """The columns before a grid chunk's rows: its point's labels and the chunk id."""
    return lambda chunk: {**(labels[chunk.point] if labels else {}), "chunk": chunk.id}


def chunk_runner(threads: int | None) -> Callable[[Chunk], ChunkOutput]:
    """`run_chunk` with the thread count (picklable, for a Dask worker)."""
    return partial(run_chunk, nthread=threads) if threads else run_chunk


def check_world(config: ExperimentConfig) -> None:
    """What only building a point's world shows (an unreadable or hostile height map, too
    many samples or boxes), as a ConfigError: every grid point passes it before a run."""
    from hexgait.sim.worlds import world_obstacles

    # an obstacle field whose boxes do not fit
    world_obstacles(config.world, config.start, config.seed, config.experiments.grid)
    if config.world.terrain.kind == "flat":
        return
    from hexgait.sim.model import robot_scale
    from hexgait.sim.terrain import generate

    generate(config.world.terrain, config.start, config.seed, robot_scale())
