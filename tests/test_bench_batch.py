"""The batch benchmark's growth row runs and says what it measured (its speed is measured
by running the benchmark, docs/benchmarks.md, never asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_a_growth_row_counts_the_physics_it_timed_and_the_memory_it_held():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_batch.py"), "--point",
                          "4", "--steps", "2", "--terrain", "flat", "--threads", "1",
                          "--repeat", "2"], capture_output=True, text=True, check=True,
                         cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    row = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"episodes", "closed_loop_steps_per_s", "bare_replay_steps_per_s", "ratio",
            "peak_rss_mb"} <= set(row)
    # 4 episodes x (0.5 s settling + 2 recalls x 0.3 s) at 2 ms a step
    assert row["episodes"] == 4 and row["physics_steps_total"] == 4 * (250 + 2 * 150)
    assert row["ratio"] > 0 and row["peak_rss_mb"] > 50 and row["memory_per_episode_kb"] > 0
    # the ratio is the median of the back-to-back pairs' ratios, one a pair
    assert len(row["ratio_pairs"]) == 2 and all(r > 0 for r in row["ratio_pairs"])
    assert row["ratio"] == np.median(row["ratio_pairs"])
    # the loop's own physics time is a part of its time
    assert 0 < row["physics_share_in_loop"] < 1
    assert row["unstable_episodes"] == 0


def test_the_replay_steps_exactly_the_simulations_the_loop_stepped():
    """A run whose episodes stop early (here: all but one made unstable after the second
    chunk) is replayed on those simulations only, and its step count is what was stepped."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_batch
    finally:
        sys.path.pop(0)
    from hexgait.config import _default_mapping, _merge, config_from_mapping
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import BatchWorld
    from hexgait.study.experiments.recall import recall_setup

    config = config_from_mapping(_merge(_default_mapping(), {
        "simulation": {"settle_s": 0.0},
        "experiments": {"recall": {"poses": 3, "steps": 1}}}), "test")
    run_config, memory, model, specs = recall_setup(config)
    original = BatchWorld._chunk

    def chunk(self):
        original(self)
        if self.chunks == 2:
            self._mark_unstable(np.array([0, 2]))

    BatchWorld._chunk = chunk
    try:
        log, restore = bench_batch.record_controls(BatchWorld)
        try:
            run = run_episodes(run_config, specs, memory, steps=1, nthread=1, model=model)
        finally:
            restore()
    finally:
        BatchWorld._chunk = original
    substeps = run_config.simulation.control_substeps
    chunks = run.world.chunks
    assert chunks == 30 and len(log["ids"]) == chunks
    assert log["ids"][0] is None and log["ids"][1] is None
    assert all(list(ids) == [1] for ids in log["ids"][2:])
    assert bench_batch.replayed_steps(log, substeps) == substeps * (2 * 3 + (chunks - 2))
    # the randomized episodes' own servo gains and foot friction go with the controls, and
    # the replay ends where the run ended, to the bit; without them it does not
    assert set(log["model"]) == {"actuator_gainprm", "actuator_biasprm", "geom_friction"}
    final = run.world.physics.state()
    assert bench_batch.replay(model, 1, log, substeps, final) > 0
    with pytest.raises(RuntimeError,
                       match=r"not the closed loop's physics: simulations \[0, 1, 2\]"):
        bench_batch.replay(model, 1, {**log, "model": {}}, substeps, final)


def test_marginal_memory_is_the_growth_over_the_episodes_added():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_batch
    finally:
        sys.path.pop(0)
    rows = [{"episodes": 10, "held_mb": 3.0}, {"episodes": 100, "held_mb": 24.0},
            {"episodes": 1000, "held_mb": 234.0}]
    bench_batch.marginal_memory(rows)
    assert "marginal_memory_per_episode_kb" not in rows[0]  # nothing before the first row
    assert rows[1]["marginal_memory_per_episode_kb"] == (24.0 - 3.0) * 1024 / 90
    assert rows[2]["marginal_memory_per_episode_kb"] == (234.0 - 24.0) * 1024 / 900
