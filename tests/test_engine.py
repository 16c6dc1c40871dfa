"""The experiment engine (hexgait.study.engine.runner) on a preset without physics: rows in
plan order whatever order chunks finish in, an interrupted run readable and resumed from its
finished chunks, resume that reruns a chunk whose rows or files are not as recorded, values
with any character, and one-line refusals of another plan or a finished run."""

from __future__ import annotations

import hashlib
import json

import pytest

from hexgait.config import default_config
from hexgait.runs import COMPLETED, INCOMPLETE, RunFolderError, read_manifest
from hexgait.study.engine.plan import Chunk
from hexgait.study.engine.runner import ChunkOutput, Experiment, run_experiment
from hexgait.study.engine.table import TableSpec

TABLE = TableSpec("rows.csv", ("point", "seed", "label", "value"), text=("label",),
                  order=("point", "seed"))
#: A label with a comma, a quote, CR LF, and the line breaks str.splitlines() splits on.
ODD = 'a,b "c"\r\nd\u2028e\u0085f\x0cg'


def fake_chunk(chunk: Chunk) -> ChunkOutput:
    """Rows from the seeds alone (no physics), a file and a record."""
    rows = [{"point": chunk.point, "seed": s, "label": f"{ODD}{s}",
             "value": round((chunk.point + 1) * 0.1 + s / 7, 6)} for s in chunk.seeds]
    data = json.dumps(rows).encode()
    return ChunkOutput(rows, files={f"parts/{chunk.id}.json": data},
                       record={"sum": sum(r["value"] for r in rows)})


def _experiment(seeds=6, size=2, finished=None):
    dump = {"seed": 0}
    cut = [(point, tuple(range(j, min(j + size, seeds))))
           for point in range(2) for j in range(0, seeds, size)]
    chunks = [Chunk(k, point, dump, part) for k, (point, part) in enumerate(cut)]

    def finish(run, result):
        if finished is not None:
            finished.append(result)
        run.update(total=round(sum(r["sum"] for r in result.records.values()), 6))
        return [f"{len(result.rows)} rows"]

    return Experiment("fake", default_config(), chunks, fake_chunk, finish, table=TABLE)


def _quiet(_text):
    return None


def in_reverse(chunks, fn):
    for chunk in reversed(list(chunks)):
        yield chunk, fn(chunk)


def stop_after(k):
    def executor(chunks, fn):
        for i, chunk in enumerate(chunks):
            if i == k:
                raise KeyboardInterrupt
            yield chunk, fn(chunk)
    return executor


def counting(ran):
    def executor(chunks, fn):
        for chunk in chunks:
            ran.append(chunk.id)
            yield chunk, fn(chunk)
    return executor


@pytest.fixture
def straight(tmp_path):
    results = []
    run = run_experiment(_experiment(finished=results), tmp_path / "straight", echo=_quiet)
    return run, results[0]


def test_rows_are_in_plan_order_whatever_order_chunks_finish(tmp_path, straight):
    run, result = straight
    reverse = run_experiment(_experiment(), tmp_path / "reverse", executor=in_reverse,
                             echo=_quiet)
    assert (reverse / "rows.csv").read_bytes() == (run / "rows.csv").read_bytes()
    assert [(r["point"], r["seed"]) for r in result.rows] == [(p, s) for p in range(2)
                                                              for s in range(6)]
    # any character survives in a text column; numbers come back typed
    assert result.rows[3]["label"] == f"{ODD}3" and result.rows[3]["value"] == round(0.1 + 3 / 7, 6)
    manifest = read_manifest(run)
    assert manifest["status"] == COMPLETED and manifest["episodes_total"] == 12
    chunks = manifest["engine"]["chunks"]
    assert sorted(c["id"] for c in chunks) == list(range(6))
    assert manifest["total"] == round(sum(r["value"] for r in result.rows), 6)
    # each chunk's file is recorded with its digest
    for c in chunks:
        ((rel, digest),) = c["files"].items()
        assert hashlib.sha256((run / rel).read_bytes()).hexdigest() == digest


def _interrupted(tmp_path, k=3):
    with pytest.raises(KeyboardInterrupt):
        run_experiment(_experiment(), tmp_path / "cut", executor=stop_after(k), echo=_quiet)
    (run,) = (tmp_path / "cut").iterdir()
    return run


def test_an_interrupted_run_is_readable_and_resumes_from_its_finished_chunks(tmp_path,
                                                                               straight):
    run = _interrupted(tmp_path)
    assert read_manifest(run)["status"] == INCOMPLETE
    lines = (run / "rows.csv").read_bytes().split(b"\r\n")
    assert lines[0] == b"point,seed,label,value" and lines[-1] == b""
    ran: list[int] = []
    said: list[str] = []
    run_experiment(_experiment(), resume=run, executor=counting(ran), echo=said.append)
    assert ran == [3, 4, 5]
    assert (run / "rows.csv").read_bytes() == (straight[0] / "rows.csv").read_bytes()
    assert read_manifest(run)["status"] == COMPLETED
    assert read_manifest(run)["total"] == read_manifest(straight[0])["total"]
    assert not any("dropped" in s or "runs again" in s for s in said)


def test_resume_reruns_a_chunk_whose_rows_were_edited(tmp_path, straight):
    run = _interrupted(tmp_path)
    data = (run / "rows.csv").read_bytes()
    value = str(round(0.1 + 2 / 7, 6)).encode()  # chunk 1's first row (seed 2)
    assert data.count(value) == 1
    (run / "rows.csv").write_bytes(data.replace(value, b"9" + value[1:]))
    ran: list[int] = []
    said: list[str] = []
    run_experiment(_experiment(), resume=run, executor=counting(ran), echo=said.append)
    assert ran == [1, 3, 4, 5]
    assert any("the rows of chunk 1 are not as recorded" in s for s in said), said
    assert (run / "rows.csv").read_bytes() == (straight[0] / "rows.csv").read_bytes()


def test_resume_drops_a_torn_tail_and_reruns_a_chunk_whose_file_changed(tmp_path, straight):
    run = _interrupted(tmp_path)
    with open(run / "rows.csv", "ab") as handle:
        handle.write(b"1,4,torn")
    (run / "parts" / "0.json").write_text("[]")
    ran: list[int] = []
    said: list[str] = []
    run_experiment(_experiment(), resume=run, executor=counting(ran), echo=said.append)
    assert ran == [0, 3, 4, 5]
    assert any("8 byte(s) after the last finished chunk" in s for s in said), said
    assert any(s.startswith("resume: parts/0.json: its SHA-256 differs") for s in said), said
    assert (run / "rows.csv").read_bytes() == (straight[0] / "rows.csv").read_bytes()
    assert (run / "parts" / "0.json").read_bytes() == (straight[0] / "parts" / "0.json"
                                                       ).read_bytes()


def test_resume_refuses_another_plan_and_leaves_a_finished_run_alone(tmp_path, straight):
    run = _interrupted(tmp_path)
    with pytest.raises(RunFolderError, match="the plan differs") as info:
        run_experiment(_experiment(seeds=7), resume=run, echo=_quiet)
    assert "\n" not in str(info.value)
    other = Experiment("other", default_config(), [], fake_chunk, lambda r, x: [])
    with pytest.raises(RunFolderError, match="not a other run"):
        run_experiment(other, resume=run, echo=_quiet)
    said: list[str] = []
    before = (straight[0] / "manifest.json").read_bytes()
    assert run_experiment(_experiment(), resume=straight[0], echo=said.append) == straight[0]
    assert said == [f"{straight[0]}: already complete"]
    assert (straight[0] / "manifest.json").read_bytes() == before


def test_a_chunk_file_outside_the_run_folder_is_refused(tmp_path):
    def escaping(chunk):
        return ChunkOutput(files={"../outside.txt": b"x"})

    experiment = Experiment("fake", default_config(), [Chunk(0, 0, {}, (0,))], escaping,
                            lambda r, x: [])
    with pytest.raises(ValueError, match="not a plain path inside the run folder"):
        run_experiment(experiment, tmp_path / "runs", echo=_quiet)
    assert not (tmp_path / "outside.txt").exists()
