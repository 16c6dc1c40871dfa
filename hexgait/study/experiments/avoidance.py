"""Obstacle avoidance from anywhere (issue 22 target 4, docs/irregular_turn.md): seeded
placements of the basic-motion box around the start's path, each run from the 9 start poses
(home, F1-F4, T1-T4), counting the episodes that touch a box.

A placement (`placement`) draws from the seed: its kind (the seed modulo 4: the box left of
the path, right of it, centred on it, or two boxes in sequence on alternating sides), how far
ahead (near: its face 0.45-0.75 m ahead, far: 0.75-1.1 m), its yaw (up to 45 degrees either
way), its size (0.15-0.3 m along the path, 0.5-0.95 m across), and the start heading's offset
from the path (up to 30 degrees either way). The path frame is the config's start (position,
heading): the boxes are laid in it before the heading is turned."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hexgait.config import ExperimentConfig, ObstacleConfig, with_overrides
from hexgait.gait.memory import GaitMemory
from hexgait.gait.paths import along_heading
from hexgait.gait.patterns import start_joint_angles
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.sim.worlds import PathFrame

KINDS = ("left", "right", "centred", "two")
POSES = ("home", "F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4")
#: The placements' own seed stream (no draw shared with the episodes' or the terrain's).
PLACEMENT_STREAM = 404
MAX_YAW_DEG, MAX_HEADING_DEG = 45.0, 30.0


@dataclass(frozen=True)
class Placement:
    """One seed's world: its kind, how far the first box is (`near`), the start heading's
    offset and the boxes."""

    seed: int
    kind: str
    near: bool
    heading_offset_deg: float
    boxes: tuple[ObstacleConfig, ...]

    @property
    def label(self) -> str:
        return f"{self.kind} {'near' if self.near else 'far'}"


def placement(config: ExperimentConfig, seed: int) -> Placement:
    """The seed's placement in the config's start frame (see the module)."""
    rng = np.random.default_rng([seed, PLACEMENT_STREAM])
    kind = KINDS[seed % len(KINDS)]
    frame = PathFrame.of(config.start)
    near = bool(rng.random() < 0.5)
    face = rng.uniform(0.45, 0.75) if near else rng.uniform(0.75, 1.1)

    def box(face_m: float, side: float) -> ObstacleConfig:
        length = rng.uniform(0.15, 0.3)
        width = rng.uniform(0.5, 0.95)
        offset = {0.0: rng.uniform(-0.1, 0.1)}.get(side, side * rng.uniform(0.15, 0.4))
        yaw = math.radians(rng.uniform(-MAX_YAW_DEG, MAX_YAW_DEG))
        return frame.box(face_m + length / 2, offset, float(length), float(width), yaw)

    if kind == "two":
        first = 1.0 if rng.random() < 0.5 else -1.0
        boxes = (box(face, first), box(face + rng.uniform(0.9, 1.3), -first))
    else:
        boxes = (box(face, {"left": 1.0, "right": -1.0, "centred": 0.0}[kind]),)
    offset = float(rng.uniform(-MAX_HEADING_DEG, MAX_HEADING_DEG))
    return Placement(seed, kind, near, offset, boxes)


def placement_config(config: ExperimentConfig, p: Placement) -> ExperimentConfig:
    """The config with the placement's boxes (instead of the config's) and heading; no
    obstacle field, walls or corridor, no start heading jitter beyond the config's."""
    return with_overrides(config, {
        "world.obstacles": [b.model_dump() for b in p.boxes],
        "world.obstacle_field": None, "world.walls": [], "world.corridor": None,
        "start.heading_deg": config.start.heading_deg + p.heading_offset_deg})


@dataclass(frozen=True)
class AvoidRow:
    seed: int
    kind: str
    near: bool
    pose: str
    collided: bool
    fell: bool
    turns: int  # recalls of a turning gait
    #: The nearest distance the front PSD read (inf: it never saw a box in its window).
    nearest_m: float = float("inf")
    #: The torso's displacement (m) along the path (the config's start heading, before the
    #: placement's offset): a robot that avoids by not walking makes none.
    progress_m: float = 0.0

    @property
    def unseen(self) -> bool:
        """The beam never read a box nearer than 0.3 m (the turn's near reading)."""
        return not self.nearest_m < 0.3


def run_avoidance(config: ExperimentConfig, seeds: Sequence[int],
                  poses: Sequence[str] = POSES, steps: int | None = None) -> list[AvoidRow]:
    """Each seed's placement from each start pose (one batch a seed), randomized episodes."""
    rows: list[AvoidRow] = []
    for seed in seeds:
        p = placement(config, seed)
        cfg = placement_config(config, p)
        memory = GaitMemory.from_config(cfg)
        specs = [EpisodeSpec(seed=(cfg.seed, seed, k), randomize=True,
                             joint_angles=start_joint_angles(pose, cfg.gaits, memory.codec),
                             label=pose) for k, pose in enumerate(poses)]
        turning = np.array([g in memory.turning for g in memory.patterns.gait_of])
        turns = np.zeros(len(specs), dtype=int)
        nearest = np.full(len(specs), np.inf)

        def count(step, turns=turns, turning=turning, nearest=nearest) -> None:
            turns[:] += turning[step.patterns] & step.active
            seen = np.where(step.active, step.distance_m, np.inf)
            np.minimum(nearest, np.nan_to_num(seen, nan=np.inf), out=nearest)

        run = run_episodes(cfg, specs, memory, steps=steps, on_step=count)
        heading = math.radians(config.start.heading_deg)
        for k, pose in enumerate(poses):
            progress = float(along_heading(run.world.path(k), heading)[-1])
            rows.append(AvoidRow(seed, p.kind, p.near, pose, bool(run.world.collided[k]),
                                 bool(run.world.fell[k]), int(turns[k]),
                                 float(nearest[k]), progress))
    return rows


def open_ground(config: ExperimentConfig, seeds: Sequence[int], steps: int | None = None
                ) -> list[tuple[int, float, float]]:
    """The cost of looking: (seed, turning share of recalls, progress along the start
    heading in m) of randomized episodes on open ground (no obstacles) from the config's
    start."""
    cfg = with_overrides(config, {"world.obstacles": [], "world.obstacle_field": None,
                                  "world.walls": [], "world.corridor": None})
    memory = GaitMemory.from_config(cfg)
    turning = np.array([g in memory.turning for g in memory.patterns.gait_of])
    count, total = np.zeros(len(seeds)), np.zeros(len(seeds))

    def on_step(step) -> None:
        count[:] += turning[step.patterns] & step.active
        total[:] += step.active

    specs = [EpisodeSpec(seed=(cfg.seed, s), randomize=True) for s in seeds]
    run = run_episodes(cfg, specs, memory, steps=steps, on_step=on_step)
    heading = math.radians(cfg.start.heading_deg)
    out = []
    for i, s in enumerate(seeds):
        out.append((s, float(count[i] / max(total[i], 1)),
                    float(along_heading(run.world.path(i), heading)[-1])))
    return out


def markdown(label: str, rows: Sequence[AvoidRow], wall_s: float | None = None) -> str:
    """Collisions per start pose and per placement kind (near / far), of all episodes."""
    seeds = sorted({r.seed for r in rows})
    poses = list(dict.fromkeys(r.pose for r in rows))
    hits = sum(r.collided for r in rows)
    unseen = sum(r.collided and r.unseen for r in rows)
    head = (f"### {label}: {hits} collisions in {len(rows)} episodes ({len(seeds)} seeds x "
            f"{len(poses)} poses; falls {sum(r.fell for r in rows)}"
            + (f"; {wall_s:.0f} s" if wall_s is not None else "") + f"); {unseen} of the "
            f"collisions with the beam never reading a box nearer than 0.3 m; progress along "
            f"the path {np.mean([r.progress_m for r in rows]):.2f} m mean, "
            f"{min(r.progress_m for r in rows):.2f} m least\n")
    lines = [head, "| placement | seeds | " + " | ".join(poses) + " | all |",
             "|---|---:|" + "---:|" * (len(poses) + 1)]
    groups = [(f"{k} {d}", [r for r in rows if r.kind == k and r.near == (d == "near")])
              for k in KINDS for d in ("near", "far")]
    for name, group in [*groups, ("all", list(rows))]:
        if not group:
            continue
        n = len({r.seed for r in group})
        cells = [str(sum(r.collided for r in group if r.pose == p)) for p in poses]
        lines.append(f"| {name} | {n} | " + " | ".join(cells)
                     + f" | {sum(r.collided for r in group)} |")
    return "\n".join(lines) + "\n"


def study(config: ExperimentConfig, label: str, seeds: Sequence[int],
          poses: Sequence[str] = POSES, steps: int | None = None) -> tuple[list[AvoidRow], str]:
    started = time.perf_counter()
    rows = run_avoidance(config, seeds, poses, steps)
    return rows, markdown(label, rows, time.perf_counter() - started)


__all__ = ["KINDS", "POSES", "AvoidRow", "Placement", "markdown", "open_ground", "placement",
           "placement_config", "run_avoidance", "study"]
