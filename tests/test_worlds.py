"""New worlds as config data (docs/terrain.md): the mixed course (patches along the path, its
heights those of the built geoms, seeded per patch), the generated obstacles (obstacle field,
walls, corridor: seeded, in their region, outside the clear discs, standing on the ground,
touching one is a collision) and the goal-region columns of the episode row."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hexgait.config import config_from_mapping, default_config, with_overrides
from hexgait.reading import ConfigError
from hexgait.sim.model import (
    OBSTACLE_PREFIX,
    TERRAIN_GROUP,
    build_model,
    model_sha256,
    robot_scale,
)
from hexgait.sim.terrain import RUN_OUT_M, generate
from hexgait.sim.worlds import goal_point, world_obstacles
from hexgait.study.engine.plan import Chunk
from hexgait.study.experiments.metrics import METRIC_FIELDS, run_chunk

COURSE = {"kind": "mixed", "patches": [
    {"kind": "flat", "length_m": 0.3},
    {"kind": "blocks", "difficulty": 0.5, "length_m": 0.5},
    {"kind": "heightfield", "difficulty": 0.6, "length_m": 0.6, "resolution_m": 0.02},
    {"kind": "steps", "direction": "up", "difficulty": 0.4, "length_m": 0.6},
    {"kind": "gapped", "difficulty": 0.6, "length_m": 0.5},
    {"kind": "flat", "length_m": 0.3}]}
FIELD = {"count": 12, "along_m": [0.3, 1.5], "across_m": [-0.4, 0.4], "size_m": [0.04, 0.1],
         "clear_start_m": 0.35, "clear_goal_m": 0.2}


def _boxes(config):
    """Every obstacle the config's world builds (world_obstacles takes the config's parts)."""
    return world_obstacles(config.world, config.start, config.seed, config.experiments.grid)


def _config(**overrides):
    return with_overrides(default_config(), {"world.obstacles": [], **overrides})


def _ray_heights(model: mujoco.MjModel, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The top of the terrain's geoms (group TERRAIN_GROUP) straight below each point."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    group = np.zeros(6, dtype=np.uint8)
    group[TERRAIN_GROUP] = 1
    hit = np.zeros(1, dtype=np.int32)
    out = []
    for px, py in zip(x, y, strict=True):
        dist = mujoco.mj_ray(model, data, np.array([px, py, 3.0]), np.array([0.0, 0.0, -1.0]),
                             group, 1, -1, hit)
        out.append(3.0 - dist)
    return np.array(out)


def _along(config, s, w=0.0):
    """World x, y of path-frame points (s along the start heading, w to the left)."""
    h = math.radians(config.start.heading_deg)
    x0, y0 = config.start.position
    s, w = np.asarray(s, float), np.asarray(w, float)
    return x0 + s * math.cos(h) - w * math.sin(h), y0 + s * math.sin(h) + w * math.cos(h)


# -- the mixed course ---------------------------------------------------------------------------

def test_mixed_heights_are_the_built_geoms_heights():
    config = _config(**{"world.terrain": COURSE, "start.heading_deg": 150})
    ground = generate(config.world.terrain, config.start, config.seed, robot_scale())
    model = build_model(config)
    assert model.nhfield == 1 and len(ground.fields) == 1
    rng = np.random.default_rng(3)
    # box patches and the run-up/run-out: exact anywhere (points on an edge have measure 0)
    s = np.concatenate([rng.uniform(-0.9, 0.8, 120), rng.uniform(1.4, 3.0, 120)])
    x, y = _along(config, s, rng.uniform(-1.5, 1.5, s.size))
    np.testing.assert_allclose(_ray_heights(model, x, y), ground.height_at(x, y), atol=1e-6)
    # the heightfield patch: exact at its samples (MuJoCo's triangles differ between them)
    grid = ground.fields[0]
    nrow, ncol = grid.heights.shape
    r, c = rng.integers(1, nrow - 1, 60), rng.integers(1, ncol - 1, 60)
    # a hair off the sample: a ray through a vertex may slip between its triangles
    u = -grid.half[0] + 2 * grid.half[0] * c / (ncol - 1) + 1e-6
    v = -grid.half[1] + 2 * grid.half[1] * r / (nrow - 1) + 1e-6
    cy, sy = math.cos(grid.yaw), math.sin(grid.yaw)
    x, y = grid.center[0] + u * cy - v * sy, grid.center[1] + u * sy + v * cy
    np.testing.assert_allclose(ground.height_at(x, y), grid.heights[r, c], atol=1e-6)
    np.testing.assert_allclose(_ray_heights(model, x, y), grid.heights[r, c], atol=1e-4)


def test_mixed_levels_carry_on_from_patch_to_patch():
    config = _config(**{"world.terrain": COURSE})
    ground = generate(config.world.terrain, config.start, config.seed, robot_scale())
    p = ground.params
    # the steps patch (0.3 + 0.5 + 0.6 = 1.4 .. 2.0 m) climbs; what follows sits at its top
    rise = 0.3 * robot_scale().leg_m * 0.4
    top = float(p["final_level_m"])
    count = round(top / rise)
    assert count >= 1 and top == pytest.approx(count * rise)
    x, y = _along(config, [0.0, 0.5, 2.05, float(p["end_m"]) + RUN_OUT_M / 2])
    z = ground.height_at(x, y)
    assert z[0] == 0.0 and z[1] >= 0.0  # blocks stand on the level
    assert z[2] == pytest.approx(top) and z[3] == pytest.approx(top)
    # the gapped patch (2.0 .. 2.5 m) has its tiles at the new level and pits below it
    gapped = ground.height_at(*_along(config, np.linspace(2.0, 2.5, 400)))
    assert gapped.max() == pytest.approx(top) and gapped.min() < top - 0.05
    # heightfield edges meet the neighbouring level: no step into or out of the patch
    edge = ground.height_at(*_along(config, [0.8 + 1e-4, 1.4 - 1e-4]))
    np.testing.assert_allclose(edge, 0.0, atol=2e-3)


def test_mixed_course_is_seeded_per_patch():
    def ground(course, seed=0):
        c = _config(**{"world.terrain": course, "seed": seed})
        return generate(c.world.terrain, c.start, c.seed, robot_scale()), c

    a, ca = ground(COURSE)
    b, cb = ground(COURSE)
    assert a.boxes == b.boxes and all(
        np.array_equal(f.heights, g.heights) for f, g in zip(a.fields, b.fields, strict=True))
    assert model_sha256(build_model(ca)) == model_sha256(build_model(cb))
    other, _ = ground(COURSE, seed=1)
    assert not np.array_equal(other.fields[0].heights, a.fields[0].heights)
    # a changed heightfield patch leaves the blocks patch's draws (and boxes) as they were
    changed = {**COURSE, "patches": [*COURSE["patches"][:2],
                                     {**COURSE["patches"][2], "difficulty": 0.9},
                                     *COURSE["patches"][3:]]}
    c, _ = ground(changed)
    blocks = [bx for bx in a.boxes if bx.center[2] - bx.half[2] == 0.0 and bx.half[2] > 0]
    assert blocks and all(bx in c.boxes for bx in blocks)
    assert not np.array_equal(c.fields[0].heights, a.fields[0].heights)


@pytest.mark.parametrize(("terrain", "key"), [
    ({"kind": "mixed", "patches": [{"kind": "flat", "length_m": 1}, {"kind": "slope",
                                                                     "length_m": 1}]},
     "world.terrain.patches[1].kind"),
    ({"kind": "mixed", "patches": [{"kind": "flat", "length_m": 1, "rise_m": 0.01}]},
     "world.terrain.patches[0].rise_m"),
    ({"kind": "mixed", "patches": [{"kind": "flat", "length_m": -1}]},
     "world.terrain.patches[0].length_m"),
    ({"kind": "mixed", "patches": [{"kind": "flat", "length_m": 1, "colour": "red"}]},
     "world.terrain.patches[0].colour"),
    ({"kind": "mixed", "patches": [{"kind": "flat", "length_m": 0.1}] * 21},
     "world.terrain.patches"),
    ({"kind": "mixed"}, "world.terrain.patches"),
    ({"kind": "steps", "patches": [{"kind": "flat", "length_m": 1}]}, "world.terrain.patches"),
])
def test_bad_patches_are_one_line_errors_naming_the_key(terrain, key):
    data = default_config().model_dump(mode="json")
    data["world"]["terrain"] = terrain
    with pytest.raises(ConfigError) as exc:
        config_from_mapping(data, "c.yaml")
    (line,) = exc.value.problems
    assert "\n" not in line and line.startswith(f"c.yaml: {key}")


def test_steps_that_do_not_fit_their_patch_are_an_error_naming_the_count():
    config = _config(**{"world.terrain": {"kind": "mixed", "patches": [
        {"kind": "steps", "length_m": 0.3, "run_m": 0.1, "count": 4}]}})
    with pytest.raises(ConfigError) as exc:
        generate(config.world.terrain, config.start, config.seed, robot_scale())
    (line,) = exc.value.problems
    assert line.startswith("world.terrain.patches[0].count: 4 risers")


# -- generated obstacles ------------------------------------------------------------------------

def _corners(box):
    c, s = math.cos(math.radians(box.yaw_deg)), math.sin(math.radians(box.yaw_deg))
    u = np.array([-1, 1, 1, -1]) * box.size[0] / 2
    v = np.array([-1, -1, 1, 1]) * box.size[1] / 2
    return box.center[0] + u * c - v * s, box.center[1] + u * s + v * c


def test_obstacle_field_is_seeded_inside_its_region_and_off_the_clear_discs():
    config = _config(**{"world.obstacle_field": FIELD, "start.position": [0.5, -0.2]})
    boxes = _boxes(config)
    assert boxes == _boxes(config) and len(boxes) == FIELD["count"]
    goal = goal_point(config.start, config.experiments.grid)
    h = math.radians(config.start.heading_deg)
    for box in boxes:
        dx, dy = box.center[0] - 0.5, box.center[1] + 0.2
        s, w = dx * math.cos(h) + dy * math.sin(h), -dx * math.sin(h) + dy * math.cos(h)
        assert 0.3 <= s <= 1.5 and -0.4 <= w <= 0.4
        assert all(0.04 <= side <= 0.1 for side in box.size)
        x, y = _corners(box)
        assert (np.hypot(x - 0.5, y + 0.2) >= 0.35).all()
        assert (np.hypot(x - goal[0], y - goal[1]) >= 0.2).all()
    other = _boxes(_config(**{"world.obstacle_field": FIELD, "seed": 1}))
    assert [b.center for b in other] != [b.center for b in boxes]
    fixed = {**FIELD, "seed": 7}
    assert (_boxes(_config(**{"world.obstacle_field": fixed, "seed": 1}))
            == _boxes(_config(**{"world.obstacle_field": fixed, "seed": 2})))


def test_generated_obstacles_are_built_standing_on_the_ground_with_touch_sensors():
    config = _config(**{"world.terrain": COURSE, "world.obstacle_field": FIELD,
                        "world.obstacles": [{"center": [-2.0, 0.5], "size": [0.1, 0.1]}]})
    boxes = _boxes(config)
    assert boxes[0].center == (-2.0, 0.5) and len(boxes) == 1 + FIELD["count"]
    model = build_model(config)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ground = generate(config.world.terrain, config.start, config.seed, robot_scale())
    height = config.simulation.obstacle_height_m
    for i, box in enumerate(boxes):
        assert model.sensor(f"{OBSTACLE_PREFIX}{i}_touch").type == mujoco.mjtSensor.mjSENS_TOUCH
        bottom = data.xpos[model.body(f"{OBSTACLE_PREFIX}{i}").id][2] - height / 2
        # the lowest ground under its footprint (9 x 9 points, corners included)
        u, v = np.meshgrid(np.linspace(-0.5, 0.5, 9) * box.size[0],
                           np.linspace(-0.5, 0.5, 9) * box.size[1])
        c, s = math.cos(math.radians(box.yaw_deg)), math.sin(math.radians(box.yaw_deg))
        under = ground.height_at(box.center[0] + u * c - v * s, box.center[1] + u * s + v * c)
        assert bottom == pytest.approx(under.min(), abs=1e-9)
        assert bottom <= ground.height_at(*_corners(box)).min() + 1e-12


def test_walls_and_corridor_are_the_configured_boxes():
    config = _config(**{"world.walls": [{"from_m": [1.0, -1.0], "to_m": [1.0, 1.0],
                                         "opening_m": 0.4, "opening_at": 0.25}],
                        "world.corridor": {"width_m": 0.5, "start_m": 0.0, "length_m": 2.0,
                                           "thickness_m": 0.02}})
    first, second, left, right = _boxes(config)
    # heading 180: along the path is -x, left of it is -y; the opening spans w -0.7 .. -0.3
    assert first.center == pytest.approx((-1.0, 0.85)) and first.size == pytest.approx(
        (0.3, 0.02))
    assert second.center == pytest.approx((-1.0, -0.35)) and second.size[0] == pytest.approx(1.3)
    assert left.center == pytest.approx((-1.0, -0.26)) and right.center == pytest.approx(
        (-1.0, 0.26))
    assert left.size == pytest.approx((2.0, 0.02))
    bent = _boxes(_config(**{"world.corridor": {"bend_at_m": 1.0, "bend_deg": 90,
                                                         "width_m": 0.4}}))
    assert len(bent) == 4
    # the mitred corner: each side's two pieces meet at one point
    ends = []
    for box in bent:
        c, s = math.cos(math.radians(box.yaw_deg)), math.sin(math.radians(box.yaw_deg))
        ends.append([(box.center[0] + k * box.size[0] / 2 * c,
                      box.center[1] + k * box.size[0] / 2 * s) for k in (-1, 1)])
    assert ends[0][1] == pytest.approx(ends[1][0]) and ends[2][1] == pytest.approx(ends[3][0])


@pytest.mark.parametrize(("world", "key"), [
    ({"obstacle_field": {"along_m": [2.0, 1.0]}}, "world.obstacle_field.along_m"),
    ({"obstacle_field": {"count": 201}}, "world.obstacle_field.count"),
    ({"walls": [{"from_m": [1, -1], "to_m": [1, 1], "opening_m": 3}]}, "world.walls[0].opening_m"),
    ({"walls": [{"from_m": [1, 1], "to_m": [1, 1]}]}, "world.walls[0].to_m"),
    ({"walls": [{"from_m": [1, 1]}]}, "world.walls[0].to_m"),
    ({"corridor": {"bend_at_m": 3.0}}, "world.corridor.bend_at_m"),
    ({"corridor": {"bend_deg": 20}}, "world.corridor.bend_deg"),
])
def test_bad_obstacle_keys_are_one_line_errors_naming_the_key(world, key):
    data = default_config().model_dump(mode="json")
    data["world"].update(world)
    with pytest.raises(ConfigError) as exc:
        config_from_mapping(data, "c.yaml")
    (line,) = exc.value.problems
    assert "\n" not in line and line.startswith(f"c.yaml: {key}")


def test_a_field_that_cannot_fit_is_an_error_naming_the_count():
    config = _config(**{"world.obstacle_field": {"count": 5, "along_m": [0.0, 0.1],
                                                 "across_m": [0.0, 0.1]}})
    with pytest.raises(ConfigError) as exc:
        _boxes(config)
    (line,) = exc.value.problems
    assert line.startswith("world.obstacle_field.count: only 0 of 5 boxes fit")


def test_the_plain_world_is_unchanged():
    config = default_config()
    assert _boxes(config) is config.world.obstacles


# -- episodes and the goal-region columns --------------------------------------------------------

def _row(config):
    return run_chunk(Chunk(0, 0, config.model_dump(mode="json"), (0,)), nthread=1).rows[0]


def test_short_episodes_give_the_goal_region_columns():
    short = {"simulation.recall_steps": 4, "simulation.settle_s": 0.2}
    assert METRIC_FIELDS.index("reached_goal") == METRIC_FIELDS.index("success") + 1
    # the mixed course: a goal 5 cm ahead is reached, both ways of measuring agree
    course = _row(_config(**short, **{"world.terrain": COURSE, "experiments.grid.goal_m": 0.05}))
    assert course["fell"] == course["collided"] == 0 and course["progress_m"] > 0.05
    assert course["success"] == course["reached_goal"] == 1
    assert 0 <= course["goal_distance_m"] <= 0.15
    # a field with a clear path: no collision; the far goal is neither reached nor succeeded
    field = _row(_config(**short, **{"world.obstacle_field": {**FIELD, "across_m": [0.3, 0.6]}}))
    assert field["collided"] == 0 and field["success"] == field["reached_goal"] == 0
    assert field["goal_distance_m"] == pytest.approx(1.0 - field["progress_m"], abs=0.02)
    # a goal point at the start: reached (no goal_m walked: no success)
    here = _row(_config(**short, **{"experiments.grid.goal_point": [0.0, 0.0]}))
    assert here["reached_goal"] == 1 and here["success"] == 0 and here["goal_distance_m"] < 0.15
    # the same, with a wall on the path: touched, so neither
    walled = _row(_config(**short, **{"experiments.grid.goal_point": [0.0, 0.0],
                                      "world.walls": [{"from_m": [0.2, -0.5],
                                                       "to_m": [0.2, 0.5]}]}))
    assert walled["collided"] == 1 and walled["reached_goal"] == 0 and walled["success"] == 0
    assert walled["goal_distance_m"] < 0.15
