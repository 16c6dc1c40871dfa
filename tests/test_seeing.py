"""Seeing and using runs (docs/seeing.md): the leg-level records of a run folder, the gait
diagram and gait-coloured top view, video, the exported world, load_run, compare-runs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.gait.patterns import PatternCodec
from hexgait.names import (
    ANGLE_COLUMNS,
    COMMAND_COLUMNS,
    CONTACT_COLUMNS,
    JOINTS,
    REVERSED_COLUMNS,
    TOUCH_SENSORS,
)
from hexgait.study.experiments.simulate import simulate

STEPS = 12


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory):
    """A short simulate run folder (12 recalls, 3.6 s after settling)."""
    tmp = tmp_path_factory.mktemp("seeing")
    cfg_file = tmp / "short.yaml"
    cfg_file.write_text(f"simulation: {{recall_steps: {STEPS}}}\n")
    config = load_config(cfg_file)
    return config, cfg_file, simulate(config, tmp / "results", echo=lambda *_: None)


def _rows(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_trajectory_has_one_touch_column_a_leg(sim_run):
    _, _, run = sim_run
    rows = _rows(run / "trajectory.csv")
    assert len(rows) == STEPS
    header = list(rows[0])
    assert header[:11] == ["step", "t_s", "x_m", "y_m", "yaw_deg", "pattern", "gait", "similarity",
                           "next_similarity", "recall_steps", "recall_status"]
    assert header[11:] == [*TOUCH_SENSORS, *REVERSED_COLUMNS, "distance_m"]
    assert TOUCH_SENSORS[0] == "L1_touch" and REVERSED_COLUMNS[-1] == "R3_touch_reversed"
    assert {r[c] for r in rows for c in (*TOUCH_SENSORS, *REVERSED_COLUMNS)} <= {"0", "1"}
    # the start pose F1 stands on one tripod (L1, R2, L3 down... as the gait table says) and
    # some leg changes contact between recalls: the columns are not constant
    assert len({tuple(r[c] for c in TOUCH_SENSORS) for r in rows}) > 1


def test_joints_hold_sensed_and_commanded_angles_and_contact(sim_run):
    config, _, run = sim_run
    rows = _rows(run / "joints.csv")
    steps = _rows(run / "trajectory.csv")
    assert list(rows[0]) == ["step", "t_s", *ANGLE_COLUMNS, *COMMAND_COLUMNS, *CONTACT_COLUMNS]
    assert ANGLE_COLUMNS[0] == "L1_swing_deg" and COMMAND_COLUMNS[1] == "L1_lift_cmd_deg"
    assert [r["step"] for r in rows] == [s["step"] for s in steps]
    codec = PatternCodec.from_layout(config.layout)
    from hexgait.gait.patterns import build_patterns

    patterns = build_patterns(config.gaits, codec)
    for row, step in zip(rows, steps, strict=True):
        # the command is the recalled pattern's next pose (every recall here converges)
        k = patterns.index(step["pattern"])
        want = codec.pose_angles(patterns.next_poses[k])
        got = np.array([float(row[c]) for c in COMMAND_COLUMNS])  # degrees, at 1e-4 deg
        np.testing.assert_allclose(got, np.degrees(want), atol=0.5e-4)
        # the contact is the switch before faults: what the memory saw xor what faults changed
        for leg_touch, rev, contact in zip(TOUCH_SENSORS, REVERSED_COLUMNS, CONTACT_COLUMNS,
                                           strict=True):
            assert int(row[contact]) == int(step[leg_touch]) ^ int(step[rev])
    # the sensed angles of the next recall are near the previous command (servos at speed)
    later = np.array([[float(r[c]) for c in ANGLE_COLUMNS] for r in rows[1:]])
    commanded = np.array([[float(r[c]) for c in COMMAND_COLUMNS] for r in rows[:-1]])
    assert np.max(np.abs(later - commanded)) < 8


def test_motion_npz_is_the_state_at_the_path_samples(sim_run):
    config, _, run = sim_run
    motion = np.load(run / "motion.npz")
    path = np.loadtxt(run / "path.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(motion["t"], path[:, 0], atol=1e-6)
    np.testing.assert_allclose(np.diff(motion["t"]), config.simulation.path_every_s, atol=1e-9)
    from hexgait.sim.model import build_model

    model = build_model(config)
    assert motion["qpos"].shape == (len(path), model.nq)
    assert list(motion["joints"]) == list(JOINTS) and motion["contact"].shape == (len(path), 6)
    # replaying the stored qpos puts the torso where path.csv says it was
    import mujoco

    data = mujoco.MjData(model)
    for i in (0, len(path) // 2, len(path) - 1):
        data.qpos[:] = motion["qpos"][i]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.xpos[model.body("torso").id][:2], path[i, 1:3],
                                   atol=0.03)


def test_every_robot_run_folder_has_the_gait_figures(sim_run):
    _, _, run = sim_run
    for stem in ("trajectory", "gait", "similarity"):
        assert (run / f"{stem}.png").stat().st_size > 5_000, stem
        assert (run / f"{stem}.svg").is_file(), stem


def test_gait_diagram_bars_are_the_stance_intervals():
    from hexgait.study.views.plots import gait_diagram_figure

    t = np.arange(6) * 0.5
    contact = np.zeros((6, 6), dtype=bool)
    contact[[0, 1, 3], 0] = True  # L1 in stance from 0 to 1 s and from 1.5 to 2 s
    fig = gait_diagram_figure(t, contact, recall_t=[0.0, 1.0], gaits=["forward", "turn_left"],
                              turning=frozenset({"turn_left"}), t_end=3.0)
    (ax,) = fig.axes
    bars = [c for c in ax.collections if c.get_label() == "stance"]
    (l1,) = bars  # only L1 has stance
    spans = sorted((round(p.get_extents().x0, 6), round(p.get_extents().x1, 6))
                   for p in l1.get_paths())
    assert spans == [(0.0, 1.0), (1.5, 2.0)]
    assert [line.get_xdata()[0] for line in ax.lines] == [1.0]  # the switch to turning


def test_gait_in_force_is_the_latest_recall():
    from hexgait.study.views.plots import gait_at

    assert gait_at([-0.1, 0.0, 0.29, 0.3, 9.0], [0.0, 0.3], ["forward", "turn_left"]) == [
        "", "forward", "forward", "turn_left", "turn_left"]


# -- video ----------------------------------------------------------------------------------
REPO = __import__("pathlib").Path(__file__).resolve().parents[1]
HEXGAIT = [__import__("sys").executable, "-m", "hexgait.cli"]


def _gl_works() -> bool:
    from hexgait.study.views.video import GL_BACKENDS, _probe

    return any(_probe(b) is None for b in GL_BACKENDS)


needs_gl = pytest.mark.skipif(not _gl_works(), reason="no EGL or OSMesa here (.ci/run "
                                                       "installs them)")


def _run(*args, env=None):
    import os
    import subprocess

    return subprocess.run([*HEXGAIT, *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, env={**os.environ, **(env or {})}, timeout=600)


def test_frame_times_are_real_time():
    from hexgait.study.views.video import frame_times, nearest_samples

    t = np.arange(-0.5, 1.02, 0.02)  # -0.5 .. 1.0 s
    times = frame_times(t, 10)
    assert len(times) == 16 and times[0] == -0.5 and times[-1] == pytest.approx(1.0)
    np.testing.assert_array_equal(nearest_samples(t, np.array([-0.5, -0.489, 0.031, 5.0])),
                                  [0, 1, 27, len(t) - 1])


@pytest.mark.parametrize("size", ["640", "641x480", "16x16", "axb"])
def test_render_refuses_bad_sizes(size, sim_run):
    out = _run("render", sim_run[2], "--size", size, "--out", "/nonexistent/x.mp4")
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: --size")


def test_render_of_a_run_robot_folder_says_why(tmp_path):
    from hexgait.config import default_config
    from hexgait.runs import open_run

    with open_run(tmp_path, "run-robot", default_config()) as run:
        pass
    out = _run("render", run.path)
    assert out.returncode == 2
    assert "no simulated state" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_without_gl_render_and_simulate_render_fail_in_one_line(tmp_path, sim_run):
    env = {"MUJOCO_GL": "no-such-backend"}
    out = _run("render", sim_run[2], "--out", tmp_path / "v.mp4", env=env)
    assert out.returncode == 1 and not (tmp_path / "v.mp4").exists()
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: no OpenGL context") and "no-such-backend" in line
    out = _run("simulate", sim_run[1], "--render", "--out", tmp_path / "r", env=env)
    assert out.returncode == 1
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: --render: no OpenGL context")
    assert not (tmp_path / "r").exists()  # failed before a run folder was made


@needs_gl
def test_render_writes_an_mp4_with_a_frame_per_step_of_real_time(tmp_path, sim_run):
    import imageio.v3 as iio

    _, _, run = sim_run
    out = _run("render", run, "--out", tmp_path / "walk.mp4", "--fps", 4, "--size",
               "96x64", "--camera", "top", "--quiet")
    assert out.returncode == 0, out.stderr
    path = np.loadtxt(run / "path.csv", delimiter=",", skiprows=1)
    want = int(np.floor((path[-1, 0] - path[0, 0]) * 4 + 1e-9)) + 1  # 4.1 s: 17 frames
    frames = iio.imread(tmp_path / "walk.mp4")
    assert frames.shape == (want, 64, 96, 3)
    assert f"{want} frames" in out.stdout
    assert frames.std() > 5  # not a blank picture
    # never over an existing file
    again = _run("render", run, "--out", tmp_path / "walk.mp4", "--fps", 4)
    assert again.returncode == 2 and "refusing to overwrite" in again.stderr


# -- the world, load_run, compare-runs, replay --------------------------------------------------


def test_export_world_compiles_with_the_obstacles_and_the_start(tmp_path, sim_run):
    import mujoco

    config, cfg_file, _ = sim_run
    out = _run("export-world", cfg_file, "--out", tmp_path / "scene.xml")
    assert out.returncode == 0, out.stderr
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    from hexgait.sim.model import build_model

    ours = build_model(config)
    assert (model.nq, model.nbody, model.ngeom, model.nsensor) == (
        ours.nq, ours.nbody, ours.ngeom, ours.nsensor)
    (box,) = config.world.obstacles
    body = model.body("obstacle_0")
    np.testing.assert_allclose(body.pos[:2], box.center)
    np.testing.assert_allclose(model.geom("obstacle_0").size[:2], np.asarray(box.size) / 2)
    assert model.opt.timestep == config.simulation.timestep_s
    start = model.key("start").qpos
    np.testing.assert_allclose(start[:2], config.start.position)
    again = _run("export-world", cfg_file, "--out", tmp_path / "scene.xml")
    assert again.returncode == 2 and "refusing to overwrite" in again.stderr


def test_load_run_gives_named_leg_columns(sim_run):
    import hexgait

    config, _, run_dir = sim_run
    run = hexgait.load_run(run_dir)
    assert run.command == "simulate" and run.config == config
    assert list(run.trajectory.dtype.names[11:17]) == list(TOUCH_SENSORS)
    assert run.trajectory["L1_touch"].dtype.kind == "i"
    assert run.trajectory["pattern"][0] == "F1"
    assert list(run.joints.dtype.names[2:14]) == list(ANGLE_COLUMNS)
    assert len(run.joints) == STEPS and len(run.path) == len(run.motion["t"])
    assert run.summary["recall_steps"] == STEPS
    # yaw in degrees in the file, in radians in path_array (what the figures use)
    np.testing.assert_allclose(np.radians(run.path["yaw_deg"]), run.path_array()[:, 3])
    from matplotlib.figure import Figure

    from hexgait.study.views import plots

    assert isinstance(plots.run_gait_diagram(run), Figure)
    assert isinstance(plots.run_trajectory_figure(run), Figure)
    assert run.sweep is None and "sweep" not in run.tables
    from hexgait.study.rundata.data import RunDataError

    with pytest.raises(RunDataError, match=r"has no sweep\.csv"):
        run.table("sweep")


def test_import_hexgait_stays_light():
    import subprocess
    import sys

    code = ("import sys, hexgait; hexgait.__version__; "
            "print(sorted(m for m in ('mujoco', 'matplotlib', 'pandas', 'numba') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=REPO, check=True)
    assert out.stdout.strip() == "[]"


def test_compare_runs_tables_and_figures(tmp_path, sim_run):
    _, _, first = sim_run
    other_cfg = tmp_path / "other.yaml"
    other_cfg.write_text(f"simulation: {{recall_steps: {STEPS}}}\nseed: 3\n")
    second = simulate(load_config(other_cfg), tmp_path / "r", echo=lambda *_: None)
    out = _run("compare-runs", first, second, "--out", tmp_path / "c", "--quiet")
    assert out.returncode == 0, out.stderr
    (folder,) = (tmp_path / "c").iterdir()
    runs = _rows(folder / "runs.csv")
    assert [r["run"] for r in runs] == [first.name, second.name]
    assert [r["seed"] for r in runs] == ["0", "3"]
    assert [d["key"] for d in _rows(folder / "config_diff.csv")] == ["seed"]
    deviations = _rows(folder / "deviations.csv")
    assert float(deviations[0]["time_aligned_mean_m"]) == 0.0  # the first against itself
    # the other seed's sensor noise moves it, but not far in 3.6 s
    from hexgait.study.measures.deviation import time_aligned

    a = np.loadtxt(first / "path.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(second / "path.csv", delimiter=",", skiprows=1)
    want = time_aligned(a[a[:, 0] >= 0], b[b[:, 0] >= 0])
    assert float(deviations[1]["time_aligned_mean_m"]) == pytest.approx(want.mean_m)
    for stem in ("trajectories", "similarity", "gait"):
        assert (folder / f"{stem}.png").is_file(), stem
    assert _run("check", folder).returncode == 0
    alone = _run("compare-runs", first)
    assert alone.returncode == 2 and "at least two" in alone.stderr


def test_replay_without_a_display_says_so_in_one_line(sim_run):
    out = _run("replay", sim_run[2], env={"DISPLAY": "", "WAYLAND_DISPLAY": ""})
    assert out.returncode == 1
    (line,) = out.stderr.strip().splitlines()
    assert "needs a display" in line and "hexgait render" in line


def test_the_worked_example_runs(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "examples/notebook_tour.py", str(tmp_path)],
                         capture_output=True, text=True, cwd=REPO, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "first turn at recall 19" in out.stdout  # the basic motion's, as in the README
    assert all((tmp_path / f"tour_{n}.png").stat().st_size > 5_000
               for n in ("gait", "trajectory", "similarity"))
