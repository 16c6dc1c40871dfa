"""A plan: the chunks of episodes an experiment runs. A chunk is plain, picklable data (the
config it runs as JSON, the episode seeds, the points it covers), so that it can be shipped
to another process or machine and rebuilt there (`executors`), and its digest says whether a
resumed run has the plan it started with.

`plan_chunks` makes the plan of a grid of override points (`hexgait sweep`, `hexgait
benchmark`): every point validated first, then each point's seeds cut into chunks."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hexgait.config import MAX_PHYSICS_STEPS, ExperimentConfig, episode_seconds, with_overrides
from hexgait.reading import ConfigError

MAX_SEEDS = 10_000
#: A grid point: dotted config keys and their values.
Point = Mapping[str, Any]


@dataclass(frozen=True)
class Chunk:
    """Episodes run as one lockstep batch: plain data only (picklable, JSON-able). What a
    point is belongs to the experiment: a grid point (`hexgait sweep`, `benchmark`), a fault
    condition (`sweep-sensor-errors`, several per chunk), the one setting of `recall`."""

    id: int
    point: int  # the first (for grids: the only) point the chunk covers
    config: dict[str, Any]  # the config the chunk runs, `model_dump(mode="json")`
    seeds: tuple[int, ...]  # episode seeds: EpisodeSpec(seed=(config["seed"], s))
    points: tuple[int, ...] = ()  # every point it covers, when more than `point`

    @property
    def covers(self) -> tuple[int, ...]:
        return self.points or (self.point,)

    @property
    def episodes(self) -> int:
        return len(self.covers) * len(self.seeds)

    def as_json(self) -> dict[str, Any]:
        out = {"id": self.id, "point": self.point, "config": self.config,
               "seeds": list(self.seeds)}
        if self.points:
            out["points"] = list(self.points)
        return out


def plan_sha256(chunks: Sequence[Chunk]) -> str:
    """A digest of the plan: a resumed run must have the same chunks."""
    text = json.dumps([c.as_json() for c in chunks], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def first_problem(exc: ConfigError) -> str:
    more = len(exc.problems) - 1
    first = exc.problems[0] if exc.problems else str(exc)
    return first + (f" ({more} more problem(s))" if more > 0 else "")


def point_config(base: ExperimentConfig, point: Point, source: str) -> ExperimentConfig:
    """The base config with the point's overrides, validated; ConfigError of one line
    (the first problem, and how many more) naming `source`."""
    try:
        return with_overrides(base, dict(point), source)
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None


def has_touch_faults(config: ExperimentConfig) -> bool:
    return config.sensors.touch_faults.reversed > 0


def episodes_per_seed(config: ExperimentConfig) -> int:
    """Episodes a seed costs in a grid: 2 with touch faults (the fault-free reference runs
    beside it, `experiments.metrics.run_chunk`) unless experiments.grid.fault_reference is
    false."""
    return 2 if has_touch_faults(config) and config.experiments.grid.fault_reference else 1


def physics_steps(config: ExperimentConfig, episodes: int) -> float:
    """The physics steps `episodes` episodes of the config take."""
    sim = config.simulation
    return episodes * episode_seconds(sim, sim.recall_steps) / sim.timestep_s


def plan_chunks(base: ExperimentConfig, points: Sequence[Point], seeds: int | Sequence[int],
                chunk_size: int, *, source: str = "grid",
                labels: Sequence[str] | None = None,
                check: Callable[[ExperimentConfig], None] | None = None) -> list[Chunk]:
    """Every point validated, then cut into chunks of at most `chunk_size` seeds (`seeds`: a
    count, 0..n-1, or the seeds themselves). ConfigError (one line) for a bad point or a grid
    whose physics work, summed over its episodes, passes config.MAX_PHYSICS_STEPS.
    `labels`: a name per point for the messages (default "point i"); `check(config)`: what
    else every point must pass before anything runs (its terrain builds, say), raising
    ConfigError."""
    if isinstance(seeds, int) and not 1 <= seeds <= MAX_SEEDS:
        raise ConfigError([f"{source}: seeds: {seeds}; expected 1..{MAX_SEEDS}"])
    seed_list = list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]
    if not seed_list or len(set(seed_list)) != len(seed_list):
        raise ConfigError([f"{source}: seeds: need at least one, all different; got "
                           f"{seed_list[:10]}"])
    if chunk_size < 1:
        raise ConfigError([f"{source}: chunk_size: must be at least 1, got {chunk_size}"])
    names = list(labels) if labels is not None else [f"point {i}" for i in range(len(points))]
    configs = [point_config(base, p, f"{source}: {names[i]}") for i, p in enumerate(points)]
    if check is not None:
        for name, config in zip(names, configs, strict=True):
            try:
                check(config)
            except ConfigError as exc:
                raise ConfigError([f"{source}: {name}: {first_problem(exc)}"]) from None
    steps = sum(physics_steps(c, len(seed_list) * episodes_per_seed(c)) for c in configs)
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
