"""The baseline controllers (docs/controllers.md): each walks the basic-motion world without
collision and turns before the box; the tripod's fixed sequence and table switch; the CPG's
reflexes (search, position and load cues) and coupling, with numbers; reproducibility; the
config section's errors; `hexgait simulate` of the CPG config from the command line."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.gait.baselines import (
    NO_RECALL,
    SEARCH,
    STANCE,
    SWING,
    CpgController,
    TripodController,
    build_controller,
    stance_directions,
    stance_starts,
)
from hexgait.gait.controller import GaitController
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import PatternCodec, gait_pose_angles
from hexgait.names import LEGS, joint_index
from hexgait.reading import ConfigError

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs" / "controllers"
SWING_IDX = [joint_index(leg, "swing") for leg in LEGS]
LIFT_IDX = [joint_index(leg, "lift") for leg in LEGS]


@pytest.fixture(scope="module")
def tripod_config():
    return load_config(CONFIGS / "tripod.yaml")


@pytest.fixture(scope="module")
def cpg_config():
    return load_config(CONFIGS / "cpg.yaml")


def box_front_x(config):
    (box,) = config.world.obstacles
    return box.center[0] + box.size[0] / 2  # the face the robot walks towards (it faces -x)


# -- the basic-motion world -------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["tripod", "cpg"])
def test_baseline_walks_the_basic_motion_without_collision(kind):
    from hexgait.study.experiments.simulate import run_episode

    config = load_config(CONFIGS / f"{kind}.yaml")
    result = run_episode(config)
    s = result.summary
    assert not s.collided and not s.fell and not s.unstable
    assert s.first_turn_step is not None and s.first_turn_x_m > box_front_x(config)
    assert s.min_clearance_m > 0.05
    assert s.forward_after_turn and s.net_displacement_m > 1.0
    # the records: the baseline's gaits, no recall
    assert {r.gait for r in result.records} == {"forward", "turn_left"}
    assert all(math.isnan(r.similarity) and r.recall_status == NO_RECALL for r in result.records)


def test_cpg_runs_are_reproducible_alone_and_in_a_batch(cpg_config):
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.experiments.simulate import run_episode

    config = cpg_config.model_copy(update={"simulation": cpg_config.simulation.model_copy(
        update={"recall_steps": 120})})
    a, b = run_episode(config), run_episode(config)
    xy = np.array([[r.x, r.y] for r in a.records])
    assert np.array_equal(xy, [[r.x, r.y] for r in b.records])
    assert np.linalg.norm(xy[-1] - xy[0]) > 0.1  # it walked
    # the same episode twice in one batch (the controller keeps state per robot)
    spec = EpisodeSpec(seed=config.seed)
    run = run_episodes(config, [spec, spec], build_controller(config))
    batch_xy = np.array([s.pose[:, :2] for s in run.steps])  # (steps, 2, 2)
    assert np.array_equal(batch_xy[:, 0], xy) and np.array_equal(batch_xy[:, 1], xy)


# -- the factory and the interface ------------------------------------------------------------


def test_build_controller_follows_the_kind(config, tripod_config, cpg_config):
    assert isinstance(build_controller(config), GaitMemory)
    assert isinstance(build_controller(tripod_config), TripodController)
    assert isinstance(build_controller(cpg_config), CpgController)
    for c in (tripod_config, cpg_config):
        assert isinstance(build_controller(c), GaitController)


def test_a_baseline_refuses_a_batch_it_was_not_reset_for(tripod_config):
    c = build_controller(tripod_config)
    c.reset(2)
    with pytest.raises(ValueError, match="reset"):
        c.complete_batch(np.zeros((3, 12)), np.ones((3, 6), bool), np.full(3, 1.0))


# -- tripod -----------------------------------------------------------------------------------


def test_tripod_cycles_the_table_and_switches_at_the_shared_pose(tripod_config):
    c = build_controller(tripod_config)
    codec = PatternCodec.from_layout(tripod_config.layout)
    forward, turn = (gait_pose_angles(codec, g) for g in tripod_config.gaits)
    c.reset(1)

    def step(distance):
        done = c.complete_batch(np.zeros((1, 12)), np.ones((1, 6), bool), np.array([distance]))
        return c.pattern_name(int(done.nearest[0])), done.targets[0]

    far, near = 0.8, 0.2
    # from F1 (the start pose): F2, F3, F4, F1 ... while nothing is near
    for k in (1, 2, 3, 0, 1):
        name, target = step(far)
        assert name == f"F{(k - 1) % 4 + 1}" and np.array_equal(target, forward[k])
    # near at F2: no pose is shared there, so the forward table goes on to F3, F4 ...
    assert step(near)[0] == "F2"
    assert step(near)[0] == "F3"  # ... commands F4, which is T1
    name, target = step(near)
    assert name == "T1" and np.array_equal(target, turn[1])
    for k in (2, 3, 0):
        name, target = step(near)
        assert name == f"T{(k - 1) % 4 + 1}" and np.array_equal(target, turn[k])
    # clear again at T1 (= F4): forward from F1
    name, target = step(far)
    assert name == "F4" and np.array_equal(target, forward[0])


def test_tripod_commands_the_memorys_next_pose_on_clean_sensors(tripod_config, memory):
    """On the tables' own states the fixed sequence and the memory's recall agree."""
    c = build_controller(tripod_config)
    codec = memory.codec
    for index in range(len(memory.patterns.names)):
        gait = tripod_config.gaits[0 if index < 4 else 1]
        poses = gait_pose_angles(codec, gait)
        c.reset(1)
        c.table[:] = 0 if index < 4 else 1
        c.phase[:] = index % 4
        d = gait.distance_m
        done = c.complete_batch(poses[index % 4][None], np.ones((1, 6), bool), np.array([d]))
        recalled = memory.cue_of(index)
        assert np.array_equal(done.targets[0], codec.decode_next(memory.recall(recalled).state))


# -- cpg --------------------------------------------------------------------------------------


def test_stance_directions_and_starts_come_from_the_tables(config):
    forward, turn = config.gaits
    assert list(stance_directions(forward)) == [1, 1, 1, 1, 1, 1]
    # turn_left: the left legs push forward on the ground, the right ones backward
    assert list(stance_directions(turn)) == [-1, -1, -1, 1, 1, 1]
    # the feet come down at table phase 2 (L1, L3, R2) or 0 (L2, R1, R3): the tripods
    assert list(stance_starts(forward)) == [2, 0, 2, 0, 2, 0]


def cpg(config, **params):
    cfg = config.model_copy(update={"controller": config.controller.model_copy(update={
        "cpg": config.controller.cpg.model_copy(update=params)})})
    c = CpgController.from_config(cfg)
    c.reset(1)
    return c


def sensed(swing_deg, lift_deg=0.0):
    angles = np.zeros((1, 12))
    angles[0, SWING_IDX] = np.radians(swing_deg)
    angles[0, LIFT_IDX] = np.radians(lift_deg)
    return angles


def test_a_leg_that_finds_no_ground_extends_until_it_touches(cpg_config):
    c = cpg(cpg_config, search_deg_s=60.0, search_limit_deg=-20.0)
    p = cpg_config.controller.cpg
    dt = cpg_config.simulation.phase_s
    c.mode[0, 0] = SWING
    c.phi[0, 0] = 2 * math.pi - 1e-6  # the end of its swing
    touch = np.ones((1, 6), bool)
    touch[0, 0] = False  # L1 finds nothing
    lifts = []
    for _ in range(10):
        done = c.complete_batch(sensed(np.full(6, 20.0)), touch, np.array([1.0]))
        assert c.mode[0, 0] == SEARCH and c.phi[0, 0] == 2 * math.pi
        lifts.append(math.degrees(done.targets[0, LIFT_IDX[0]]))
        assert math.degrees(done.targets[0, SWING_IDX[0]]) == pytest.approx(20.0)  # at AEP
    # lift_down (0) minus 60 deg/s * dt a step, down to the limit
    expected = [max(0.0 - p.search_deg_s * dt * (k + 1), p.search_limit_deg) for k in range(10)]
    assert lifts == pytest.approx(expected)
    assert lifts[-1] == -20.0
    touch[0, 0] = True  # ground at last: stance, at the reach it found
    done = c.complete_batch(sensed(np.full(6, 20.0), -20.0), touch, np.array([1.0]))
    assert c.mode[0, 0] == STANCE and 0 < c.phi[0, 0] < 2 * math.pi * dt / p.period_s * 1.5
    assert math.degrees(done.targets[0, LIFT_IDX[0]]) == pytest.approx(-20.0)


def test_stance_ends_on_the_position_cue_with_the_load_cue(cpg_config):
    c = cpg(cpg_config, pep_margin_deg=4.0, min_support=3)
    p = cpg_config.controller.cpg
    end = 2 * math.pi * p.duty
    c.mode[0, :] = STANCE
    c.phi[0, :] = end  # the rhythm asks every leg to end its stance
    c.phi[0, 1:] = end - 1.0
    all_down = np.ones((1, 6), bool)
    swing = np.zeros(6)
    # L1 is still 10 deg in front of its posterior extreme (-20): it keeps pushing, held at
    # the stance end
    swing[0] = -10.0
    for _ in range(3):
        c.complete_batch(sensed(swing), all_down, np.array([1.0]))
        assert c.mode[0, 0] == STANCE and c.phi[0, 0] == end
    # at -17 deg it is within the 4 deg margin, but only 2 other feet carry the body
    swing[0] = -17.0
    two_others = all_down.copy()
    two_others[0, 1:4] = False
    c.complete_batch(sensed(swing), two_others, np.array([1.0]))
    assert c.mode[0, 0] == STANCE
    # with 5 other feet down it lifts off: swing begins
    done = c.complete_batch(sensed(swing), all_down, np.array([1.0]))
    assert c.mode[0, 0] == SWING and c.phi[0, 0] > end
    assert math.degrees(done.targets[0, LIFT_IDX[0]]) == cpg_config.layout.angles.lift_up_deg


def test_the_coupling_pulls_a_perturbed_leg_back_into_the_rhythm(cpg_config):
    errors = {}
    for k in (0.0, 4.0):
        c = cpg(cpg_config, coupling_per_s=k)
        c.psi = np.zeros(6)  # a rhythm that wants all six together (no tripod offsets)
        c.mode[0, :] = SWING  # swing phases all along: no holds
        c.phi[0, :] = 3.5
        c.phi[0, 0] += 0.4  # L1 ahead by 0.4 rad
        c.advance()
        errors[k] = float(c.phi[0, 0] - c.phi[0, 1:].mean())
    assert errors[0.0] == pytest.approx(0.4)
    # the error obeys e' = -K (1 + 1/5) sin(e): L1 is pulled back by K sin(e), each other leg
    # forward by K sin(e) / 5; Euler over one control period in the controller's substeps
    p = cpg_config.controller.cpg
    h = cpg_config.simulation.phase_s / p.substeps
    e = 0.4
    for _ in range(p.substeps):
        e -= h * 4.0 * 1.2 * math.sin(e)
    assert errors[4.0] == pytest.approx(e, abs=1e-12)
    assert errors[4.0] < 0.4 - 0.08  # a fifth of the error gone in 0.05 s


# -- the config section -----------------------------------------------------------------------


def test_a_bad_controller_kind_is_one_line(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("controller: {kind: pid}\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    (line,) = info.value.problems
    assert line.startswith(f"{path}: controller.kind") and "pid" in line
    assert all(k in line for k in ("associatron", "tripod", "cpg")) and "\n" not in line


def test_a_baseline_needs_a_walking_and_a_turning_gait(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("controller: {kind: tripod}\ngaits:\n  - name: forward\n"
                    "    patterns: [F1, F2]\n    distance_m: 0.8\n    legs: {L1: [UB, DF], "
                    "R2: [UB, DF], L3: [UB, DF], R1: [DF, UB], L2: [DF, UB], R3: [DF, UB]}\n"
                    "start: {pose: F1}\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    (line,) = info.value.problems
    assert f"{path}: controller.kind: 'tripod' needs a walking gait and a turning gait" in line


def test_cli_simulate_the_cpg_config(tmp_path):
    out = subprocess.run([sys.executable, "-m", "hexgait.cli", "simulate",
                          str(CONFIGS / "cpg.yaml"), "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert "collision: no" in out.stdout and "turning gait: first selected" in out.stdout
    (run_dir,) = (tmp_path / "r").iterdir()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["config"]["controller"]["kind"] == "cpg"
    assert manifest["summary"]["collided"] is False
    assert (run_dir / "similarity.png").exists() and (run_dir / "trajectory.png").exists()
    rows = (run_dir / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 1 + 720


# -- the CPG owns its control period ----------------------------------------------------------


def test_the_kind_alone_gives_the_cpg_its_control_period(tmp_path, cpg_config):
    from hexgait.config import default_config, with_overrides

    path = tmp_path / "c.yaml"
    path.write_text("controller: {kind: cpg}\n")
    alone = load_config(path)
    # the period is the controller's; the episode keeps the default's 120 x 0.3 s = 36 s
    assert alone.controller.cpg.control_period_s == 0.05
    assert (alone.simulation.phase_s, alone.simulation.recall_steps) == (0.05, 720)
    assert alone == cpg_config
    # an override set decides on its own keys (the dump it edits sets every key)
    assert with_overrides(default_config(), {"controller.kind": "cpg"}) == cpg_config
    assert with_overrides(default_config(), {"controller": {"kind": "cpg"}}) == cpg_config
    # a base that is already a CPG keeps its timing; a new period brings the phase along
    assert with_overrides(cpg_config, {"simulation.recall_steps": 40}).simulation.phase_s == 0.05
    slower = with_overrides(cpg_config, {"controller.cpg.control_period_s": 0.1})
    assert (slower.simulation.phase_s, slower.simulation.recall_steps) == (0.1, 360)
    # steps given by the user are kept; a run manifest's dump loads as it ran
    steps = with_overrides(default_config(), {"controller.kind": "cpg",
                                              "simulation.recall_steps": 100})
    assert (steps.simulation.phase_s, steps.simulation.recall_steps) == (0.05, 100)
    from hexgait.config import config_from_mapping
    assert config_from_mapping(cpg_config.model_dump(mode="json"), "manifest") == cpg_config


@pytest.mark.parametrize("how", ["file", "overrides"])
def test_a_cpg_config_with_another_phase_is_refused_in_one_line(tmp_path, how):
    from hexgait.config import default_config, with_overrides

    path = tmp_path / "c.yaml"
    path.write_text("controller: {kind: cpg}\nsimulation: {phase_s: 0.3}\n")
    with pytest.raises(ConfigError) as info:
        if how == "file":
            load_config(path)
        else:
            with_overrides(default_config(), {"controller.kind": "cpg", "simulation.phase_s": 0.3})
    (line,) = info.value.problems
    assert "\n" not in line and "simulation.phase_s: 0.3 differs from " \
        "controller.cpg.control_period_s = 0.05" in line and "set that" in line


def test_the_kind_alone_walks_as_the_cpg_config(tmp_path, cpg_config):
    from hexgait.config import with_overrides
    from hexgait.gait.paths import net_displacement
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    path = tmp_path / "c.yaml"
    path.write_text("controller: {kind: cpg}\n")
    nets = []
    for config in (load_config(path), cpg_config):
        short = with_overrides(config, {"simulation.recall_steps": 300})  # 15 s of 36
        run = run_episodes(short, [EpisodeSpec(seed=short.seed)], build_controller(short),
                           nthread=1)
        nets.append(net_displacement(run.world.path(0)[:, 1:3]))
    # at the memory's 0.3 s a command it walked 0.03 m in 36 s (issue 21)
    assert nets[0] > 0.5 and nets[0] == nets[1]
