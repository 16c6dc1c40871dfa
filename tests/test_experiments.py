"""The paper's experiments: recall (E1), the sensor-error sweep (E3, E4), claims, `check`,
interruption and resume, unstable episodes."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.runs import read_manifest
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.study.experiments.recall import first_full_step, run_recall
from hexgait.study.experiments.registry import check_run
from hexgait.study.experiments.sensor_sweep import run_sweep
from hexgait.study.measures.deviation import sample_aligned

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


def test_first_full_step():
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


MODELS = ("periodic", "random", "burst", "stuck")


def test_sweep_rows_claims_and_check(small, tmp_path):
    run_dir = run_sweep(small, tmp_path, **QUIET)
    rows = list(csv.DictReader((run_dir / "episodes.csv").open()))
    # per fault model: count mode k = 0, 2, 6 and interval mode 1, 5; two seeds each
    assert len(rows) == 4 * (3 + 2) * 2
    assert {r["fault_model"] for r in rows} == set(MODELS)
    basic = [float(r["mean_deviation_m"]) for r in rows if r["mode"] == "count" and r["k"] == "0"]
    assert basic == [0.0] * 8  # each seed's fault-free run against itself
    six = [float(r["mean_deviation_m"]) for r in rows
           if r["mode"] == "count" and r["k"] == "6" and r["fault_model"] == "periodic"]
    assert min(six) > 0.05  # all six sensors reversed: the walk departs from basic motion
    # random at n = 1 is periodic at n = 1 (both every recall): the same episodes
    same = {(r["k"], r["seed"]): r["mean_deviation_m"] for r in rows
            if r["mode"] == "count" and r["fault_model"] == "periodic"}
    assert same == {(r["k"], r["seed"]): r["mean_deviation_m"] for r in rows
                    if r["mode"] == "count" and r["fault_model"] == "random"}
    claims = read_manifest(run_dir)["claims"]
    assert [c["name"][:2] for c in claims] == ["E3", "E4"] * 4
    assert [c["fault_model"] for c in claims] == [m for m in MODELS for _ in (0, 1)]
    assert all({"p", "n", "rho_condition_means", "p_condition_means"} <= set(c) for c in claims)
    code, lines = check_run(run_dir)
    assert code == (0 if all(c["pass"] for c in claims) else 1)
    assert len(lines) == sum(not c["pass"] for c in claims)
    for model in MODELS:
        for name in (f"trajectories_{model}_count.png", f"trajectories_{model}_interval.svg",
                     f"deviation_{model}_count.png", f"deviation_{model}_interval.png"):
            assert (run_dir / name).is_file()
    assert (run_dir / "deviation_interval_models.png").is_file()


def test_seeds_are_independent_trials_with_t_intervals(tmp_path):
    """With the randomization on, the seeds of a faulty condition end in different places,
    and sweep.csv's interval is Student's t for n = 6 (2.5706 sd / sqrt(6))."""
    path = tmp_path / "six.yaml"
    path.write_text("simulation: {recall_steps: 40}\n"
                    "experiments:\n"
                    "  sweep: {fault_models: [random], counts: [0, 2], intervals: [3],\n"
                    "          seeds: 6, batch_episodes: 18}\n")
    run_dir = run_sweep(load_config(path), tmp_path / "r", **QUIET)
    table = list(csv.DictReader((run_dir / "sweep.csv").open()))
    episodes = list(csv.DictReader((run_dir / "episodes.csv").open()))
    faulty = [r for r in table if r["k"] != "0"]
    assert len(faulty) == 2
    for r in faulty:
        assert int(r["n"]) == 6 and int(r["distinct_outcomes"]) >= 5
        d = np.array([float(e["mean_deviation_m"]) for e in episodes
                      if (e["mode"], e["k"], e["interval"]) == (r["mode"], r["k"], r["interval"])])
        half = 2.570581836 * d.std(ddof=1) / np.sqrt(6)
        assert float(r["mean_deviation_m"]) == pytest.approx(d.mean(), abs=1e-6)
        assert float(r["mean_deviation_ci_high_m"]) - float(r["mean_deviation_m"]) == \
            pytest.approx(half, rel=1e-4)
    # the fault-free seeds vary too: different start poses, servos, friction
    reference = [r for r in table if r["k"] == "0"]
    assert all(int(r["distinct_outcomes"]) == 6 for r in reference)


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
