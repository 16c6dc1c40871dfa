"""`hexgait sweep --grid`: the grid's parsing, its table and figures, resume, and the same
sweep.csv numbers from the local executor and a Dask LocalCluster (issue 14)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.config import load_config, with_overrides
from hexgait.reading import ConfigError
from hexgait.study.experiments import grid_sweep as gridsweep

SHORT = {"simulation.recall_steps": 12}
GRID = ["--grid", "sensors.touch_faults.reversed=0,2", "--grid",
        "memory.learning=orthogonal,correlation"]


def _short_file(tmp_path: Path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text("simulation:\n  recall_steps: 12\n")
    return path


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "sweep.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    for r in rows:
        r.pop("chunk")  # chunk ids follow the chunk size; the numbers must not
    return sorted(rows, key=lambda r: (int(r["point"]), int(r["seed"])))


def _run_dir(out: Path) -> Path:
    (run,) = sorted(out.glob("sweep-*"))
    return run


def test_parse_grid_values_and_points():
    spec = gridsweep.parse_grid(["sensors.touch_faults.reversed=0,2,4",
                                 "memory.learning=orthogonal,correlation",
                                 "world.obstacles.0.center=[-1.1,0.2],[-1.3,0.2]"])
    assert spec.keys == ("sensors.touch_faults.reversed", "memory.learning",
                         "world.obstacles.0.center")
    assert spec.values[0] == (0, 2, 4) and spec.values[2] == ([-1.1, 0.2], [-1.3, 0.2])
    points = spec.points()
    assert len(points) == 12 and points[0] == {"sensors.touch_faults.reversed": 0,
                                               "memory.learning": "orthogonal",
                                               "world.obstacles.0.center": [-1.1, 0.2]}
    assert spec.labels()[-1] == {"sensors.touch_faults.reversed": "4",
                                 "memory.learning": "correlation",
                                 "world.obstacles.0.center": "[-1.3,0.2]"}
    config = with_overrides(load_config(None), points[-1])
    assert config.world.obstacles[0].center == (-1.3, 0.2)


@pytest.mark.parametrize("texts, needle", [
    ([], "give at least one --grid"),
    (["memory.learning"], "expected KEY=V1,V2"),
    (["=1,2"], "expected KEY=VALUE"),
    (["memory.learning="], "no values"),
    (["a=1", "a=2"], "the key is given twice"),
    (["memory.tolerance=0.1,0.1"], "a value is given twice"),
    (["memory.tolerance=[0.1"], "not a comma-separated list"),
    (["seed=" + ",".join(str(i) for i in range(101)), "memory.tolerance="
      + ",".join(str(i / 1000) for i in range(101))], "at most 10000"),
])
def test_bad_grids_are_one_line(texts, needle):
    with pytest.raises(ConfigError) as info:
        gridsweep.parse_grid(texts)
    (line,) = info.value.problems
    assert needle in line and "\n" not in line


def test_cli_sweep_table_figures_and_bad_input(tmp_path):
    runner = CliRunner()
    short = _short_file(tmp_path)
    result = runner.invoke(app, ["sweep", str(short), *GRID, "--seeds", "2", "--out",
                                 str(tmp_path / "out"), "--quiet", "--metric", "progress_m",
                                 "--metric", "deviation_m", "--metric", "recalls_turn_left"])
    assert result.exit_code == 0, result.output
    run = _run_dir(tmp_path / "out")
    rows = _rows(run)
    assert len(rows) == 8 and {"sensors.touch_faults.reversed", "memory.learning"} <= set(rows[0])
    # deviation is defined exactly where there are touch faults
    for r in rows:
        assert (r["deviation_m"] == "") == (r["sensors.touch_faults.reversed"] == "0")
    with open(run / "summary.csv", newline="") as handle:
        summary = list(csv.DictReader(handle))
    assert [int(s["n"]) for s in summary] == [2, 2, 2, 2]
    mean = sum(float(r["progress_m"]) for r in rows if r["point"] == "0") / 2
    assert float(summary[0]["progress_mean_m"]) == pytest.approx(mean, abs=1e-4)
    share = sum(float(r["recalls_turn_left"]) for r in rows if r["point"] == "0") / 2
    assert float(summary[0]["recalls_turn_left_mean"]) == pytest.approx(share, abs=1e-4)
    assert (run / "sweep_sensors.touch_faults.reversed.png").stat().st_size > 1000
    assert (run / "sweep_memory.learning.png").is_file()
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["status"] == "COMPLETED" and manifest["episodes"] == 8
    assert "| 2 | correlation | 2 |" in (run / "summary.md").read_text()
    for args, needle in [(["--grid", "memory.learnin=orthogonal"], "memory.learnin: no such"),
                         (["--grid", "memory.learning=fast"], "memory.learning: Input should"),
                         ([*GRID, "--metric", "speed"], "--metric 'speed'"),
                         ([*GRID, "--metric", "recalls_trot"], "--metric 'recalls_trot'"),
                         ([*GRID, "--executor", "slurm"], "--executor 'slurm'"),
                         ([*GRID, "--workers", "2"], "--workers needs --executor dask")]:
        bad = runner.invoke(app, ["sweep", str(short), *args, "--seeds", "1", "--out",
                                  str(tmp_path / "bad"), "--quiet"])
        assert bad.exit_code == 2, (args, bad.output)
        assert needle in bad.output and "Traceback" not in bad.output
    assert not (tmp_path / "bad").exists() or not list((tmp_path / "bad").glob("sweep-*/"
                                                                                "sweep.csv"))


def test_interrupted_sweep_resumes_to_the_same_numbers(tmp_path):
    base = with_overrides(load_config(None), SHORT)
    spec = gridsweep.parse_grid(["sensors.touch_faults.reversed=0,2"])
    plan = gridsweep.SweepPlan(base, spec, 3, 1, ("progress_m",))
    whole = gridsweep.run_sweep(plan, tmp_path / "whole", echo=lambda _: None)
    seen = []

    def stop_after_two(n: int) -> None:
        seen.append(n)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        gridsweep.run_sweep(plan, tmp_path / "cut", progress=stop_after_two,
                            echo=lambda _: None)
    cut = _run_dir(tmp_path / "cut")
    manifest = json.loads((cut / "manifest.json").read_text())
    assert manifest["status"] == "INCOMPLETE" and len(manifest["engine"]["chunks"]) == 2
    resumed = gridsweep.resume_plan(cut)
    assert resumed.grid == spec and resumed.seeds == 3
    gridsweep.run_sweep(resumed, resume=cut, echo=lambda _: None)
    assert _rows(cut) == _rows(whole)
    assert json.loads((cut / "manifest.json").read_text())["status"] == "COMPLETED"


@pytest.mark.cluster
def test_local_and_dask_give_the_same_sweep_csv(tmp_path):
    """The issue's check: the same sweep with both executors (and other chunk sizes), the
    same numbers in sweep.csv."""
    runner = CliRunner()
    short = _short_file(tmp_path)
    common = ["sweep", str(short), *GRID, "--seeds", "3"]
    local = runner.invoke(app, [*common, "--out", str(tmp_path / "local"), "--quiet"])
    assert local.exit_code == 0, local.output
    assert "this process" not in local.output  # --quiet: the result lines only
    # without --quiet the command says where the chunks run
    dask = runner.invoke(app, [*common, "--out", str(tmp_path / "dask"), "--executor", "dask",
                               "--workers", "2", "--chunk-size", "2"])
    assert dask.exit_code == 0, dask.output
    assert "dask: 2 worker(s) of a LocalCluster" in dask.output
    a, b = _rows(_run_dir(tmp_path / "local")), _rows(_run_dir(tmp_path / "dask"))
    assert len(a) == 12 and a == b
    # faults moved some walk: the comparison is not of identical rows by construction
    assert len({r["progress_m"] for r in a}) > 4


@pytest.mark.cluster
def test_benchmark_runs_on_dask_with_the_same_numbers(tmp_path):
    """`hexgait benchmark` is a preset of the same engine: its quick suite on a 2-worker
    LocalCluster writes the benchmark.csv the local executor writes."""
    runner = CliRunner()
    common = ["benchmark", "--quick", "--seeds", "2", "--terrain", "flat", "--quiet"]
    local = runner.invoke(app, [*common, "--out", str(tmp_path / "local")])
    dask = runner.invoke(app, [*common, "--out", str(tmp_path / "dask"), "--executor", "dask",
                               "--workers", "2"])
    assert local.exit_code == 0 and dask.exit_code == 0, (local.output, dask.output)

    def rows(out: Path) -> list[dict[str, str]]:
        (run,) = sorted(out.glob("benchmark-*"))
        with open(run / "benchmark.csv", newline="") as handle:
            return sorted(csv.DictReader(handle), key=lambda r: (int(r["chunk"]),
                                                                 int(r["seed"])))

    a, b = rows(tmp_path / "local"), rows(tmp_path / "dask")
    assert len(a) >= 12 and a == b and {r["terrain"] for r in a} == {"flat"}
    # and the files themselves, byte for byte: written in plan order whatever finished first
    (run_a,) = sorted((tmp_path / "local").glob("benchmark-*"))
    (run_b,) = sorted((tmp_path / "dask").glob("benchmark-*"))
    assert (run_a / "benchmark.csv").read_bytes() == (run_b / "benchmark.csv").read_bytes()
    bad = runner.invoke(app, [*common, "--workers", "2", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "--workers needs --executor dask" in bad.output
    assert not (tmp_path / "bad").exists()


@pytest.mark.cluster
def test_sweep_sensor_errors_runs_on_dask_with_the_same_files(tmp_path):
    """`sweep-sensor-errors` sends its batches of conditions through the same executors:
    on a 2-worker LocalCluster it writes the episodes.csv, sweep.csv and condition files
    that the local executor writes, and its claims."""
    import numpy as np

    config = tmp_path / "small.yaml"
    config.write_text("simulation: {recall_steps: 20}\n"
                      "experiments:\n"
                      "  sweep: {fault_models: [periodic, random], counts: [0, 2], "
                      "intervals: [1, 5], seeds: 2, batch_episodes: 2}\n")
    runner = CliRunner()
    runs = {}
    for name, extra in (("local", []), ("dask", ["--executor", "dask", "--workers", "2"])):
        result = runner.invoke(app, ["sweep-sensor-errors", str(config), "--out",
                                     str(tmp_path / name), "--quiet", *extra])
        assert result.exit_code == 0, result.output
        (runs[name],) = sorted((tmp_path / name).glob("sweep-sensor-errors-*"))
    for table in ("episodes.csv", "sweep.csv"):
        assert (runs["local"] / table).read_text() == (runs["dask"] / table).read_text()
    files = sorted(p.name for p in (runs["local"] / "episodes").glob("*.npz"))
    assert len(files) >= 4
    for name in files:
        a, b = np.load(runs["local"] / "episodes" / name), np.load(runs["dask"] / "episodes" / name)
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key])
    local_claims = json.loads((runs["local"] / "manifest.json").read_text())["claims"]
    assert local_claims == json.loads((runs["dask"] / "manifest.json").read_text())["claims"]


def test_sweep_sensor_errors_takes_its_batches_in_any_order(tmp_path):
    """A cluster finishes batches out of order (the fault-free reference's batch may come
    last): the sweep's files do not depend on the order the batches arrive in."""
    from hexgait.study.experiments.sensor_sweep import run_sweep

    config_file = tmp_path / "small.yaml"
    config_file.write_text("simulation: {recall_steps: 12}\n"
                           "experiments:\n"
                           "  sweep: {fault_models: [periodic], counts: [0, 2], "
                           "intervals: [1, 5], seeds: 2, batch_episodes: 2}\n")
    config = load_config(config_file)

    def backwards(chunks, fn):
        return [(c, fn(c)) for c in reversed(list(chunks))]

    forward = run_sweep(config, tmp_path / "forward", echo=lambda _: None)
    reverse = run_sweep(config, tmp_path / "reverse", echo=lambda _: None, executor=backwards)
    for table in ("episodes.csv", "sweep.csv"):
        assert (forward / table).read_text() == (reverse / table).read_text()
    assert json.loads((forward / "manifest.json").read_text())["claims"] == \
        json.loads((reverse / "manifest.json").read_text())["claims"]


def test_cli_resume_finishes_an_interrupted_sweep(tmp_path):
    """`hexgait sweep --resume RUN_DIR` takes the grid and seeds from the manifest and
    finishes the run; with a --grid beside it, one line and exit 2."""
    base = with_overrides(load_config(None), SHORT)
    plan = gridsweep.SweepPlan(base, gridsweep.parse_grid(["memory.learning=orthogonal,"
                                                           "correlation"]), 2, 1,
                               ("progress_m",))
    calls = []

    def stop_after_one(n: int) -> None:
        calls.append(n)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        gridsweep.run_sweep(plan, tmp_path, progress=stop_after_one, echo=lambda _: None)
    run = _run_dir(tmp_path)
    runner = CliRunner()
    clash = runner.invoke(app, ["sweep", "--resume", str(run), "--grid", "seed=1,2", "--quiet"])
    assert clash.exit_code == 2 and "--resume takes the grid" in clash.output
    done = runner.invoke(app, ["sweep", "--resume", str(run), "--quiet"])
    assert done.exit_code == 0, done.output
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["status"] == "COMPLETED" and manifest["episodes"] == 4
    assert manifest["chunks_run"] == 3  # one chunk ran before the interrupt
    assert len(_rows(run)) == 4
