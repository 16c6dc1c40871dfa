"""The paper's experiments: recall (E1), the sensor-error sweep (E3, E4), claims, `check`,
interruption and resume, unstable episodes."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.runs import COMPLETED, INCOMPLETE, read_manifest
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.study.deviation import sample_aligned
from hexgait.study.experiments import (
    check_run,
    first_full_step,
    run_recall,
    run_sweep,
    spearman,
)

REPO = Path(__file__).resolve().parents[1]
QUIET = {"echo": lambda *_: None}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "small.yaml"
    path.write_text(
        "simulation: {recall_steps: 40}\n"
        "experiments:\n"
        "  recall: {poses: 6, steps: 12}\n"
        "  sweep: {counts: [0, 2, 6], intervals: [1, 5], seeds: 2, batch_episodes: 2}\n")
    return load_config(path)


def test_spearman_and_first_full_step():
    assert spearman(np.arange(5), np.arange(5) ** 2) == pytest.approx(1.0)
    assert spearman(np.arange(5), -np.arange(5)) == pytest.approx(-1.0)
    assert spearman(np.array([1, 2, 3, 4]), np.array([1, 3, 2, 4])) == pytest.approx(0.8)
    assert np.isnan(spearman(np.ones(4), np.arange(4)))
    assert first_full_step(np.array([0.5, 1.0, 0.8, 1.0, 1.0])) == 3
    assert first_full_step(np.array([1.0, 1.0])) == 0
    assert first_full_step(np.array([1.0, 0.9])) is None


def test_sample_aligned_deviation_is_time_aligned():
    t = np.arange(-2, 5, dtype=float)
    a = np.column_stack([t, t, np.zeros_like(t), np.zeros_like(t)])
    b = a.copy()
    b[:, 2] = np.where(t >= 0, 0.1 * t, 5.0)  # settling (t < 0) differences are ignored
    mean, final = sample_aligned(a, b)
    assert mean == pytest.approx(0.1 * np.arange(5).mean())
    assert final == pytest.approx(0.4)


def test_recall_writes_curves_and_claim(small, tmp_path):
    run_dir = run_recall(small, tmp_path, **QUIET)
    rows = list(csv.DictReader((run_dir / "similarity.csv").open()))
    assert len(rows) == 6 * 12
    assert {"pose", "step", "similarity", "pattern"} <= set(rows[0])
    for name in ("similarity.png", "similarity.svg", "poses.csv"):
        assert (run_dir / name).is_file()
    manifest = read_manifest(run_dir)
    (claim,) = manifest["claims"]
    assert set(claim) >= {"name", "value", "threshold", "pass"}
    poses = list(csv.DictReader((run_dir / "poses.csv").open()))
    within = sum(1 for p in poses if p["first_full_step"] != ""
                 and int(p["first_full_step"]) <= 10)
    assert claim["value"] == pytest.approx(within / 6)
    assert claim["pass"] == (within == 6)
    assert check_run(run_dir)[0] == (0 if claim["pass"] else 1)
    # the rate covers the batched loop alone (6 poses, each physics_steps long)
    assert 0 < manifest["experiment_seconds"] <= manifest["wall_seconds"]
    assert manifest["physics_steps_per_second"] == pytest.approx(
        manifest["physics_steps"] * 6 / manifest["experiment_seconds"], rel=1e-3)


def test_sweep_rows_claims_and_check(small, tmp_path):
    run_dir = run_sweep(small, tmp_path, **QUIET)
    rows = list(csv.DictReader((run_dir / "sweep.csv").open()))
    # count mode k = 0, 2, 6 and interval mode 1, 5, two seeds each
    assert len(rows) == (3 + 2) * 2
    assert set(rows[0]) >= {"mode", "k", "interval", "seed", "mean_deviation_m",
                            "final_error_m", "collided", "fell"}
    basic = [float(r["mean_deviation_m"]) for r in rows if r["mode"] == "count" and r["k"] == "0"]
    assert basic == [0.0, 0.0]  # the basic motion against itself
    six = [float(r["mean_deviation_m"]) for r in rows if r["mode"] == "count" and r["k"] == "6"]
    assert min(six) > 0.05  # all six sensors reversed: the walk departs from basic motion
    claims = read_manifest(run_dir)["claims"]
    assert [c["name"][:9] for c in claims] == ["deviation", "deviation"]
    code, lines = check_run(run_dir)
    assert code == (0 if all(c["pass"] for c in claims) else 1)
    assert len(lines) == sum(not c["pass"] for c in claims)
    for name in ("trajectories_count.png", "trajectories_interval.svg", "deviation_count.png",
                 "deviation_interval.png"):
        assert (run_dir / name).is_file()


def test_interrupted_sweep_resumes_to_the_same_numbers(small, tmp_path, monkeypatch):
    import hexgait.study.experiments as experiments

    whole = run_sweep(small, tmp_path / "whole", **QUIET)
    real = experiments.run_episodes
    calls = {"n": 0}

    def stop_on_third_batch(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(experiments, "run_episodes", stop_on_third_batch)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(small, tmp_path / "cut", **QUIET)
    (cut,) = (tmp_path / "cut").iterdir()
    assert read_manifest(cut)["status"] == INCOMPLETE
    done = sorted(p.name for p in (cut / "episodes").glob("*.npz"))
    assert done == ["k0_i1.npz", "k2_i1.npz"]  # two finished batches, one condition each
    assert len(list(csv.DictReader((cut / "sweep.csv").open()))) == 3 * 2  # k2_i1 twice

    monkeypatch.setattr(experiments, "run_episodes", real)
    calls["n"] = 0
    run_sweep(small, resume=cut, **QUIET)
    manifest = read_manifest(cut)
    assert manifest["status"] == COMPLETED and len(manifest["resumed"]) == 1
    assert (cut / "sweep.csv").read_text() == (whole / "sweep.csv").read_text()
    assert manifest["claims"] == read_manifest(whole)["claims"]


def test_unstable_episode_is_recorded_and_the_rest_go_on(config, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it runs
    angles = np.zeros(12)
    angles[3] = np.nan  # a state MuJoCo cannot integrate
    run = run_episodes(config, [EpisodeSpec(seed=0), EpisodeSpec(seed=1, joint_angles=angles)],
                       steps=4, nthread=1)
    world = run.world
    assert list(world.unstable) == [False, True]
    assert list(world.active) == [True, False]
    assert len(world.path(0)) > 50 and len(world.path(1)) <= 1


def _hexgait(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "hexgait.cli", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_check_exit_codes(tmp_path, small):
    assert _hexgait("check", str(tmp_path)).returncode == 2  # no manifest
    run_dir = run_recall(small, tmp_path / "r", **QUIET)
    out = _hexgait("check", str(run_dir))
    manifest = read_manifest(run_dir)
    assert out.returncode == (0 if manifest["claims"][0]["pass"] else 1)
    # a failing claim: rewrite the manifest's claim
    import json

    manifest["claims"][0]["pass"] = False
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    out = _hexgait("check", str(run_dir))
    assert out.returncode == 1
    assert out.stderr.strip().startswith("FAIL: every pose reaches 100 % similarity")


def test_cli_sweep_resume_rejects_a_non_run(tmp_path):
    out = _hexgait("sweep-sensor-errors", "--resume", str(tmp_path), "--quiet")
    assert out.returncode == 2 and "not a hexgait run" in out.stderr
