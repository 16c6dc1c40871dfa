"""The closed loop in MuJoCo: gait speeds, the paper's basic motion, determinism, run folders."""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import default_config, load_config
from hexgait.gait.switching import turning_gaits
from hexgait.runs import COMPLETED, INCOMPLETE, read_manifest
from hexgait.sim.replay import replay_gait
from hexgait.study.experiments.simulate import run_episode, simulate

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def basic():
    return run_episode(default_config())


def test_forward_gait_walks_straight(config):
    r = replay_gait(config, "forward", 10.0)
    assert not r.fell
    assert r.forward_m >= 0.3
    assert abs(r.turned_deg) / r.forward_m < 10.0  # heading drift, degrees per metre


def test_turning_gait_turns_in_place(config):
    r = replay_gait(config, "turn_left", 10.0)
    assert not r.fell
    assert r.turned_deg >= 45.0  # counter-clockwise
    assert r.displacement_m < 0.1


def test_basic_motion(basic, config):
    s = basic.summary
    recs = basic.records
    turning = turning_gaits(config.gaits, config.layout)
    assert s.first_turn_step is not None, "the turning gait was never selected"
    k = s.first_turn_step
    # walks straight while the obstacle is out of range: heading stays near the start's
    before = [r for r in recs[2:k]]
    assert len(before) > 8
    for r in before:
        assert abs(math.remainder(r.yaw - math.pi, 2 * math.pi)) < math.radians(15)
        assert abs(r.y) < 0.1
    # selects turning once the obstacle is in range (the distance code reads "obstacle")
    # ... within one gait cycle: the switch waits for the pose both gaits share (docs/patterns.md)
    limit = max(config.layout.segments[2].thresholds_m)
    in_range = next(i for i, r in enumerate(recs) if r.distance_m < limit)
    assert in_range <= k <= in_range + 3
    assert recs[k].distance_m < limit
    assert recs[k].x > -0.99  # still in front of the box's near face
    # never touches the obstacle, does not fall
    assert not s.collided and not s.fell and not s.unstable
    assert s.min_clearance_m > 0.02
    # walks forward again after clearing it
    assert s.forward_after_turn
    after = [r.gait for r in recs[k:]]
    first_forward = next(i for i, g in enumerate(after) if g not in turning)
    assert all(g not in turning for g in after[first_forward:first_forward + 8])


def test_same_seed_same_trajectory(basic):
    again = run_episode(default_config())
    np.testing.assert_array_equal(again.path, basic.path)
    assert [r.pattern for r in again.records] == [r.pattern for r in basic.records]


def test_sensor_noise_follows_the_seed(config):
    short = config.model_copy(update={"simulation": config.simulation.model_copy(
        update={"recall_steps": 6})})
    a = run_episode(short.model_copy(update={"seed": 1}))
    b = run_episode(short.model_copy(update={"seed": 1}))
    assert [r.distance_m for r in a.records] == [r.distance_m for r in b.records]


def _short(tmp_path, steps=6, extra=""):
    path = tmp_path / "short.yaml"
    path.write_text(f"simulation: {{recall_steps: {steps}}}\n{extra}")
    return load_config(path)


def test_run_folder_contents_and_no_overwrite(tmp_path):
    cfg = _short(tmp_path)
    first = simulate(cfg, tmp_path / "results", echo=lambda *_: None)
    second = simulate(cfg, tmp_path / "results", echo=lambda *_: None)
    assert first != second and first.exists() and second.exists()
    for name in ("manifest.json", "trajectory.csv", "trajectory.png", "trajectory.svg",
                 "similarity.png", "path.csv"):
        assert (first / name).is_file(), name
    manifest = read_manifest(first)
    assert manifest["status"] == COMPLETED
    assert manifest["seed"] == 0
    assert manifest["physics_steps"] > 0 and manifest["wall_seconds"] > 0
    assert len(manifest["model_sha256"]) == 64
    assert manifest["versions"]["mujoco"] and manifest["versions"]["numba"]
    rows = list(csv.DictReader((first / "trajectory.csv").open()))
    assert len(rows) == 6
    assert {"t_s", "x_m", "y_m", "yaw_deg", "pattern", "similarity"} <= set(rows[0])


def test_interrupted_run_is_marked_incomplete(tmp_path, monkeypatch):
    import hexgait.gait.controller as controller

    cfg = _short(tmp_path, steps=20)
    real = controller.control_step
    calls = {"n": 0}

    def interrupt_after_five(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(controller, "control_step", interrupt_after_five)
    with pytest.raises(KeyboardInterrupt):
        simulate(cfg, tmp_path / "results", echo=lambda *_: None)
    (run_dir,) = (tmp_path / "results").iterdir()
    assert read_manifest(run_dir)["status"] == INCOMPLETE
    rows = list(csv.DictReader((run_dir / "trajectory.csv").open()))
    assert len(rows) == 5  # every finished step is on disk


def test_cli_simulate_default_prints_summary(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("simulation: {recall_steps: 8}\n")
    out = subprocess.run([sys.executable, "-m", "hexgait.cli", "simulate", str(cfg), "--out",
                          str(tmp_path / "r")], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert "walked" in out.stdout and "collision" in out.stdout and "fall" in out.stdout
    run_dir = Path(out.stdout.strip().splitlines()[-1].split("run folder: ")[1])
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == COMPLETED


def test_render_makes_snapshots_and_a_video_or_fails_in_one_line(tmp_path):
    from hexgait.study.views.video import GL_BACKENDS, _probe

    cfg = tmp_path / "c.yaml"
    cfg.write_text("simulation: {recall_steps: 2}\n")
    out = subprocess.run([sys.executable, "-m", "hexgait.cli", "simulate", str(cfg), "--out",
                          str(tmp_path / "r"), "--render", "--quiet"], capture_output=True,
                         text=True, cwd=REPO)
    if not any(_probe(b) is None for b in GL_BACKENDS):
        assert out.returncode == 1
        (line,) = out.stderr.strip().splitlines()
        assert "no OpenGL context" in line
        return
    assert out.returncode == 0, out.stderr
    (run_dir,) = (tmp_path / "r").iterdir()
    assert (run_dir / "snapshots.png").stat().st_size > 10_000
    manifest = read_manifest(run_dir)
    assert manifest["status"] == COMPLETED
    import imageio.v3 as iio

    frames = iio.imread(run_dir / "video.mp4")
    t = np.load(run_dir / "motion.npz")["t"]
    assert len(frames) == manifest["video"]["frames"] == int((t[-1] - t[0]) * 30 + 1e-9) + 1
    assert "video.mp4" in manifest["files"]  # inside the sealed folder, before the seal


def test_missing_model_names_where_it_looked(monkeypatch, tmp_path):
    import hexgait.sim.model as sim

    monkeypatch.setattr(sim, "__file__", str(tmp_path / "pkg" / "hexgait" / "sim" / "model.py"))
    monkeypatch.setattr(sim.resources, "files", lambda _pkg: tmp_path / "nowhere")
    with pytest.raises(sim.ModelNotFoundError) as info:
        sim.model_dir()
    assert "nowhere" in str(info.value) and "models" in str(info.value)


def test_timing_arithmetic_is_checked(config):
    from hexgait.sim.replay import timing_check

    assert timing_check(config) == []
    odd = config.model_copy(update={"simulation": config.simulation.model_copy(
        update={"phase_s": 0.301, "servo_speed_deg_s": 50.0})})
    notes = timing_check(odd)
    assert any("not a whole number" in n and "30 chunks" in n for n in notes)
    assert any("largest gait move (40 deg) takes 0.800 s" in n for n in notes)


def test_without_the_distance_hold_the_robot_clips_the_corner(config):
    """Why sensors.distance.hold_s exists (docs/simulation.md): the single narrow beam loses
    the box at its corner while the body is still in line with it."""
    no_hold = config.model_copy(update={"sensors": config.sensors.model_copy(update={
        "distance": config.sensors.distance.model_copy(update={"hold_s": 0.0})})})
    s = run_episode(no_hold).summary
    assert s.collided
    assert s.turn_selections > 1


def _with(config, **sections):
    """The config with some sections' keys replaced, e.g.
    _with(c, sensors={"distance_faults": {...}})."""
    data = config.model_dump(mode="json")
    for section, values in sections.items():
        for key, value in values.items():
            if isinstance(value, dict):
                data[section][key] = {**data[section][key], **value}
            else:
                data[section][key] = value
    from hexgait.config import config_from_mapping

    return config_from_mapping(data, "<test>")


def test_distance_faults_change_what_the_memory_sees(config, basic):
    short = _with(config, simulation={"recall_steps": 40})
    dropped = run_episode(_with(short, sensors={"distance_faults": {"dropout_rate": 1.0}}))
    assert all(r.distance_m == float("inf") for r in dropped.records)
    assert dropped.summary.first_turn_step is None  # the box is never seen: no turn
    ghosts = run_episode(_with(short, sensors={"distance_faults": {"spurious_rate": 1.0,
                                                                   "spurious_m": 0.15}}))
    assert all(r.distance_m == 0.15 for r in ghosts.records)
    # a spurious near reading everywhere turns at the first shared pose, long before the box
    assert ghosts.summary.first_turn_step is not None
    assert ghosts.summary.first_turn_step < basic.summary.first_turn_step


def test_a_randomized_simulate_is_reproducible_and_differs_from_the_nominal(config, basic):
    varied = _with(config, randomization={"in_simulate": True},
                   simulation={"recall_steps": 30})
    a, b = run_episode(varied), run_episode(varied)
    assert np.array_equal(a.path, b.path)
    nominal = run_episode(_with(config, simulation={"recall_steps": 30}))
    assert not np.array_equal(a.path, nominal.path)
    other_seed = run_episode(varied.model_copy(update={"seed": 1}))
    assert not np.array_equal(a.path, other_seed.path)
