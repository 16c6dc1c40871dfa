"""The deviation measures (hexgait.study.measures.deviation) and `hexgait compare` (E5)."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.runs import COMPLETED, read_manifest
from hexgait.study.experiments.compare import CompareError, compare, load_measured
from hexgait.study.experiments.simulate import simulate
from hexgait.study.measures.deviation import distances_to_polyline, path_distance, time_aligned

REPO = Path(__file__).resolve().parents[1]


def line(t, vx=0.1, y=0.0):
    t = np.asarray(t, dtype=float)
    return np.column_stack([t, vx * t, np.full_like(t, y)])


def test_identical_trajectories_deviate_by_nothing():
    a = line(np.linspace(0, 10, 11))
    d = time_aligned(a, a)
    assert (d.mean_m, d.max_m, d.final_m) == (0.0, 0.0, 0.0)
    assert (d.t_start_s, d.t_end_s, d.samples) == (0.0, 10.0, 501)


def test_a_parallel_path_deviates_by_its_offset():
    d = time_aligned(line(np.linspace(0, 10, 11)), line(np.linspace(0, 10, 37), y=0.05))
    assert d.mean_m == pytest.approx(0.05) and d.max_m == pytest.approx(0.05)
    assert d.final_m == pytest.approx(0.05)


def test_a_slower_robot_on_the_same_line():
    # same line, half the speed: at time t the distance is 0.05 t; time-aligned sees it,
    # the path shape does not
    a, b = line(np.linspace(0, 10, 101)), line(np.linspace(0, 10, 101), vx=0.05)
    d = time_aligned(a, b, dt=0.5)
    assert d.max_m == pytest.approx(0.5) and d.final_m == pytest.approx(0.5)
    assert d.mean_m == pytest.approx(0.25)  # the mean of 0.05 t over [0, 10]
    assert path_distance(a, b).max_m == pytest.approx(0.0, abs=1e-12)


def test_interpolation_onto_common_times():
    # b covers only [2, 4] and jumps sideways; a is sampled coarsely: linear interpolation
    a = np.array([[0.0, 0.0, 0.0], [10.0, 1.0, 0.0]])
    b = np.array([[2.0, 0.2, 0.0], [4.0, 0.4, 0.3]])
    d = time_aligned(a, b, dt=1.0)
    assert (d.t_start_s, d.t_end_s, d.samples) == (2.0, 4.0, 3)
    assert d.final_m == pytest.approx(0.3) and d.max_m == pytest.approx(0.3)
    assert d.mean_m == pytest.approx((0.0 + 0.15 + 0.3) / 3)


def test_no_overlap_and_bad_input():
    with pytest.raises(ValueError, match="do not overlap"):
        time_aligned(line([0, 1]), line([2, 3]))
    with pytest.raises(ValueError, match="increase strictly"):
        time_aligned(line([0, 1]), line([1, 1]))
    with pytest.raises(ValueError, match="at least 2 samples"):
        time_aligned(line([0]), line([0, 1]))


def test_distances_to_a_polyline():
    square = np.array([[0, 0], [1, 0], [1, 1]], dtype=float)
    points = np.array([[0.5, 0.2], [1.5, 0.5], [2.0, 2.0], [-1, 0]])
    np.testing.assert_allclose(distances_to_polyline(points, square),
                               [0.2, 0.5, np.hypot(1, 1), 1.0])


# -- the command --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sim")
    cfg_file = folder / "c.yaml"
    cfg_file.write_text("simulation: {recall_steps: 12}\n")
    return simulate(load_config(cfg_file), folder / "results", echo=lambda _: None)


def _measured_from(run_dir, path, dy=0.0, dt_shift=0.0, every=3):
    sim = np.loadtxt(run_dir / "path.csv", delimiter=",", skiprows=1)
    sim = sim[sim[:, 0] >= 0][::every]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["t", "x", "y", "confidence"])
        for t, x, y, _ in sim:
            writer.writerow([f"{t + dt_shift:.4f}", f"{x:.5f}", f"{y + dy:.5f}", "0.9"])
    return path


def test_compare_writes_figure_and_deviation(sim_run, tmp_path):
    measured = _measured_from(sim_run, tmp_path / "video.csv", dy=0.04)
    out = compare(sim_run, measured, tmp_path / "results", echo=lambda _: None)
    manifest = read_manifest(out)
    assert manifest["status"] == COMPLETED
    aligned = manifest["summary"]["time_aligned"]
    assert aligned["mean_m"] == pytest.approx(0.04, abs=0.002)
    assert aligned["final_m"] == pytest.approx(0.04, abs=0.002)
    assert manifest["summary"]["path_distance"]["max_m"] <= 0.04 + 1e-5  # CSV rounding
    for name in ("compare.png", "compare.svg", "distances.csv"):
        assert (out / name).is_file()
    assert len(manifest["measured_sha256"]) == 64


def test_compare_offset_aligns_clocks(sim_run, tmp_path):
    measured = _measured_from(sim_run, tmp_path / "late.csv", dt_shift=5.0)
    shifted = compare(sim_run, measured, tmp_path / "r", offset_s=-5.0, echo=lambda _: None)
    assert read_manifest(shifted)["summary"]["time_aligned"]["mean_m"] < 0.005


@pytest.mark.parametrize(("text", "message"), [
    ("time,x,y\n0,0,0\n1,1,1\n", "missing column(s) t"),
    ("t,x,y\n0,0,0\n", "needs at least 2 rows"),
    ("t,x,y\n0,0,0\n1,a,1\n", "line 3: t, x, y must be numbers"),
    ("t,x,y\n0,0,0\n0,1,1\n", "two rows have the same time"),
])
def test_measured_csv_errors(tmp_path, text, message):
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(CompareError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_measured(path)


def test_cli_compare_errors_in_one_line(sim_run, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,0\n")
    cmd = [sys.executable, "-m", "hexgait.cli", "compare", str(sim_run),
           "--measured", str(bad), "--out", str(tmp_path / "r")]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 2
    assert out.stderr.strip() == f"error: {bad}: missing column(s) y; the header must name " \
                                 "t, x, y (found: t, x)"
    out = subprocess.run([*cmd[:4], str(tmp_path), *cmd[5:]], capture_output=True, text=True,
                         cwd=REPO)
    assert out.returncode == 2 and "not a run folder" in out.stderr
    assert "Traceback" not in out.stderr
