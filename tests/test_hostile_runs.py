"""Runs that cannot be lost, faked or hung (docs/reliability.md): the fourteen cases an
attacker found, each reproduced here at a small size, each failing without its fix."""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.runs import (
    COMPLETED,
    INCOMPLETE,
    MANIFEST,
    RUNNING,
    Run,
    RunFolderError,
    RunLocked,
    open_run,
    read_manifest,
    resume_run,
)
from hexgait.study.experiments.registry import check_run

REPO = Path(__file__).resolve().parents[1]
LS, NEL = "\u2028", "\u0085"


def yaml_escaped(path) -> str:
    """A path in a YAML double-quoted scalar, U+2028 and U+0085 as YAML's escapes \\L, \\N."""
    return str(path).replace(LS, "\\L").replace(NEL, "\\N")


SHORT = "simulation: {recall_steps: 6}\nworld: {obstacles: []}\n"


def _hexgait(*args, env=None, **kwargs):
    env = {**os.environ, "PYTHONPATH": str(REPO), **(env or {})}
    return subprocess.run([sys.executable, "-m", "hexgait.cli", *args], capture_output=True,
                          text=True, env=env, timeout=kwargs.pop("timeout", 180), **kwargs)


def _popen(*args):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-m", "hexgait.cli", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _one_line_error(out, code=2):
    assert out.returncode == code, (out.returncode, out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    assert "Traceback" not in out.stderr
    return lines[0]


@pytest.fixture
def short(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(SHORT)
    return path


def _only_run(parent: Path) -> Path:
    (run,) = [p for p in parent.iterdir() if p.is_dir()]
    return run


def _wait_for(predicate, seconds=120.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def _chunks_done(run: Path) -> int:
    try:
        return len(json.loads((run / MANIFEST).read_text())["engine"]["chunks"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0


# ---------------------------------------------------------------------------------------------
# 1. two processes on one run folder


def test_a_live_run_folder_is_locked_against_a_second_writer(tmp_path, short):
    out = tmp_path / "runs"
    first = _popen("sweep", str(short), "--grid", "memory.learning=orthogonal,correlation",
                   "--seeds", "4", "--chunk-size", "1", "--out", str(out), "--quiet")
    try:
        assert _wait_for(lambda: out.exists() and any(out.iterdir())
                         and _chunks_done(_only_run(out)) >= 1)
        run = _only_run(out)
        first.send_signal(signal.SIGSTOP)  # paused, still alive: it holds the lock
        second = _hexgait("sweep", "--resume", str(run), "--quiet")
        line = _one_line_error(second)
        assert "another hexgait process is writing this run folder" in line
    finally:
        first.send_signal(signal.SIGCONT)
        first.wait(timeout=300)
    assert first.returncode == 0, first.stderr
    manifest = read_manifest(run)
    assert manifest["status"] == COMPLETED and manifest["episodes"] == 8
    assert check_run(run) == (0, [])


def test_the_lock_is_the_kernels_and_goes_with_its_holder(tmp_path, config):
    with open_run(tmp_path, "fake", config) as run:
        with pytest.raises(RunLocked, match="locked"), resume_run(run.path):
            pass
        run.end(INCOMPLETE)
    with resume_run(run.path) as again:  # the holder left: resumable
        assert again.manifest["status"] == RUNNING


def test_a_resume_that_waited_for_the_lock_finds_the_run_complete(tmp_path, config):
    with open_run(tmp_path, "fake", config) as run:
        pass  # COMPLETED and sealed on leaving
    with pytest.raises(RunFolderError, match="already complete"), resume_run(run.path):
        pass
    assert read_manifest(run.path)["status"] == COMPLETED


def test_check_fails_an_edited_row_even_with_the_folder_sealed_again(tmp_path, short):
    result = CliRunner().invoke(app, ["sweep", str(short), "--grid",
                                      "memory.learning=orthogonal", "--seeds", "3",
                                      "--chunk-size", "1", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    run_dir = _only_run(tmp_path)
    lines = (run_dir / "sweep.csv").read_bytes().decode().split("\r\n")
    at = lines[0].split(",").index("progress_m")
    row = lines[2].split(",")  # chunk 1's row
    row[at] = str(float(row[at]) + 9)[: len(row[at])]  # the same length: offsets unchanged
    (run_dir / "sweep.csv").write_bytes("\r\n".join([*lines[:2], ",".join(row), *lines[3:]])
                                        .encode())
    Run(run_dir, read_manifest(run_dir)).end(COMPLETED)  # files and manifest sealed again
    code, found = check_run(run_dir)
    assert code == 1
    assert found == ["FAIL: sweep.csv: the rows of chunk 1 are not the ones it wrote (edited "
                     "after the chunk finished)"]


def test_check_fails_a_sealed_run_that_lacks_episodes_of_its_plan(tmp_path, short):
    result = CliRunner().invoke(app, ["sweep", str(short), "--grid",
                                      "memory.learning=orthogonal,correlation", "--seeds", "2",
                                      "--chunk-size", "1", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    run_dir = _only_run(tmp_path)
    assert check_run(run_dir) == (0, [])
    # what the race produced: a chunk's rows and record gone, the folder sealed again
    manifest = read_manifest(run_dir)
    lost = manifest["engine"]["chunks"].pop()
    data = (run_dir / "sweep.csv").read_bytes()
    (run_dir / "sweep.csv").write_bytes(data[:len(data) - lost["bytes"]])
    Run(run_dir, manifest).end(COMPLETED)
    code, lines = check_run(run_dir)
    assert code == 1
    assert "FAIL: 3 of the plan's 4 chunks are recorded as finished (each once)" in lines
    assert "FAIL: 3 episodes finished, the plan has 4" in lines


# ---------------------------------------------------------------------------------------------
# 2. resume trusts edited rows


def test_resume_reruns_the_chunk_of_an_edited_row(tmp_path, short):
    from hexgait.config import load_config
    from hexgait.study.engine.runner import run_experiment
    from hexgait.study.experiments import grid_sweep

    base = load_config(short)
    plan = grid_sweep.SweepPlan(base, grid_sweep.parse_grid(["memory.learning=orthogonal"]),
                                3, 1, ("progress_m",))
    straight = grid_sweep.run_sweep(plan, tmp_path / "straight", echo=lambda _s: None)

    def stop_after_two(chunks, fn):
        for i, chunk in enumerate(chunks):
            if i == 2:
                raise KeyboardInterrupt
            yield chunk, fn(chunk)

    with pytest.raises(KeyboardInterrupt):
        run_experiment(grid_sweep.sweep_experiment(plan), tmp_path / "cut",
                       executor=stop_after_two, echo=lambda _s: None)
    run_dir = _only_run(tmp_path / "cut")
    lines = (run_dir / "sweep.csv").read_bytes().decode().split("\r\n")
    fields = lines[0].split(",")
    row = lines[1].split(",")
    at = fields.index("progress_m")
    row[at] = str(float(row[at]) + 9)
    (run_dir / "sweep.csv").write_bytes("\r\n".join([lines[0], ",".join(row), *lines[2:]])
                                        .encode())
    said: list[str] = []
    grid_sweep.run_sweep(plan, resume=run_dir, echo=said.append)
    assert any("the rows of chunk 0 are not as recorded" in s for s in said), said
    assert (run_dir / "sweep.csv").read_bytes() == (straight / "sweep.csv").read_bytes()
    assert (run_dir / "summary.csv").read_bytes() == (straight / "summary.csv").read_bytes()
    assert check_run(run_dir) == (0, [])


# ---------------------------------------------------------------------------------------------
# 3, 4, 9. grid values with line separators, a grid key that is also a column, every point
# validated first


def _heights(path: Path, value: float | None = None) -> Path:
    rng = np.random.default_rng(0)
    data = rng.uniform(0, 1, (12, 12))
    if value is not None:
        data[3, 4] = value
    np.save(path, data)
    return path


def test_a_line_separator_in_a_grid_value_loses_no_row(tmp_path):
    odd = _heights(tmp_path / "x\u2028y\u0085z.npy")
    plain = _heights(tmp_path / "plain.npy")
    config = tmp_path / "terrain.yaml"
    config.write_text("simulation: {recall_steps: 6}\n"
                      f"world: {{obstacles: [], terrain: {{kind: file, path: "
                      f"{json.dumps(str(plain))}}}}}\n")
    result = CliRunner().invoke(app, [
        # YAML's escapes for U+2028 and U+0085 (raw, YAML folds them as line breaks)
        "sweep", str(config), "--grid",
        "world.terrain.path=" + str(plain) + ',"' + yaml_escaped(odd) + '"',
        "--seeds", "3",
        "--chunk-size", "1", "--out", str(tmp_path / "runs"), "--quiet"])
    assert result.exit_code == 0, result.output
    run_dir = _only_run(tmp_path / "runs")
    manifest = read_manifest(run_dir)
    assert manifest["status"] == COMPLETED and manifest["episodes"] == 6
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO((run_dir / "sweep.csv").read_bytes().decode(),
                                           newline="")))
    assert len(rows) == 6
    assert [r["world.terrain.path"] for r in rows] == [str(plain)] * 3 + [str(odd)] * 3
    assert check_run(run_dir) == (0, [])


def test_a_grid_key_that_is_a_column_is_namespaced_and_rows_sort_as_numbers(tmp_path, short):
    result = CliRunner().invoke(app, ["sweep", str(short), "--grid", "seed=5,7", "--seeds",
                                      "11", "--chunk-size", "11", "--out", str(tmp_path),
                                      "--quiet"])
    assert result.exit_code == 0, result.output
    run_dir = _only_run(tmp_path)
    import csv
    import io

    text = (run_dir / "sweep.csv").read_bytes().decode()
    header = text.split("\r\n", 1)[0].split(",")
    assert header[:3] == ["grid.seed", "chunk", "point"] and header.count("seed") == 1
    rows = list(csv.DictReader(io.StringIO(text, newline="")))
    assert [(r["grid.seed"], int(r["seed"])) for r in rows] == [
        (g, s) for g in ("5", "7") for s in range(11)]
    summary = (run_dir / "summary.csv").read_bytes().decode().split("\r\n", 1)[0].split(",")
    assert summary[:2] == ["label", "grid.seed"]
    assert check_run(run_dir) == (0, [])


def test_every_grid_point_is_validated_before_anything_runs(tmp_path, short):
    ok = _heights(tmp_path / "ok.npy")
    bad = _heights(tmp_path / "nan.npy", value=np.nan)
    out = tmp_path / "runs"
    result = _hexgait("sweep", str(short), "--grid", "world.terrain.kind=file", "--grid",
                      f"world.terrain.path={ok},{bad}", "--seeds", "1", "--out", str(out),
                      "--quiet")
    line = _one_line_error(result)
    assert "point" in line and "nan.npy" in line and "NaN" in line
    assert not out.exists() or not any(out.iterdir())  # no run folder: nothing ran


# ---------------------------------------------------------------------------------------------
# 5, 10. a scheduler that never answers, a scheduler that goes away


def test_a_scheduler_that_accepts_and_never_answers_times_out(tmp_path, short):
    pytest.importorskip("distributed")
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    held = []
    stop = threading.Event()

    def accept():
        listener.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(listener.accept()[0])  # accepted, never answered
            except TimeoutError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        started = time.monotonic()
        out = _hexgait("sweep", str(short), "--grid", "memory.learning=orthogonal", "--seeds",
                       "1", "--executor", "dask", "--scheduler",
                       f"tcp://127.0.0.1:{listener.getsockname()[1]}", "--timeout", "2",
                       "--out", str(tmp_path / "runs"), "--quiet", timeout=120)
        elapsed = time.monotonic() - started
    finally:
        stop.set()
        thread.join()
        for conn in held:
            conn.close()
        listener.close()
    line = _one_line_error(out)
    assert "within 2 s" in line or "cannot reach" in line, line
    assert elapsed < 60
    for run in (tmp_path / "runs").iterdir():
        assert read_manifest(run)["status"] != RUNNING


def test_a_cancelled_chunk_stops_the_run_as_an_interruption(tmp_path, short, monkeypatch):
    """A scheduler that goes away cancels the futures: one line, INCOMPLETE, resumable."""
    from concurrent.futures import CancelledError

    from hexgait.config import load_config
    from hexgait.study.engine import executors
    from hexgait.study.experiments import grid_sweep

    plan = grid_sweep.SweepPlan(load_config(short),
                                grid_sweep.parse_grid(["memory.learning=orthogonal"]), 2, 1,
                                ("progress_m",))

    class Cancelled:
        def result(self):
            raise CancelledError

    def lost(chunks, fn):
        chunks = list(chunks)
        yield chunks[0], fn(chunks[0])
        # what _run_dask sees when the scheduler dies: a cancelled future
        try:
            Cancelled().result()
        except CancelledError:
            raise executors.ExecutorLost("the Dask scheduler at tcp://x: chunk 1 was "
                                         "cancelled") from None

    from hexgait.study.engine.runner import run_experiment

    with pytest.raises(executors.ExecutorLost):
        run_experiment(grid_sweep.sweep_experiment(plan), tmp_path, executor=lost,
                       echo=lambda _s: None)
    run_dir = _only_run(tmp_path)
    assert read_manifest(run_dir)["status"] == INCOMPLETE
    grid_sweep.run_sweep(plan, resume=run_dir, echo=lambda _s: None)
    assert read_manifest(run_dir)["status"] == COMPLETED


def test_a_client_cut_off_from_its_scheduler_gives_up_after_the_timeout():
    from hexgait.study.engine import executors

    class Done:
        def __init__(self, futures, loop=None):
            self.left = list(futures)

        def is_empty(self):
            return not self.left

        def has_ready(self):
            return False

    class Client:
        status = "connecting"
        loop = None

    class FakeDistributed:
        as_completed = Done

    started = time.monotonic()
    with pytest.raises(executors.ExecutorLost, match=r"cut off from the scheduler for over 0\.3"):
        list(executors._as_completed(FakeDistributed, Client(), ["f"], 0.3, "tcp://x"))
    assert time.monotonic() - started < 5


def test_a_call_that_never_returns_is_left_behind_at_its_deadline():
    from hexgait.study.engine import executors

    started = time.monotonic()
    with pytest.raises(executors.ExecutorError, match=r"no answer within 0\.2 s"):
        executors._within(0.2, "no answer", time.sleep, 30)
    assert time.monotonic() - started < 5


# ---------------------------------------------------------------------------------------------
# 6, 12. hostile tables


def _sim_run(tmp_path: Path, short: Path) -> Path:
    result = CliRunner().invoke(app, ["simulate", str(short), "--out", str(tmp_path / "sim"),
                                      "--quiet"])
    assert result.exit_code == 0, result.output
    return _only_run(tmp_path / "sim")


@pytest.fixture
def sim_run(tmp_path, short):
    return _sim_run(tmp_path, short)


@pytest.mark.parametrize(("content", "expect"), [
    ("t,x,y\n0,0,0\n1,1e308,0\n", "not finite or beyond"),
    ("t,x,y\n0,0,0\n1," + "1" * 10_000 + ",0\n", "over 4096 characters"),
    ("t,x,y\n0,0,0\n1," + "1" * 200_000 + ",0\n", "field larger than field limit"),
    ("t,t,x,y\n0,0,0,0\n1,1,1,0\n", "column t appears 2 times"),
    ("t,x,y\n0,0,0\n1,nope,0\n", "must be numbers"),
])
def test_compare_rejects_a_hostile_measured_track_in_one_line(tmp_path, sim_run, content,
                                                               expect):
    measured = tmp_path / "m.csv"
    measured.write_text(content)
    out = _hexgait("compare", str(sim_run), "--measured", str(measured), "--out",
                   str(tmp_path / "cmp"))
    assert expect in _one_line_error(out)


def test_compare_reads_a_header_with_a_byte_order_mark(tmp_path, sim_run):
    measured = tmp_path / "m.csv"
    measured.write_bytes(b"\xef\xbb\xbft,x,y\n0,0,0\n1,0.05,0\n2,0.1,0\n")
    out = _hexgait("compare", str(sim_run), "--measured", str(measured), "--out",
                   str(tmp_path / "cmp"))
    assert out.returncode == 0, out.stderr


def test_too_large_tables_are_refused_before_they_are_read(tmp_path, sim_run, monkeypatch):
    from hexgait.study.engine import table

    monkeypatch.setattr(table, "MAX_TABLE_BYTES", 4096)
    measured = tmp_path / "m.csv"
    measured.write_text("t,x,y\n" + "".join(f"{i},{i / 100},0\n" for i in range(2000)))
    result = CliRunner().invoke(app, ["compare", str(sim_run), "--measured", str(measured),
                                      "--out", str(tmp_path / "cmp")])
    assert result.exit_code == 2 and "at most 4,096 are read" in result.output
    monkeypatch.setattr(table, "MAX_TABLE_BYTES", 512)  # the short run's tables are smaller
    result = CliRunner().invoke(app, ["compare-runs", str(sim_run), str(sim_run), "--out",
                                      str(tmp_path / "cr")])
    assert result.exit_code != 0 and "at most 512 are read" in result.output


def test_a_non_numeric_path_csv_is_one_line(tmp_path, short):
    sim = _sim_run(tmp_path, short)
    text = (sim / "path.csv").read_text().splitlines()
    (sim / "path.csv").write_text("\n".join([text[0], "a,b,c,d", *text[2:]]) + "\n")
    measured = tmp_path / "m.csv"
    measured.write_text("t,x,y\n0,0,0\n1,0.05,0\n")
    out = _hexgait("compare", str(sim), "--measured", str(measured), "--out",
                   str(tmp_path / "cmp"))
    assert "path.csv: line 2" in _one_line_error(out)


# ---------------------------------------------------------------------------------------------
# 7. resume re-validates the recorded plan


@pytest.mark.parametrize(("key", "value", "expect"), [
    ("seeds", 10 ** 9, "sweep.seeds"),
    ("metrics", ["nope"], "sweep.metrics"),
    ("grid", {"keys": ["a.b", "c.d", "e.f"], "values": [list(range(3000)), [1, 2],
                                                        list(range(3000))]}, "sweep.grid"),
])
def test_resume_revalidates_the_recorded_plan(tmp_path, short, key, value, expect):
    result = CliRunner().invoke(app, ["sweep", str(short), "--grid", "memory.learning="
                                      "orthogonal", "--seeds", "1", "--out", str(tmp_path),
                                      "--quiet"])
    assert result.exit_code == 0
    run_dir = _only_run(tmp_path)
    manifest = read_manifest(run_dir)
    manifest["sweep"][key] = value
    manifest["status"] = INCOMPLETE
    (run_dir / MANIFEST).write_text(json.dumps(manifest))
    started = time.monotonic()
    out = _hexgait("sweep", "--resume", str(run_dir), "--quiet")
    assert expect in _one_line_error(out)
    assert time.monotonic() - started < 60


# ---------------------------------------------------------------------------------------------
# 8. terrain files checked by their headers before decoding


def _png_header_only(path: Path, side: int) -> Path:
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    path.write_bytes(b"\x89PNG\r\n\x1a\n"
                     + chunk(b"IHDR", struct.pack(">IIBBBBB", side, side, 16, 6, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))
    return path


def _npy_header_only(path: Path, shape) -> Path:
    with path.open("wb") as handle:
        np.lib.format.write_array_header_1_0(handle, {"descr": "<f8", "fortran_order": False,
                                                      "shape": shape})
    return path


@pytest.mark.parametrize("make", [
    lambda p: _png_header_only(p / "big.png", 13300),
    lambda p: _png_header_only(p / "bomb.png", 20000),
    lambda p: _npy_header_only(p / "big.npy", (100000, 100000)),
])
def test_a_terrain_file_is_sized_by_its_header_before_it_is_decoded(tmp_path, make):
    path = make(tmp_path)
    config = tmp_path / "terrain.yaml"
    config.write_text(f"world: {{terrain: {{kind: file, path: {json.dumps(str(path))}}}}}\n")
    started = time.monotonic()
    out = _hexgait("validate", str(config))
    line = _one_line_error(out)
    assert "world.terrain.path" in line and "2..4096" in line
    assert time.monotonic() - started < 30


# ---------------------------------------------------------------------------------------------
# 11, 13, 14. SIGTERM, bad environment variables, writing into a sealed run folder


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_sigterm_ends_a_run_as_ctrl_c_does(tmp_path, short, sig):
    """SIGTERM as SIGINT; and SIGINT even when inherited ignored (a script's background job)."""
    out = tmp_path / "runs"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hexgait.cli", "sweep", str(short), "--grid",
         "memory.learning=orthogonal,correlation", "--seeds", "6", "--chunk-size", "1",
         "--out", str(out), "--quiet"], env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert _wait_for(lambda: out.exists() and any(out.iterdir())
                     and _chunks_done(_only_run(out)) >= 1)
    proc.send_signal(getattr(signal, sig))
    proc.wait(timeout=120)
    assert proc.returncode == 130, proc.stderr.read()
    run = _only_run(out)
    manifest = read_manifest(run)
    assert manifest["status"] == INCOMPLETE and manifest.get("manifest_sha256")
    assert _hexgait("sweep", "--resume", str(run), "--quiet").returncode == 0
    assert check_run(run) == (0, [])


@pytest.mark.parametrize("value", ["-1", "0", "abc", "2.5", "99999"])
def test_a_bad_thread_variable_is_one_line_before_any_run(tmp_path, short, value):
    out = _hexgait("simulate", str(short), "--out", str(tmp_path / "runs"), "--quiet",
                   env={"HEXGAIT_THREADS": value})
    line = _one_line_error(out)
    assert f"HEXGAIT_THREADS={value!r}" in line and "expected an integer 1..1024" in line
    assert not (tmp_path / "runs").exists()


def test_no_command_writes_into_a_sealed_run_folder(tmp_path, sim_run):
    import shutil

    other = tmp_path / "other"
    shutil.copytree(sim_run, other)
    for args in (["render", str(sim_run), "--out", str(sim_run / "x.mp4")],
                 ["export-world", "--out", str(sim_run / "scene.xml")],
                 ["simulate", "--out", str(sim_run), "--quiet"],
                 ["compare-runs", str(sim_run), str(other), "--out", str(sim_run / "sub")]):
        result = CliRunner().invoke(app, args)
        assert result.exit_code != 0 and "inside the run folder" in result.output, (args,
                                                                                    result.output)
    assert check_run(sim_run) == (0, [])
