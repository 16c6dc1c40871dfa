"""A finished run in bounded memory (issue 27): the engine puts the table in plan order by
copying chunk segments and hands `finish` rows read back from disk, so its peak memory does
not grow with the number of chunks; reversed chunks still give the in-order file byte for
byte; a segment changed on disk, or a preset whose rows are out of order, is still caught;
and a run's own table may be larger than the limit on tables read whole."""

from __future__ import annotations

import gc
import tracemalloc
from functools import partial
from pathlib import Path

import pytest

from hexgait.config import default_config
from hexgait.runs import COMPLETED, read_manifest
from hexgait.study.engine.plan import Chunk
from hexgait.study.engine.runner import ChunkOutput, Experiment, run_experiment
from hexgait.study.engine.table import TableSpec

TABLE = TableSpec("rows.csv", ("point", "seed", "label", "value"), text=("label",),
                  order=("point", "seed"))
#: Rows a chunk emits: enough that holding 40 chunks' rows (~40 x 0.4 MB typed) would dwarf
#: one chunk's, few enough that the traced runs take seconds.
ROWS = 1000


def many_rows(chunk: Chunk, rows: int = ROWS, backwards: int | None = None) -> ChunkOutput:
    """`rows` rows of the chunk's point (seeds 0..rows-1; those of chunk `backwards` in
    reverse, a preset bug) and a record of their sum."""
    seeds = range(rows) if chunk.id != backwards else range(rows - 1, -1, -1)
    out = [{"point": chunk.point, "seed": s, "label": f"p{chunk.point} s{s}",
            "value": round(chunk.point + s / 7, 6)} for s in seeds]
    return ChunkOutput(out, record={"sum": round(sum(r["value"] for r in out), 6)})


def _experiment(chunks: int, results: list | None = None, **kwargs) -> Experiment:
    plan = [Chunk(k, k, {"seed": 0}, (0,)) for k in range(chunks)]

    def finish(run, result):
        # what a finish should do: one pass, aggregates only
        count, total = 0, 0.0
        for row in result.rows:
            count += 1
            total += row["value"]
        if results is not None:
            results.append(result)
        run.update(rows_seen=count, value_sum=round(total, 3))
        return []

    return Experiment("fake", default_config(), plan, partial(many_rows, **kwargs), finish,
                      table=TABLE)


def _quiet(_text):
    return None


def in_reverse(chunks, fn):
    for chunk in reversed(list(chunks)):
        yield chunk, fn(chunk)


def _run(out: Path, chunks: int, executor=None, **kwargs) -> Path:
    return run_experiment(_experiment(chunks, **kwargs), out, executor=executor, echo=_quiet)


def _peak(out: Path, chunks: int, executor=None) -> int:
    gc.collect()
    tracemalloc.start()
    try:
        _run(out, chunks, executor)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_peak_memory_does_not_grow_with_the_chunks(tmp_path):
    _run(tmp_path / "warm", 1)  # imports and first-use caches, outside the traced runs
    few = _peak(tmp_path / "few", 4)
    many = _peak(tmp_path / "many", 40)
    many_reversed = _peak(tmp_path / "reversed", 40, in_reverse)
    # What may grow with the chunks: the manifest, a record per chunk (~0.3 kB of JSON, ~1 kB
    # as Python objects, and the manifest's text written at every chunk): 36 more chunks ~
    # 40 kB. 256 kB of slack covers that several times; holding the 40 chunks' rows (40,000
    # typed rows, > 15 MB) would not fit in 1.5 x a 4-chunk run's peak plus it.
    slack = 256 << 10
    print(f"peak: 4 chunks {few / 1e6:.2f} MB, 40 chunks {many / 1e6:.2f} MB, "
          f"40 reversed {many_reversed / 1e6:.2f} MB")
    assert many < 1.5 * few + slack, (few, many)
    assert many_reversed < 1.5 * few + slack, (few, many_reversed)
    for name, chunks in (("few", 4), ("many", 40), ("reversed", 40)):
        manifest = read_manifest(next((tmp_path / name).iterdir()))
        assert manifest["rows_seen"] == chunks * ROWS
        assert manifest["value_sum"] == pytest.approx(
            sum(k * ROWS + sum(s / 7 for s in range(ROWS)) for k in range(chunks)), abs=0.01)


def test_reversed_chunks_give_the_in_order_file_and_rows(tmp_path):
    forward, backward = [], []
    a = _run(tmp_path / "a", 12, rows=50, results=forward)
    b = _run(tmp_path / "b", 12, in_reverse, rows=50, results=backward)
    assert (a / "rows.csv").read_bytes() == (b / "rows.csv").read_bytes()
    rows = backward[0].rows
    assert len(rows) == 600
    keys = [(r["point"], r["seed"]) for r in rows]
    assert keys == [(p, s) for p in range(12) for s in range(50)]
    assert list(rows) == list(rows) == list(forward[0].rows)  # re-read each time, the same
    assert rows[51] == {"point": 1, "seed": 1, "label": "p1 s1", "value": round(1 + 1 / 7, 6)}
    assert rows[-1]["seed"] == 49 and rows[0]["label"] == "p0 s0"


def tamper_after(executor, run_parent: Path, chunk: int, rows: int):
    """The executor, then one byte of chunk `chunk`'s rows changed on disk (same length)
    before the engine finishes the table."""
    def run(chunks, fn):
        yield from executor(chunks, fn)
        path = next(run_parent.iterdir()) / "rows.csv"
        data = path.read_bytes()
        mark = f"\r\n{chunk},{rows // 2},".encode()
        at = data.index(mark) + len(mark) + 1  # inside the label "p<chunk> s<seed>"
        path.write_bytes(data[:at] + b"X" + data[at + 1:])
    return run


def _in_order(chunks, fn):
    for chunk in chunks:
        yield chunk, fn(chunk)


@pytest.mark.parametrize("executor", [_in_order, in_reverse], ids=["in-order", "reversed"])
def test_a_segment_changed_on_disk_is_caught(tmp_path, executor):
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=r"^chunk 2: its rows are not one run of the table in "
                                         r"plan order; the plan's chunks must follow "
                                         r"TableSpec.order$"):
        _run(out, 5, tamper_after(executor, out, 2, 20), rows=20)
    assert read_manifest(next(out.iterdir()))["status"] != COMPLETED


def test_a_chunk_whose_rows_are_out_of_plan_order_is_a_preset_bug(tmp_path):
    with pytest.raises(ValueError, match=r"^chunk 1: its rows are not one run of the table"):
        _run(tmp_path / "run", 3, in_reverse, rows=20, backwards=1)


def test_a_run_table_larger_than_the_read_limit_finishes(tmp_path, monkeypatch):
    from hexgait.study.engine import table
    from hexgait.study.rundata.data import RunDataError, read_table

    monkeypatch.setattr(table, "MAX_TABLE_BYTES", 4096)
    results = []
    run = _run(tmp_path / "big", 6, in_reverse, rows=500, results=results)
    size = (run / "rows.csv").stat().st_size
    assert size > 16 * 4096
    manifest = read_manifest(run)
    assert manifest["status"] == COMPLETED and manifest["rows_seen"] == 3000
    assert len(results[0].rows) == 3000
    # the limit stays for tables read whole from a user (load_run's tables, measured tracks)
    with pytest.raises(RunDataError, match="at most 4,096 are read"):
        read_table(run / "rows.csv")


def test_check_reads_a_run_table_a_segment_at_a_time(tmp_path):
    from hexgait.study.engine.runner import completeness_problems

    run = _run(tmp_path / "run", 6, in_reverse, rows=40)
    manifest = read_manifest(run)
    assert completeness_problems(run, manifest) == []
    path = run / "rows.csv"
    data = path.read_bytes()
    mark = b"\r\n3,7,"
    at = data.index(mark) + len(mark) + 1  # the same length, another label in chunk 3
    path.write_bytes(data[:at] + b"X" + data[at + 1:])
    assert completeness_problems(run, manifest) == [
        "FAIL: rows.csv: the rows of chunk 3 are not the ones it wrote (edited after the "
        "chunk finished)"]
    cut = data[:data.index(b"\r\n5,0,") + 2]  # the last chunk's rows gone
    path.write_bytes(cut)
    assert completeness_problems(run, manifest) == [
        f"FAIL: rows.csv: 200 rows in {len(cut)} bytes, the finished chunks wrote 240 rows in "
        f"{len(data)} bytes"]
