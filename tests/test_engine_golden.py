"""The four experiment commands on the one engine give the very files they gave before it:
small golden runs of `recall`, `sweep-sensor-errors`, `sweep` and `benchmark`, made with the
commands as they were before the engine (tests/golden/engine/README.md), compared byte for
byte at two chunk sizes each, and once on a 2-worker Dask LocalCluster."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.runs import read_manifest

GOLDEN = Path(__file__).parent / "golden" / "engine"
GRID = ["--grid", "memory.learning=orthogonal,correlation",
        "--grid", "sensors.touch_faults.reversed=0,2", "--seeds", "2"]


def _run(tmp_path: Path, name: str, *args: str) -> Path:
    out = tmp_path / name
    result = CliRunner().invoke(app, [*args, "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    (run_dir,) = out.iterdir()
    assert read_manifest(run_dir)["status"] == "COMPLETED"
    return run_dir


def _config(tmp_path: Path, name: str, **experiments) -> str:
    """The golden config with some `experiments` keys changed (the chunking)."""
    data = yaml.safe_load((GOLDEN / name).read_text())
    for key, values in experiments.items():
        data["experiments"][key].update(values)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _same_files(run_dir: Path, golden: str, *files: str) -> None:
    for name in files:
        assert (run_dir / name).read_bytes() == (GOLDEN / golden / name).read_bytes(), name
    claims = json.loads((GOLDEN / golden / "claims.json").read_text())
    assert read_manifest(run_dir).get("claims", []) == claims


def _without_chunk(path: Path) -> list[list[str]]:
    """The rows of a grid table without its `chunk` column (which names the chunking)."""
    rows = list(csv.reader(io.StringIO(path.read_text(), newline="")))
    drop = rows[0].index("chunk")
    return [r[:drop] + r[drop + 1:] for r in rows]


@pytest.mark.parametrize("batch_poses", [5, 2])
def test_recall_gives_the_golden_files(tmp_path, batch_poses):
    config = _config(tmp_path, "recall.yaml", recall={"batch_poses": batch_poses})
    run_dir = _run(tmp_path, "recall", "recall", config)
    _same_files(run_dir, "recall", "similarity.csv", "poses.csv")
    assert len(read_manifest(run_dir)["engine"]["chunks"]) == -(-5 // batch_poses)


@pytest.mark.parametrize("batch_episodes", [2, 8])
def test_sweep_sensor_errors_gives_the_golden_files(tmp_path, batch_episodes):
    config = _config(tmp_path, "sensor_sweep.yaml", sweep={"batch_episodes": batch_episodes})
    run_dir = _run(tmp_path, "sse", "sweep-sensor-errors", config)
    _same_files(run_dir, "sweep-sensor-errors", "episodes.csv", "sweep.csv")


@pytest.mark.parametrize("chunk_size", [1, 2])
def test_sweep_gives_the_golden_files(tmp_path, chunk_size):
    run_dir = _run(tmp_path, "sweep", "sweep", str(GOLDEN / "grid.yaml"), *GRID,
                   "--chunk-size", str(chunk_size))
    _same_files(run_dir, "sweep", "summary.csv")
    if chunk_size == 1:  # the golden's chunking: the chunk column too
        _same_files(run_dir, "sweep", "sweep.csv")
    assert _without_chunk(run_dir / "sweep.csv") == _without_chunk(GOLDEN / "sweep" / "sweep.csv")


@pytest.mark.parametrize("chunk_size", [1, 2])
def test_benchmark_gives_the_golden_files(tmp_path, chunk_size):
    suite = yaml.safe_load((GOLDEN / "suite.yaml").read_text())
    suite["chunk_size"] = chunk_size
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(suite))
    run_dir = _run(tmp_path, "bench", "benchmark", str(path))
    _same_files(run_dir, "benchmark", "cells.csv")
    if chunk_size == 1:
        _same_files(run_dir, "benchmark", "benchmark.csv")
    assert (_without_chunk(run_dir / "benchmark.csv")
            == _without_chunk(GOLDEN / "benchmark" / "benchmark.csv"))


@pytest.mark.cluster
def test_sweep_sensor_errors_on_a_local_cluster_gives_the_golden_files(tmp_path):
    pytest.importorskip("distributed")
    config = _config(tmp_path, "sensor_sweep.yaml", sweep={"batch_episodes": 2})
    run_dir = _run(tmp_path, "sse", "sweep-sensor-errors", config, "--executor", "dask",
                   "--workers", "2")
    _same_files(run_dir, "sweep-sensor-errors", "episodes.csv", "sweep.csv")
