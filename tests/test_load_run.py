"""`hexgait.load_run` on a small real run folder of every command (docs/seeing.md): each
table the command wrote is a documented attribute (listed by `dir()`), no CSV of the folder
is left out, each table's columns follow the one naming rule (hexgait.columns), pandas and
Parquet only on request."""

from __future__ import annotations

import csv
import os
import select
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import hexgait
from hexgait.columns import column_problem
from hexgait.study.rundata.data import COMMAND_TABLES, TABLES, RunData, RunDataError, load_run

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "golden" / "engine"
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]

TUNING = """\
name: tiny
tuner: grid
sets: 2
duration_s: 0.5
progress_weight: 1.0
base: {world.obstacles: [], experiments.grid.goal_m: 0.05}
terrain_seeds: [1]
seeds: [100]
terrains:
  flat: {world.terrain.kind: flat}
baselines:
  rule:
    overrides: {controller.kind: tripod}
    grid: {controller.tripod.turn_below_m: [0.3, 0.35]}
"""


def _cli(*args: object) -> None:
    from hexgait.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output


def _only(folder: Path, command: str) -> Path:
    (run,) = folder.glob(f"{command}-[0-9]*")
    return run


def _robot_pair(tmp: Path) -> tuple[Path, Path]:
    """run-robot against `hexgait virtual-robot` over a pty: (the run-robot folder, the
    virtual-robot folder)."""
    link = tmp / "robot"
    proc = subprocess.Popen([*HEXGAIT, "virtual-robot", "--link", str(link), "--sessions", "1",
                             "--out", str(tmp / "vr")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 60)
        assert ready, "the virtual robot printed nothing"
        first = proc.stdout.readline()
        assert first.startswith("virtual robot: serving on"), first
        pc = subprocess.run([*HEXGAIT, "run-robot", "--port", str(link), "--steps", "8",
                             "--out", str(tmp / "rr")], capture_output=True, text=True,
                            cwd=REPO, timeout=120)
        assert pc.returncode == 0, pc.stderr
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return _only(tmp / "rr", "run-robot"), _only(tmp / "vr", "virtual-robot")


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """A small run folder of each command of COMMAND_TABLES, by command."""
    tmp = tmp_path_factory.mktemp("load_run")
    short = tmp / "short.yaml"
    short.write_text("simulation: {recall_steps: 12}\n")
    out: dict[str, Path] = {}
    _cli("simulate", short, "--out", tmp / "sim", "--quiet")
    out["simulate"] = sim = _only(tmp / "sim", "simulate")
    _cli("recall", GOLDEN / "recall.yaml", "--out", tmp / "r", "--quiet")
    _cli("sweep-sensor-errors", GOLDEN / "sensor_sweep.yaml", "--out", tmp / "r", "--quiet")
    _cli("sweep", GOLDEN / "grid.yaml", "--grid", "memory.learning=orthogonal,correlation",
         "--seeds", "1", "--out", tmp / "r", "--quiet")
    _cli("benchmark", GOLDEN / "suite.yaml", "--out", tmp / "r", "--quiet")
    _cli("robustness", "--targets", "3,4", "--seeds", "1", "--quick", "--out", tmp / "r",
         "--quiet")
    _cli("noise-table", "--max-flips", "2", "--samples", "5", "--out", tmp / "r")
    _cli("learn", "demo", sim, "--out", tmp / "learned.yaml", "--runs", tmp / "r")
    _cli("compare", sim, "--measured", sim / "path.csv", "--out", tmp / "r")
    _cli("simulate", short, "--out", tmp / "sim2", "--quiet")
    _cli("compare-runs", sim, _only(tmp / "sim2", "simulate"), "--out", tmp / "r", "--quiet")
    (tmp / "tiny.yaml").write_text(TUNING)
    _cli("tune-baseline", "--spec", tmp / "tiny.yaml", "--out", tmp / "r")
    _cli("rough-gaits", REPO / "configs" / "robust" / "walsh63.yaml", "--terrain", "flat",
         "--seeds", "1", "--steps", "5", "--out", tmp / "r")
    from test_learn_search import BASE, SUITE, TINY  # the cheap search of its tests

    (tmp / "suite.yaml").write_text(SUITE)
    (tmp / "base.yaml").write_text(BASE)
    _cli("learn", "search", *TINY, "--base", tmp / "base.yaml", "--suite", tmp / "suite.yaml",
         "--out", tmp / "r", "--quiet")
    for command in ("recall", "sweep-sensor-errors", "sweep", "benchmark", "robustness",
                    "noise-table", "learn-demo", "learn-search", "compare", "compare-runs",
                    "tune-baseline", "rough-gaits"):
        out[command] = _only(tmp / "r", command)
    out["run-robot"], out["virtual-robot"] = _robot_pair(tmp)
    return out


COMMANDS = list(COMMAND_TABLES)


@pytest.mark.parametrize("command", COMMANDS)
def test_load_run_gives_every_table_the_command_wrote(runs, command):
    folder = runs[command]
    run = load_run(folder)
    assert run.command == command
    written = {p.name for p in folder.glob("*.csv")}
    # every CSV of the folder is a table of load_run, and the command's own are there
    assert written == {TABLES[name] for name in run.tables}
    assert set(COMMAND_TABLES[command]) <= set(run.tables)
    for name, table in run.tables.items():
        assert getattr(run, name) is table and name in dir(run)
        with (folder / TABLES[name]).open(newline="") as handle:
            rows = list(csv.reader(handle))
        assert list(table.dtype.names) == rows[0] and len(table) == len(rows) - 1
        for column in table.dtype.names:  # the values as written, typed
            cells = [r[rows[0].index(column)] for r in rows[1:]]
            if table[column].dtype.kind in "if":
                want = np.array([float(c) if c != "" else np.nan for c in cells])
                np.testing.assert_array_equal(table[column].astype(float), want)
            else:
                assert table[column].tolist() == cells
    for name in set(TABLES) - set(run.tables):
        assert getattr(run, name) is None


@pytest.mark.parametrize("command", COMMANDS)
def test_the_rounded_tables_still_give_the_recorded_claims(runs, command):
    """Numbers are written at their unit's resolution; `hexgait check` recomputes each
    command's claims from those files and finds the manifest's values and verdicts (a claim
    the tiny config misses is reported as such, not as a disagreement)."""
    from hexgait.runs import read_manifest
    from hexgait.study.experiments.registry import check_run

    code, lines = check_run(runs[command])
    claims = read_manifest(runs[command]).get("claims") or []
    missed = {c["name"] for c in claims if not c["pass"]}
    disagreeing = [line for line in lines if line.startswith("FAIL: ")
                   and line[6:].split(": measured ")[0] not in missed]
    assert disagreeing == [] and code == (1 if any(line.startswith("FAIL") for line in lines)
                                          else 0)
    assert len([line for line in lines if "measured" in line]) == len(missed)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_table_follows_the_naming_rule(runs, command):
    """The header of every table every command writes: units last, statistics before them,
    angles in degrees, nothing undeclared (compare-runs' columns named by the runs aside)."""
    folder = runs[command]
    free: set[str] = set()
    if command == "compare-runs":
        run = load_run(folder)
        free = set(run.runs.dtype.names) - {"run", "command", "status", "seed"}
        free |= set(run.config_diff.dtype.names) - {"key"}
    for path in folder.glob("*.csv"):
        with path.open(newline="") as handle:
            header = next(csv.reader(handle))
        bad = {c: column_problem(c) for c in header if c not in free and column_problem(c)}
        assert not bad, f"{path.name}: {bad}"
        with path.open(newline="") as handle:
            text = handle.read()
        assert "[" not in text or path.name == "frames.csv", f"{path.name}: a list in a cell"


def test_the_tables_are_typed_and_in_degrees(runs):
    run = load_run(runs["simulate"])
    assert run.trajectory["step"].dtype.kind == "i" and run.trajectory["pattern"][0] == "F1"
    assert {"t_s", "x_m", "y_m", "yaw_deg"} <= set(run.trajectory.dtype.names)
    # the path's yaw in degrees (the start heading of the basic motion: 180 deg)
    assert abs(abs(run.path["yaw_deg"][0]) - run.config.start.heading_deg) < 5
    np.testing.assert_allclose(run.path_array()[:, 3], np.radians(run.path["yaw_deg"]))
    # times at the resolution of their unit: no 0.30000000000000004
    text = (runs["simulate"] / "trajectory.csv").read_text()
    assert all(len(c.split(".")[-1]) <= 6 for line in text.splitlines()[1:]
               for c in line.split(",")[1:2])
    sweep = load_run(runs["sweep"])
    assert "progress_mean_m" in sweep.summary_table.dtype.names
    assert len(sweep.summary_table) == 2 and len(sweep.sweep) == 2
    bench = load_run(runs["benchmark"])
    assert len(bench.benchmark) == 16 and len(bench.cells) == 8
    assert bench.cells["progress_mean_m"].dtype.kind == "f"


def test_pandas_and_parquet_only_on_request(runs, tmp_path, monkeypatch):
    pd = pytest.importorskip("pandas")
    run = load_run(runs["benchmark"], pandas=True)
    assert isinstance(run.cells, pd.DataFrame) and list(run.cells.columns)[:4] == [
        "label", "controller", "terrain", "fault"]
    assert run.cells["progress_mean_m"].tolist() == load_run(runs["benchmark"]).cells[
        "progress_mean_m"].tolist()
    plain = load_run(runs["benchmark"])
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        with pytest.raises(RunDataError, match="needs pandas and pyarrow"):
            plain.to_parquet(tmp_path / "pq")
    else:
        written = plain.to_parquet(tmp_path / "pq")
        assert sorted(p.name for p in written) == ["benchmark.parquet", "cells.parquet"]
        back = pd.read_parquet(tmp_path / "pq" / "cells.parquet")
        assert back["progress_mean_m"].tolist() == plain.cells["progress_mean_m"].tolist()
        with pytest.raises(RunDataError, match="exists; refusing to overwrite"):
            plain.to_parquet(tmp_path / "pq")
    # without pandas: a one-line error for DataFrames, NumPy tables still load
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(RunDataError, match=r"needs pandas: pip install"):
        load_run(runs["benchmark"], pandas=True)
    with pytest.raises(RunDataError, match="needs pandas and pyarrow"):
        plain.to_parquet(tmp_path / "pq2")
    assert len(load_run(runs["benchmark"]).cells) == 8


def test_load_run_is_the_package_name_and_the_attributes_are_fields():
    assert hexgait.load_run is load_run
    names = set(RunData.__dataclass_fields__)
    assert set(TABLES) <= names and "__getattr__" not in RunData.__dict__
    assert os.fspath(REPO / "docs" / "seeing.md")
    doc = (REPO / "docs" / "seeing.md").read_text()
    from hexgait.study.rundata.data import tables_markdown

    assert tables_markdown() in doc  # the per-command table of docs/seeing.md is current


def test_a_folder_of_an_older_hexgait_is_a_one_line_error(runs, tmp_path):
    """Columns without units (before issue 25): the figures' readers say so in one line."""
    import shutil

    old = tmp_path / "old"
    shutil.copytree(runs["simulate"], old)
    (old / "path.csv").write_text("t,x,y,yaw\n0,0,0,0\n0.02,0.001,0,0\n")
    run = load_run(old)
    with pytest.raises(RunDataError, match=r"path\.csv: no column t_s \(a folder of an older"):
        run.path_array()
    for pandas in (False, True):
        pytest.importorskip("pandas")
        assert load_run(runs["simulate"], pandas=pandas).path_array().shape[1] == 4
