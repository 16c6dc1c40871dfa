"""Terrain (world.terrain, docs/terrain.md): every kind builds, its heights are where the config
puts them (probed with mj_ray straight down), the robot stands on it, the same config gives
the same model byte for byte, episodes of different terrains run in their own batches, and bad
terrain parameters are one-line errors naming the key."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hexgait.config import _default_mapping, _merge, config_from_mapping, load_config
from hexgait.reading import ConfigError
from hexgait.sim.model import (
    OBSTACLE_PREFIX,
    TERRAIN_GROUP,
    build_model,
    model_sha256,
    robot_scale,
)
from hexgait.sim.runner import run_episodes, run_grouped
from hexgait.sim.terrain import generate, resolved
from hexgait.sim.world import BatchWorld, EpisodeSpec

KINDS = ("heightfield", "steps", "slope", "blocks", "gapped", "file")


def make(terrain: dict, **top) -> object:
    return config_from_mapping(_merge(_default_mapping(), {"world": {"terrain": terrain},
                                                           **top}), "test")


@pytest.fixture(scope="module")
def height_map(tmp_path_factory):
    rng = np.random.default_rng(5)
    path = tmp_path_factory.mktemp("terrain") / "map.npy"
    data = rng.uniform(0, 1, (21, 31))
    np.save(path, data)
    return path, data


def terrain_of(kind: str, height_map, **extra) -> dict:
    t = {"kind": kind, **extra}
    if kind == "file":
        t.setdefault("path", str(height_map[0]))
        t.setdefault("size_m", [1.5, 1.0])
        t.setdefault("elevation_m", 0.02)
    return t


def ground_of(config):
    """The config's ground, as the model builds it."""
    return generate(config.world.terrain, config.start, config.seed, robot_scale())


def ground_z(m: mujoco.MjModel, x, y) -> np.ndarray:
    """The terrain's height under points: a ray straight down on the terrain's geoms."""
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    group = np.zeros(6, dtype=np.uint8)
    group[TERRAIN_GROUP] = 1
    hit = np.zeros(1, dtype=np.int32)
    out = []
    for px, py in zip(np.ravel(x), np.ravel(y), strict=True):
        dist = mujoco.mj_ray(m, d, np.array([px, py, 3.0]), np.array([0.0, 0.0, -1.0]), group,
                             1, -1, hit)
        out.append(3.0 - dist if dist >= 0 else np.nan)
    return np.array(out)


def test_flat_is_todays_model(config):
    explicit = make({"kind": "flat", "seed": 9, "difficulty": 1.0})
    m = build_model(config)
    assert m.nhfield == 0 and m.ngeom == build_model(explicit).ngeom
    assert model_sha256(m) == model_sha256(build_model(explicit))
    floor = m.geom("floor")
    assert floor.type[0] == mujoco.mjtGeom.mjGEOM_PLANE and floor.pos[2] == 0.0
    assert m.body(f"{OBSTACLE_PREFIX}0").pos[2] == config.simulation.obstacle_height_m / 2


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_builds_and_the_robot_stands_on_it(kind, height_map):
    """A settle on the terrain: not fallen, at least 3 feet down, the torso at standing height
    above the ground under it."""
    config = make(terrain_of(kind, height_map))
    world = BatchWorld(config, [EpisodeSpec(seed=0)], nthread=1)
    assert world.model.ngeom > build_model(make({"kind": "flat"})).ngeom or kind == "slope"
    world.wait(0.3)
    x, y, z, _yaw, tilt = world.torso_poses()[0]
    local = float(ground_of(config).height_at(x, y))
    slope = math.radians(resolved(config.world.terrain, robot_scale()).get("slope_deg", 0.0))
    assert not world.fell[0] and not world.unstable[0]
    assert world.touch[0].sum() >= 3
    # standing height on the flat floor is 0.112 m; the feet may stand up to a feature lower
    # or higher than the point under the torso
    assert 0.085 < z - local < 0.14, (z, local)
    assert abs(tilt - abs(slope)) < math.radians(6)


def test_steps_heights_up_and_down():
    for direction in ("up", "down"):
        config = make({"kind": "steps", "direction": direction, "count": 4, "rise_m": 0.02,
                       "run_m": 0.2, "start_m": 0.3, "heading_deg": 90.0})
        m = build_model(config)
        # heading 90: the stair runs along +y from the start (0, 0); treads are probed midway
        s = np.array([-0.5, 0.1, 0.4, 0.6, 0.8, 1.5])
        z = ground_z(m, np.zeros_like(s), s)
        levels = np.array([0, 0, 1, 2, 3, 4]) if direction == "up" else np.array([4, 4, 3, 2, 1, 0])
        np.testing.assert_allclose(z, levels * 0.02, atol=1e-9)


def test_slope_angle_in_any_direction():
    config = make({"kind": "slope", "slope_deg": 12.0, "heading_deg": 30.0},
                  start={"position": [0.4, -0.2]})
    m = build_model(config)
    u = np.array([math.cos(math.radians(30)), math.sin(math.radians(30))])
    v = np.array([-u[1], u[0]])
    pts = np.array([0.4, -0.2]) + np.outer([-1.0, 0.0, 1.0], u)
    z = ground_z(m, pts[:, 0], pts[:, 1])
    np.testing.assert_allclose(z, np.tan(math.radians(12)) * np.array([-1, 0, 1]), atol=1e-9)
    across = np.array([0.4, -0.2]) + np.outer([-1.0, 1.0], v)
    np.testing.assert_allclose(ground_z(m, across[:, 0], across[:, 1]), 0.0, atol=1e-9)


def test_block_tops_and_their_random_heights():
    config = make({"kind": "blocks", "block_m": 0.25, "block_height_m": 0.03,
                   "size_m": [2.0, 1.0]})
    m = build_model(config)
    ground = ground_of(config)
    assert len(ground.boxes) == 8 * 4  # every block drew a height > 0
    centres = np.array([b.center[:2] for b in ground.boxes])
    tops = np.array([b.center[2] + b.half[2] for b in ground.boxes])
    np.testing.assert_allclose(ground_z(m, centres[:, 0], centres[:, 1]), tops, atol=1e-9)
    assert tops.min() >= 0 and tops.max() < 0.03 and tops.std() > 0.005


def test_gapped_floor_gap_depth_and_tiles():
    config = make({"kind": "gapped", "gap_m": 0.05, "tile_m": 0.2, "gap_depth_m": 0.08,
                   "start_m": 0.3})
    m = build_model(config)
    # heading 180 (the start's): along -x; the first gap spans s = 0.30..0.35, a tile
    # 0.35..0.55, the next gap 0.55..0.60
    s = np.array([0.0, 0.325, 0.45, 0.575, 0.7])
    np.testing.assert_allclose(ground_z(m, -s, np.zeros_like(s)),
                               [0, -0.08, 0, -0.08, 0], atol=1e-9)


def test_heightfield_heights_are_the_grid_and_stay_within_amplitude():
    config = make({"kind": "heightfield", "size_m": [1.0, 0.6], "resolution_m": 0.01,
                   "amplitude_m": 0.02, "bump_m": 0.004, "feature_m": 0.2})
    m = build_model(config)
    grid = ground_of(config).grid
    assert grid is not None and grid.heights.shape == (61, 101)  # rows along y
    assert m.hfield_nrow[0] == 61 and m.hfield_ncol[0] == 101
    rows, cols = np.meshgrid(np.arange(3, 61, 11), np.arange(2, 101, 13), indexing="ij")
    x = -0.5 + cols * 0.01
    y = -0.3 + rows * 0.01
    np.testing.assert_allclose(ground_z(m, x, y), grid.heights[rows, cols].ravel(), atol=2e-7)
    relief = grid.heights
    assert relief.max() <= 0.02 + 0.004 + 1e-12 and relief.min() >= -0.02 - 1e-12
    assert relief.max() - relief.min() > 0.03  # the relief spans most of +-amplitude


def test_file_heights_match_the_array(height_map, tmp_path):
    _path, data = height_map
    config = make(terrain_of("file", height_map))
    m = build_model(config)
    rows, cols = np.meshgrid(np.arange(0, 21, 4), np.arange(0, 31, 6), indexing="ij")
    x = -0.75 + cols * 1.5 / 30
    y = -0.5 + rows * 1.0 / 20
    want = (data - data.min()) / (data.max() - data.min()) * 0.02
    np.testing.assert_allclose(ground_z(m, x, y), want[rows, cols].ravel(), atol=2e-7)
    # a grayscale png is a map seen from above: its top row is the +y edge
    from PIL import Image

    png = tmp_path / "map.png"
    image = np.zeros((5, 4), dtype=np.uint8)
    image[0, :] = 255
    Image.fromarray(image).save(png)
    m = build_model(make({"kind": "file", "path": str(png), "size_m": [0.3, 0.4],
                          "elevation_m": 0.01}))
    np.testing.assert_allclose(ground_z(m, [0.0, 0.0], [0.2, -0.2]), [0.01, 0.0], atol=1e-7)


def test_obstacle_stands_on_the_terrain():
    config = make({"kind": "steps", "rise_m": 0.02, "run_m": 0.15, "start_m": 0.3})
    m = build_model(config)
    body = m.body(f"{OBSTACLE_PREFIX}0")
    half = config.simulation.obstacle_height_m / 2
    ob = config.world.obstacles[0]
    # the box spans x -1.21..-0.99; 5 risers at s = 0.30 + 0.15 k, the last (k = 4) at 0.9
    assert body.pos[2] - half == pytest.approx(5 * 0.02, abs=1e-12)
    corners = ground_z(m, [ob.center[0] - ob.size[0] / 2 + 1e-3], [ob.center[1]])
    assert corners.min() == pytest.approx(body.pos[2] - half, abs=1e-9)


def test_same_config_same_model_and_seeds_change_it(height_map):
    for kind in ("heightfield", "blocks"):
        a = model_sha256(build_model(make({"kind": kind, "size_m": [1.0, 1.0]})))
        assert a == model_sha256(build_model(make({"kind": kind, "size_m": [1.0, 1.0]})))
        assert a != model_sha256(build_model(make({"kind": kind, "size_m": [1.0, 1.0]},
                                                  seed=1)))
        fixed = [model_sha256(build_model(make({"kind": kind, "size_m": [1.0, 1.0], "seed": 4},
                                               seed=s))) for s in (1, 2)]
        assert fixed[0] == fixed[1] != a


def test_difficulty_scales_features_with_the_leg():
    leg = robot_scale().leg_m
    assert leg == pytest.approx(0.1125, abs=1e-6)  # 100 mm shin + 12.5 mm foot radius
    easy, hard = (resolved(make({"kind": "steps", "difficulty": d}).world.terrain, robot_scale())
                  for d in (0.0, 1.0))
    assert easy["rise_m"] == 0.0 and hard["rise_m"] == pytest.approx(0.3 * leg)
    assert hard["run_m"] < easy["run_m"]
    given = resolved(make({"kind": "steps", "difficulty": 1.0, "rise_m": 0.01}).world.terrain,
                     robot_scale())
    assert given["rise_m"] == 0.01


def test_grouped_runs_split_by_model_and_keep_the_order():
    flat = make({"kind": "flat"})
    steps = make({"kind": "steps", "rise_m": 0.015})
    items = [(flat, EpisodeSpec(seed=0)), (steps, EpisodeSpec(seed=1)),
             (flat, EpisodeSpec(seed=2)), (steps, EpisodeSpec(seed=3))]
    out = run_grouped(items, steps=3, nthread=1)
    assert [o.index for o in out] == [0, 0, 1, 1]
    assert out[0].run is out[2].run and out[1].run is out[3].run and out[0].run is not out[1].run
    assert out[0].model_sha256 == model_sha256(build_model(flat)) != out[1].model_sha256
    alone = run_episodes(steps, [EpisodeSpec(seed=3)], steps=3, nthread=1)
    np.testing.assert_array_equal(out[3].run.world.path(out[3].index), alone.world.path(0))


def test_rangefinder_on_terrain():
    """The beam is horizontal in the body frame: on a slope the robot tilts with the ground
    and the beam runs parallel to it (no reading); on high steps it meets the first riser
    above the sensor's height."""
    config = make({"kind": "slope", "slope_deg": 15.0})
    world = BatchWorld(config, [EpisodeSpec(seed=0)], nthread=1)
    assert np.isinf(world.range_ahead()[0])
    config = make({"kind": "steps", "rise_m": 0.04, "run_m": 0.2, "count": 5, "start_m": 0.3})
    world = BatchWorld(config, [EpisodeSpec(seed=0)], nthread=1)
    site = world.model.site("front_range_site").id
    data = mujoco.MjData(world.model)
    data.qpos[:] = world.qpos[0]
    mujoco.mj_kinematics(world.model, data)
    height = data.site_xpos[site][2]
    first = math.ceil(height / 0.04 - 1e-9)  # riser k (0-based) tops at (k + 1) * rise
    riser_s = 0.3 + (first - 1) * 0.2
    assert world.range_ahead()[0] == pytest.approx(riser_s + data.site_xpos[site][0], abs=0.01)


def test_bad_terrain_keys_are_one_line_errors(tmp_path, height_map):
    cases = {
        "kind: lava": "world.terrain.kind",
        "kind: steps\n  amplitude_m: 0.01": "world.terrain.amplitude_m: applies to kind "
                                            "heightfield, not steps",
        "kind: slope\n  difficulty: 2": "world.terrain.difficulty",
        "kind: slope\n  slope_deg: 60": "world.terrain.slope_deg",
        "kind: file": "world.terrain.path: kind file needs",
        "kind: file\n  path: heights.txt": "world.terrain.path: must end in .npy or .png",
        "kind: steps\n  count: 0": "world.terrain.count",
        "kind: blocks\n  wobble: 1": "world.terrain.wobble: unknown key",
    }
    for body, expected in cases.items():
        path = tmp_path / "c.yaml"
        path.write_text("world:\n  terrain:\n    " + body.replace("\n  ", "\n    ") + "\n")
        with pytest.raises(ConfigError) as info:
            load_config(path)
        assert len(info.value.problems) == 1, info.value.problems
        (line,) = info.value.problems
        assert line.startswith(f"{path}: {expected}") and "\n" not in line, line


def test_terrain_build_problems_name_the_key(tmp_path):
    missing = make({"kind": "file", "path": str(tmp_path / "none.npy")})
    with pytest.raises(ConfigError, match=r"^world\.terrain\.path: cannot read"):
        build_model(missing)
    bad = tmp_path / "cube.npy"
    np.save(bad, np.zeros((3, 3, 3)))
    with pytest.raises(ConfigError, match="must hold a 2-d array"):
        build_model(make({"kind": "file", "path": str(bad)}))
    with pytest.raises(ConfigError, match=r"world\.terrain\.resolution_m: .* samples"):
        build_model(make({"kind": "heightfield", "size_m": [40, 40], "resolution_m": 0.002}))
    with pytest.raises(ConfigError, match=r"world\.terrain\.block_m: would build"):
        build_model(make({"kind": "blocks", "size_m": [40, 40], "block_m": 0.05}))


def test_cli_reports_an_unreadable_height_map_as_a_config_problem(tmp_path):
    from typer.testing import CliRunner

    from hexgait.cli import app

    path = tmp_path / "c.yaml"
    path.write_text(f"world:\n  terrain: {{kind: file, path: {tmp_path / 'none.npy'}}}\n")
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: world.terrain.path: cannot "
                                                   "read"), result.output
