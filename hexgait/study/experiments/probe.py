"""A small real workload for the executors (`hexgait.study.engine.executors`): short randomized
closed-loop episodes of one config, a row of plain floats per seed. tests/test_executors.py
and benchmarks/bench_cluster.py run it on every executor to show that where a chunk runs
changes no number. A chunk carries the config as JSON-able data and its seeds, never MuJoCo
objects: the worker builds the model and runs the same batched engine (`run_episodes`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hexgait.config import ExperimentConfig, config_from_mapping


@dataclass(frozen=True)
class ProbeChunk:
    """Episodes that share a model: the config as `model_dump(mode="json")`, and seeds."""

    chunk_id: str
    config: Mapping[str, Any]
    seeds: tuple[int, ...]


def probe_chunks(config: ExperimentConfig, seeds: Sequence[int], size: int) -> list[ProbeChunk]:
    """`seeds` cut into chunks of `size` episodes (the last may be shorter)."""
    if size < 1:
        raise ValueError("size: need at least one episode per chunk")
    data = config.model_dump(mode="json")
    seeds = [int(s) for s in seeds]
    return [ProbeChunk(f"c{i // size:05d}", data, tuple(seeds[i:i + size]))
            for i in range(0, len(seeds), size)]


def run_probe_chunk(chunk: ProbeChunk) -> list[dict[str, Any]]:
    """The chunk's episodes in one lockstep batch (randomized robots, as the experiments
    run them): per seed, the final torso x and y (m), the torso path length (m) and whether
    the robot fell."""
    # imported here: the executors module and the CLI's help load no physics
    from hexgait.gait.paths import path_length
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    config = config_from_mapping(chunk.config, f"chunk {chunk.chunk_id}")
    run = run_episodes(config, [EpisodeSpec(seed=s, randomize=True) for s in chunk.seeds])
    world = run.world
    pose = world.torso_poses()
    return [{"chunk": chunk.chunk_id, "seed": seed, "x": float(pose[i, 0]),
             "y": float(pose[i, 1]), "path_m": path_length(world.path(i)[:, 1:3]),
             "fell": bool(world.fell[i])}
            for i, seed in enumerate(chunk.seeds)]
