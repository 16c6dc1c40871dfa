"""Obstacles as config data (docs/terrain.md): `world.obstacle_field` (seeded boxes in a region
ahead of the start), `world.walls` and `world.corridor` (long thin boxes), laid out in the path
frame of the start (along `start.heading_deg`, across it to the left, from
`start.position`). `world_obstacles` gives them after `world.obstacles`, as the obstacles the
model builds and the episode checks (a touch sensor each: touching one is a collision)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from hexgait.config import (
    CorridorConfig,
    GridExperimentConfig,
    ObstacleConfig,
    ObstacleFieldConfig,
    StartConfig,
    WallConfig,
    WorldConfig,
)
from hexgait.reading import ConfigError

#: The last word of the obstacle field's seed ([seed, FIELD_STREAM]): no draw is shared with
#: the terrain (101) or the episodes.
FIELD_STREAM = 202
#: Draws per box before the field gives up (a region too small for its clear discs).
TRIES_PER_BOX = 100


def world_obstacles(world: WorldConfig, start: StartConfig, seed: int,
                    grid: GridExperimentConfig) -> tuple[ObstacleConfig, ...]:
    """world.obstacles, then the field's boxes, the walls' and the corridor's, in that order,
    laid out from the start; `seed` (the config's) seeds a field without its own, `grid` gives
    the goal a field keeps clear. Same config, same boxes."""
    if world.obstacle_field is None and not world.walls and world.corridor is None:
        return world.obstacles  # the config's own tuple: nothing else changes
    frame = PathFrame.of(start)
    boxes = list(world.obstacles)
    if world.obstacle_field is not None:
        boxes += field_boxes(world.obstacle_field, frame, seed, goal_point(start, grid))
    for wall in world.walls:
        boxes += wall_boxes(wall, frame)
    if world.corridor is not None:
        boxes += corridor_boxes(world.corridor, frame)
    return tuple(boxes)


def goal_point(start: StartConfig, grid: GridExperimentConfig) -> tuple[float, float]:
    """experiments.grid.goal_point, else the point goal_m ahead of the start position along
    the start heading (the config's; an episode measures from its settled torso)."""
    if grid.goal_point is not None:
        return (float(grid.goal_point[0]), float(grid.goal_point[1]))
    return PathFrame.of(start).point(grid.goal_m, 0.0)


class PathFrame:
    """s along the start heading, w across it (to the left), from the start position."""

    def __init__(self, origin: tuple[float, float], heading: float) -> None:
        self.origin = origin
        self.heading = heading

    @classmethod
    def of(cls, start: StartConfig) -> PathFrame:
        return cls((float(start.position[0]), float(start.position[1])),
                   math.radians(start.heading_deg))

    def point(self, s: float, w: float) -> tuple[float, float]:
        c, sn = math.cos(self.heading), math.sin(self.heading)
        return (self.origin[0] + s * c - w * sn, self.origin[1] + s * sn + w * c)

    def box(self, s: float, w: float, length: float, width: float, yaw: float
            ) -> ObstacleConfig:
        """A box centred at (s, w), length along its own x, turned by yaw (rad) from the
        heading. Built without validation: the config's bounds keep every value finite, and
        a generated box may lie past the arena's +-100 m only if its start does."""
        x, y = self.point(s, w)
        yaw_deg = math.degrees(math.remainder(self.heading + yaw, 2 * math.pi))
        return ObstacleConfig.model_construct(center=(x, y), size=(length, width),
                                              yaw_deg=yaw_deg)


def field_boxes(field: ObstacleFieldConfig, frame: PathFrame, seed: int,
                goal: tuple[float, float]) -> list[ObstacleConfig]:
    """count boxes drawn from [seed, FIELD_STREAM]: centre uniform in along_m x across_m, each
    side uniform in size_m, yaw uniform in yaw_deg. A box any part of which could reach into a
    clear disc (its half diagonal from its centre) is drawn again, at most TRIES_PER_BOX times
    a box; boxes may overlap one another."""
    rng = np.random.default_rng([seed if field.seed is None else field.seed, FIELD_STREAM])
    clear = [(frame.origin, field.clear_start_m)]
    if field.clear_goal_m is not None:
        clear.append((goal, field.clear_goal_m))
    boxes: list[ObstacleConfig] = []
    for _ in range(field.count * TRIES_PER_BOX):
        if len(boxes) == field.count:
            break
        s = rng.uniform(*field.along_m)
        w = rng.uniform(*field.across_m)
        length, width = rng.uniform(*field.size_m, size=2)
        yaw = math.radians(rng.uniform(*field.yaw_deg))
        x, y = frame.point(s, w)
        reach = math.hypot(length, width) / 2
        if all(math.hypot(x - c[0], y - c[1]) - reach >= r for c, r in clear):
            boxes.append(frame.box(s, w, float(length), float(width), yaw))
    if len(boxes) < field.count:
        raise ConfigError([f"world.obstacle_field.count: only {len(boxes)} of {field.count} "
                           f"boxes fit outside the clear discs in {field.count * TRIES_PER_BOX}"
                           " draws (a larger region, smaller boxes or smaller clear_*_m)"])
    return boxes


def _segment(frame: PathFrame, a: tuple[float, float], b: tuple[float, float],
             thickness: float) -> ObstacleConfig:
    """A wall box from a to b (path frame), thickness wide."""
    ds, dw = b[0] - a[0], b[1] - a[1]
    return frame.box((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, math.hypot(ds, dw), thickness,
                     math.atan2(dw, ds))


def wall_boxes(wall: WallConfig, frame: PathFrame) -> list[ObstacleConfig]:
    """One box from from_m to to_m, or two with the opening between them (a piece shorter
    than nothing is left out: an opening at an end)."""
    a, b = wall.from_m, wall.to_m
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    if wall.opening_m == 0:
        return [_segment(frame, a, b, wall.thickness_m)]
    mid = min(max(wall.opening_at * length, wall.opening_m / 2), length - wall.opening_m / 2)
    cuts = (mid - wall.opening_m / 2, mid + wall.opening_m / 2)

    def at(d: float) -> tuple[float, float]:
        return (a[0] + (b[0] - a[0]) * d / length, a[1] + (b[1] - a[1]) * d / length)

    pieces = [(0.0, cuts[0]), (cuts[1], length)]
    return [_segment(frame, at(lo), at(hi), wall.thickness_m) for lo, hi in pieces if hi > lo]


def corridor_boxes(corridor: CorridorConfig, frame: PathFrame) -> list[ObstacleConfig]:
    """Two walls along the centre line (start_m, offset_m) to (start_m + length_m, offset_m),
    or bent by bend_deg at bend_at_m: each wall is the centre line offset by half the width
    plus half the thickness, mitred at the bend so the walls close there."""
    t = corridor.thickness_m
    half = corridor.width_m / 2 + t / 2  # the walls' centre lines
    s0, w0 = corridor.start_m, corridor.offset_m
    if corridor.bend_at_m is None or corridor.bend_deg == 0:
        line = [(s0, w0), (s0 + corridor.length_m, w0)]
        directions = [0.0]
    else:
        turn = math.radians(corridor.bend_deg)
        corner = (s0 + corridor.bend_at_m, w0)
        rest = corridor.length_m - corridor.bend_at_m
        line = [(s0, w0), corner, (corner[0] + rest * math.cos(turn),
                                   corner[1] + rest * math.sin(turn))]
        directions = [0.0, turn]
    boxes = []
    for side in (1.0, -1.0):
        points = [(line[0][0] - side * half * math.sin(directions[0]),
                   line[0][1] + side * half * math.cos(directions[0]))]
        if len(directions) == 2:  # the mitre: along the bisector, half / cos(turn / 2) out
            bisector = directions[1] / 2
            reach = half / math.cos(directions[1] / 2)
            points.append((line[1][0] - side * reach * math.sin(bisector),
                           line[1][1] + side * reach * math.cos(bisector)))
        points.append((line[-1][0] - side * half * math.sin(directions[-1]),
                       line[-1][1] + side * half * math.cos(directions[-1])))
        boxes += [_segment(frame, p, q, t) for p, q in itertools.pairwise(points)]
    return boxes
