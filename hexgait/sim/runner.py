"""The paper's closed loop for B episodes of one world in lockstep: one batched sense, fault,
encode, recall, decode and command per step (`run_episodes`). The arithmetic is the
controller's (`hexgait.gait.controller`), done for the whole batch at once by
the config's controller's `complete_batch` (`gait.baselines.build_controller`). Episodes of
different worlds (terrains) cannot share a batch, which has one model: `run_grouped` splits
them by model and config."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextvars import ContextVar
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.baselines import build_controller
from hexgait.gait.controller import GaitController
from hexgait.gait.sensors import FaultProcesses, SensorFaults
from hexgait.sim.model import build_model, model_sha256
from hexgait.sim.physics import BackendFactory
from hexgait.sim.world import BatchWorld, EpisodeSpec

#: Told after each lockstep step of a batch run in this context the episodes that step was
#: worth (the batch's episodes / its steps): how the engine moves its episode bar inside a
#: chunk that runs in this process (`study.engine.runner`). Unset (None) elsewhere, e.g. on
#: a Dask worker.
STEP_LISTENER: ContextVar[Callable[[float], None] | None] = ContextVar(
    "hexgait_step_listener", default=None)


@dataclass
class StepBatch:
    """One recall step of every episode: arrays over the batch."""

    step: int
    t: float
    pose: np.ndarray  # (B, 5) x, y, z, yaw, tilt at the recall
    patterns: np.ndarray  # (B,) nearest stored pattern index
    similarity: np.ndarray
    next_similarity: np.ndarray
    recall_steps: np.ndarray
    recall_status: np.ndarray
    touch: np.ndarray  # (B, 6) as the memory saw it
    reversed: np.ndarray  # (B, 6)
    distance_m: np.ndarray
    active: np.ndarray  # (B,) episodes still running at this step


@dataclass
class BatchRun:
    world: BatchWorld
    steps: list[StepBatch] = field(default_factory=list)


def episode_faults(world: BatchWorld) -> FaultProcesses:
    """The fault processes of the world's episodes, each drawing from its own fault stream
    (as `hexgait.gait.controller.run_loop` does for one)."""
    return FaultProcesses([SensorFaults.of(e.faults) for e in world.episodes], world.fault_rng)


def control_step_batch(world: BatchWorld, memory: GaitController, step: int,
                       faults: FaultProcesses) -> StepBatch:
    """`hexgait.gait.controller.control_step` for every episode at once: sense, fault,
    complete, command. `faults`: the episodes' fault processes."""
    ids = np.flatnonzero(world.active)
    sensed = world.sense_distance()
    touch = faults.touch(step, world.touch)
    reversed_mask = np.logical_xor(touch, world.touch)
    distance = faults.distance(sensed)
    done = memory.complete_batch(world.joint_angles(), touch, distance)
    world.command(done.command(memory.codec)[ids], ids)
    return StepBatch(step, world.time, world.torso_poses(), done.nearest, done.similarity,
                     done.next_similarity, done.steps, done.status, touch, reversed_mask,
                     distance, world.active.copy())


def run_episodes(config: ExperimentConfig, episodes: Sequence[EpisodeSpec],
                 memory: GaitController | None = None, *,
                 steps: int | None = None, nthread: int | None = None,
                 on_step: Callable[[StepBatch], None] | None = None,
                 model: mujoco.MjModel | None = None, keep_motion: bool = False,
                 backend: BackendFactory | None = None) -> BatchRun:
    """The paper's closed loop for every episode, in lockstep (`keep_motion`: the world
    keeps each episode's full state at the path samples, `BatchWorld.motion_arrays`;
    `backend`: the physics, `mujoco.batch` by default, `hexgait.sim.physics`)."""
    memory = memory or build_controller(config)
    world = BatchWorld(config, episodes, nthread=nthread, model=model, keep_motion=keep_motion,
                       backend=backend)
    run = BatchRun(world)
    faults = episode_faults(world)
    memory.reset(world.nsim)
    total = steps if steps is not None else config.simulation.recall_steps
    listener = STEP_LISTENER.get()
    for k in range(total):
        if not world.active.any():
            break
        record = control_step_batch(world, memory, k, faults)
        run.steps.append(record)
        if on_step is not None:
            on_step(record)
        world.wait(config.simulation.phase_s)
        if listener is not None:
            listener(len(episodes) / total)
    return run


@dataclass(frozen=True)
class GroupedEpisode:
    """Where one episode of `run_grouped` ran: its batch and its row in that batch's arrays
    (`run.world.fell[index]`, `run.steps[k].similarity[index]`, `run.world.path(index)`)."""

    run: BatchRun
    index: int
    model_sha256: str


def run_grouped(items: Sequence[tuple[ExperimentConfig, EpisodeSpec]],
                memory: GaitController | None = None, *, steps: int | None = None,
                nthread: int | None = None) -> list[GroupedEpisode]:
    """Episodes of possibly different worlds, one lockstep batch per (model, config): a
    batch has one model, and one config (servos, sensors, timing). Each distinct config's
    model is built once; the results come back in the order of `items`. `memory`: one
    controller for every group; None: each group's config's own controller."""
    models: dict[str, tuple[mujoco.MjModel, str]] = {}
    groups: dict[tuple[str, str], list[int]] = {}
    configs: dict[str, ExperimentConfig] = {}
    for i, (config, _spec) in enumerate(items):
        key = config.model_dump_json()
        if key not in models:
            model = build_model(config)
            models[key] = (model, model_sha256(model))
            configs[key] = config
        groups.setdefault((models[key][1], key), []).append(i)
    out: list[GroupedEpisode | None] = [None] * len(items)
    for (digest, key), members in groups.items():
        config = configs[key]
        run = run_episodes(config, [items[i][1] for i in members],
                           memory or build_controller(config), steps=steps,
                           nthread=nthread, model=models[key][0])
        for row, i in enumerate(members):
            out[i] = GroupedEpisode(run, row, digest)
    return [o for o in out if o is not None]
