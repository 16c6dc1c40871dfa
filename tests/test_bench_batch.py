"""The batch benchmark's growth row runs and says what it measured (its speed is measured
by running the benchmark, docs/benchmarks.md, never asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_a_growth_row_counts_the_physics_it_timed_and_the_memory_it_held():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_batch.py"), "--point",
                          "4", "--steps", "2", "--terrain", "flat", "--threads", "1",
                          "--repeat", "1"], capture_output=True, text=True, check=True,
                         cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    row = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"episodes", "closed_loop_steps_per_s", "bare_replay_steps_per_s", "ratio",
            "peak_rss_mb"} <= set(row)
    # 4 episodes x (0.5 s settling + 2 recalls x 0.3 s) at 2 ms a step
    assert row["episodes"] == 4 and row["physics_steps_total"] == 4 * (250 + 2 * 150)
    assert row["ratio"] > 0 and row["peak_rss_mb"] > 50 and row["memory_per_episode_kb"] > 0
