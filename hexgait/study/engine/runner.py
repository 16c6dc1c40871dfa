"""The one experiment engine: an `Experiment` (a plan of chunks, the function that runs a
chunk, the table its rows go to, and what is derived from them) run in a run folder, new or
resumed, on any executor. Every command that runs batches of episodes (`recall`,
`sweep-sensor-errors`, `sweep`, `benchmark`) is an `Experiment` preset in
`hexgait.study.experiments`; this module knows none of them.

What the engine does, once for all of them:

- opens the run folder (`runs.open_run`: a manifest with config, seed, versions, commit,
  model hash, status) or reopens one to resume (same command, same plan digest, not
  COMPLETED);
- runs the pending chunks on the executor (`executors.bind(...)`, default this process) and,
  as each finishes, writes its files whole (`ChunkOutput.files`), appends its rows to the
  run's table (flushed and fsynced) and then records the chunk in the manifest with the
  byte length and SHA-256 of those rows and of each file. So a run interrupted anywhere is
  readable up to its last finished chunk, and marked INCOMPLETE;
- on resume, keeps a finished chunk only when its rows and files are still exactly as
  recorded; anything else (a torn last line, an edited number, a missing file) is dropped
  and its chunk runs again;
- writes the finished table in plan order (`TableSpec.order`), so the same plan gives the
  same file whichever executor ran it, in whatever order the chunks came back;
- hands the rows and each chunk's record to the experiment's `finish` (summary tables,
  figures, claims), then seals the folder.

Nothing here holds a run's rows: each chunk's are appended as it finishes, the finished
table is put in plan order by copying whole chunk segments a buffer at a time, and the
rows `finish` gets are read back from the file a row at a time (`stored_table`)."""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from hexgait.config import ExperimentConfig
from hexgait.runs import (
    COMPLETED,
    MANIFEST,
    Run,
    RunFolderError,
    atomic_write,
    create_exclusive,
    file_sha256,
    open_regular,
    open_run,
    read_manifest,
    resume_run,
    run_subdir,
)
from hexgait.study.engine.plan import Chunk, plan_sha256
from hexgait.study.engine.records import Progress, manifest_config, number_field, one_line
from hexgait.study.engine.stored_table import (
    TableRows,
    copy_segment,
    finish_table,
    segment_sha256,
    table_problems,
)
from hexgait.study.engine.table import (
    TableSpec,
    encode_header,
    encode_rows,
)

Rows = list[dict[str, Any]]
Executor = Callable[[Sequence[Chunk], Callable[[Chunk], "ChunkOutput"]],
                    Iterable[tuple[Chunk, "ChunkOutput"]]]
#: The manifest's record of the plan and of every finished chunk.
ENGINE_KEY = "engine"


@dataclass(frozen=True)
class ChunkOutput:
    """What running a chunk gives: rows for the run's table, whole files (a path relative to
    the run folder -> its bytes), and a small JSON-able record kept in the manifest."""

    rows: Rows = field(default_factory=list)
    files: dict[str, bytes] = field(default_factory=dict)
    record: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class EngineResult:
    """A finished plan: every row (typed, in plan order; a `TableRows` read from the table
    on disk each time it is iterated, so a `finish` should take what it needs in a pass or
    two and keep aggregates), each chunk's record by chunk id, how many chunks this call ran,
    and the run's wall time so far (resumptions included)."""

    rows: TableRows | Rows
    records: dict[int, dict[str, Any]]
    ran: int
    wall_s: float


@dataclass(frozen=True)
class Experiment:
    """An experiment preset: what its plan is, what a row holds, what is derived.

    `run_chunk` must be picklable (a module function or a `functools.partial` of one) to run
    on a Dask worker. `row_prefix(chunk)`: columns the client puts before each row (labels).
    `finish(run, result)` writes what the experiment derives from the rows (summary tables,
    figures, claims in the manifest) and returns the lines to print. `record`: extra
    manifest fields of a new run. `mismatch`: what a resume with another plan is told."""

    command: str
    config: ExperimentConfig
    chunks: Sequence[Chunk]
    run_chunk: Callable[[Chunk], ChunkOutput]
    finish: Callable[[Run, EngineResult], list[str]]
    table: TableSpec | None = None
    row_prefix: Callable[[Chunk], dict[str, Any]] | None = None
    record: Mapping[str, Any] = field(default_factory=dict)
    mismatch: str = "the plan differs from the one that run started with; resume with the " \
                    "same config and options"

    @property
    def episodes(self) -> int:
        return sum(c.episodes for c in self.chunks)


def local_executor(chunks: Sequence[Chunk], fn: Callable[[Chunk], ChunkOutput]
                   ) -> Iterator[tuple[Chunk, ChunkOutput]]:
    """The chunks run here, one after another (each batch on every thread it is given)."""
    from hexgait.study.engine.executors import execute

    return execute(chunks, fn)


def run_experiment(experiment: Experiment, out_dir: str | Path = "results", *,
                   resume: str | Path | None = None, executor: Executor | None = None,
                   progress: Progress | None = None,
                   echo: Callable[[str], None] = print) -> Path:
    """Run (or, with `resume`, finish) the experiment in a run folder; returns the folder.
    `progress` is told the episodes of each chunk as it finishes (and, on resume, those
    finished before)."""
    from hexgait.sim.model import model_file

    if resume is None:
        context = open_run(out_dir, experiment.command, experiment.config,
                           model_path=model_file(),
                           extra={**experiment.record, "episodes_total": experiment.episodes})
    else:
        resume = Path(resume)
        manifest = read_manifest(resume)
        source = str(resume / MANIFEST)
        if manifest.get("command") != experiment.command:
            raise RunFolderError(f"--resume {resume}: not a {experiment.command} run (command "
                                 f"{one_line(repr(manifest.get('command')), 60)})")
        record = manifest.get(ENGINE_KEY)
        if (not isinstance(record, dict)
                or record.get("plan_sha256") != plan_sha256(experiment.chunks)):
            raise RunFolderError(f"--resume {resume}: {experiment.mismatch}")
        if manifest.get("config") != experiment.config.model_dump(mode="json"):
            manifest_config(manifest, source)  # an invalid recorded config says so first
            raise RunFolderError(f"--resume {resume}: {experiment.mismatch}")
        if manifest.get("status") == COMPLETED:
            echo(f"{resume}: already complete")
            return resume
        for key in ("physics_steps", "wall_seconds"):
            number_field(manifest, key, source)
        context = resume_run(resume)
    with context as run:
        result = run_plan(run, experiment, resume=resume is not None,
                          executor=executor or local_executor, progress=progress, echo=echo)
        lines = experiment.finish(run, result)
    for line in lines:
        echo(line)
    echo(f"run folder: {run.path}")
    return run.path


def run_plan(run: Run, experiment: Experiment, *, resume: bool = False,
             executor: Executor = local_executor, progress: Progress | None = None,
             echo: Callable[[str], None] = print) -> EngineResult:
    """Run the chunks of the plan that are not finished in the open run folder (see the
    module's description); the rows and records of the whole plan."""
    chunks = list(experiment.chunks)
    table = experiment.table
    started = time.perf_counter()
    prior_wall = float(run.manifest.get("wall_seconds", 0) or 0)
    finished: list[dict[str, Any]] = []
    if resume:
        finished = _verified(run, experiment, echo)
    elif table is not None:
        with create_exclusive(run.path / table.file) as handle:
            handle.write(encode_header(table.fields, table.file))
            handle.flush()
            os.fsync(handle.fileno())
    state = {"plan_sha256": plan_sha256(chunks), "chunks_total": len(chunks),
             "episodes_total": experiment.episodes,
             "table": table.file if table else None, "chunks": finished}
    run.update(**{ENGINE_KEY: state})
    done = {int(r["id"]) for r in finished}
    by_id = {c.id: c for c in chunks}
    if progress is not None:
        for i in sorted(done):
            progress(by_id[i].episodes)
    pending = [c for c in chunks if c.id not in done]
    ran = 0
    inside = _InsideChunk(progress, pending)
    with _appender(run, table) as append, inside.listening():
        for chunk, output in executor(pending, experiment.run_chunk):
            files = {rel: _write_file(run.path, rel, data) for rel, data in output.files.items()}
            prefix = experiment.row_prefix(chunk) if experiment.row_prefix else {}
            text = ""
            if table is not None:
                text = encode_rows(table.fields, ({**prefix, **r} for r in output.rows))
            elif output.rows:
                raise ValueError(f"chunk {chunk.id}: rows, but the experiment has no table")
            data = text.encode("utf-8")
            append(data)  # on disk (fsynced) before the chunk counts as finished
            finished.append({"id": chunk.id, "episodes": chunk.episodes,
                             "rows": len(output.rows), "bytes": len(data),
                             "sha256": hashlib.sha256(data).hexdigest(), "files": files,
                             "record": output.record})
            ran += 1
            run.update(**{ENGINE_KEY: {**state, "chunks": finished}},
                       wall_seconds=round(prior_wall + time.perf_counter() - started, 3))
            inside.finished(chunk)
    rows: TableRows | Rows = []
    if table is not None:
        # chunks arrive in any order (a cluster, a resume): the finished file is written in
        # plan order, so the same plan gives the same file whichever executor ran it
        rows = finish_table(run.path / table.file, table, finished,
                            complete=len(finished) == len(chunks))
    wall = round(prior_wall + time.perf_counter() - started, 3)
    run.update(wall_seconds=wall)
    return EngineResult(rows, {int(r["id"]): r.get("record") or {} for r in finished}, ran,
                        wall)


class _InsideChunk:
    """`progress` is told each chunk's episodes when it finishes. A sink with a `partial`
    method (the CLI's bar) is also told, as a chunk that runs in this process (the local
    executor: in plan order) steps its batches, shares of its episodes (never all of them),
    taken back when it finishes; so a bar moves inside a chunk and its ETA is real. A chunk
    run elsewhere (Dask) is told only when it finishes."""

    #: the share of the chunk in flight that its steps may show before it finishes
    MOST = 0.999

    def __init__(self, progress: Progress | None, pending: Sequence[Chunk]):
        self.progress = progress
        self.partial = getattr(progress, "partial", None)
        self.order = [c.id for c in pending]  # the order the local executor runs them in
        self.sizes = {c.id: c.episodes for c in pending}
        self.told = 0.0  # shares told of the chunk in flight

    def step(self, episodes: float) -> None:
        if self.partial is None or not self.order:
            return
        # the chunk in flight is the first pending one (chunks run here run in plan order)
        more = min(self.told + episodes, self.MOST * self.sizes[self.order[0]]) - self.told
        if more > 0:
            self.told += more
            self.partial(more)

    def finished(self, chunk: Chunk) -> None:
        if self.order and self.order[0] == chunk.id and self.told and self.partial:
            self.partial(-self.told)
        if self.order and self.order[0] == chunk.id:
            self.told = 0.0
        if chunk.id in self.order:
            self.order.remove(chunk.id)
        if self.progress is not None:
            self.progress(chunk.episodes)

    @contextlib.contextmanager
    def listening(self) -> Iterator[None]:
        from hexgait.sim.runner import STEP_LISTENER

        token = STEP_LISTENER.set(self.step if self.partial is not None else None)
        try:
            yield
        finally:
            STEP_LISTENER.reset(token)


# ---------------------------------------------------------------------------------------------
# Writing


class _Appender:
    def __init__(self, path: Path | None):
        self.handle = None
        if path is not None:
            fd = os.open(path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0))
            self.handle = os.fdopen(fd, "ab")

    def __call__(self, data: bytes) -> None:
        if self.handle is None or not data:
            return
        self.handle.write(data)
        self.handle.flush()
        os.fsync(self.handle.fileno())

    def __enter__(self):
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.handle is not None:
            self.handle.close()


def _appender(run: Run, table: TableSpec | None) -> _Appender:
    return _Appender(run.path / table.file if table is not None else None)


def _safe_rel(rel: str) -> PurePosixPath:
    path = PurePosixPath(rel)
    if path.is_absolute() or not path.parts or any(p in ("", ".", "..") for p in path.parts):
        raise ValueError(f"a chunk's file {rel!r}: not a plain path inside the run folder")
    return path


def _write_file(run_dir: Path, rel: str, data: bytes) -> str:
    """The chunk's file written whole (or not at all); its SHA-256."""
    path = _safe_rel(rel)
    parent = run_dir
    for part in path.parts[:-1]:
        parent = run_subdir(parent, part)
    with atomic_write(parent / path.name, "wb") as handle:
        handle.write(data)
    return hashlib.sha256(data).hexdigest()


# ---------------------------------------------------------------------------------------------
# Resuming


def _verified(run: Run, experiment: Experiment, echo: Callable[[str], None]
              ) -> list[dict[str, Any]]:
    """The finished chunks whose rows and files are exactly as recorded; the table rewritten
    to hold only their rows. Everything else is dropped (said on `echo`) and runs again."""
    state = run.manifest.get(ENGINE_KEY) or {}
    recorded = state.get("chunks")
    ids = {c.id for c in experiment.chunks}
    if not isinstance(recorded, list):
        recorded = []
    table = experiment.table
    with contextlib.ExitStack() as stack:
        source, size, offset = None, 0, 0  # the table as it is, read a segment at a time
        if table is not None:
            path = run.path / table.file
            try:
                if path.exists():
                    source = stack.enter_context(open_regular(path))
                    size = os.fstat(source.fileno()).st_size
            except OSError as exc:
                raise RunFolderError(f"{path}: cannot be read ({type(exc).__name__})"
                                     ) from None
            header = encode_header(table.fields, table.file).encode()
            if size and source.read(len(header)) != header:
                echo(f"resume: {table.file}: its header is not the experiment's; every chunk "
                     "runs again")
                source, size = None, 0
                recorded = []
            offset = len(header)
        kept: list[dict[str, Any]] = []
        starts: list[int] = []  # where each kept chunk's rows are in the table as it is
        seen: set[int] = set()
        for rec in recorded:
            ok = (isinstance(rec, dict) and rec.get("id") in ids and rec.get("id") not in seen
                  and isinstance(rec.get("bytes"), int) and rec["bytes"] >= 0
                  and isinstance(rec.get("sha256"), str)
                  and isinstance(rec.get("files", {}), dict))
            if not ok:
                echo(f"resume: {ENGINE_KEY}.chunks: an unreadable or repeated record dropped; "
                     "its chunk runs again")
                continue
            start = offset
            if table is not None:
                offset += rec["bytes"]
                if segment_sha256(source, start, rec["bytes"]) != rec["sha256"]:
                    echo(f"resume: {table.file}: the rows of chunk {rec['id']} are not as "
                         "recorded (edited or torn); the chunk runs again")
                    continue
            bad = next(((rel, why) for rel, digest in rec.get("files", {}).items()
                        if (why := _file_problem(run.path, rel, digest))), None)
            if bad is not None:
                echo(f"resume: {bad[0]}: {bad[1]}; its chunk ({rec['id']}) runs again")
                continue
            seen.add(rec["id"])
            kept.append(rec)
            starts.append(start)
        if table is not None:
            tail = size - offset if size else 0
            if tail > 0:
                echo(f"resume: {table.file}: {tail} byte(s) after the last finished chunk (an "
                     "unfinished chunk) dropped; it runs again")
            with atomic_write(run.path / table.file, "wb") as handle:
                handle.write(header)
                for rec, start in zip(kept, starts, strict=True):
                    if rec["bytes"]:  # nothing to copy (the table may even be missing)
                        source.seek(start)
                        copy_segment(source, rec, handle)
    return kept


def _file_problem(run_dir: Path, rel: str, digest: Any) -> str | None:
    """Why a chunk's file is not as recorded, or None when it is."""
    try:
        path = run_dir / _safe_rel(rel)
    except ValueError as exc:
        return str(exc)
    if path.is_symlink() or not path.is_file():
        return "missing"
    try:
        if not isinstance(digest, str) or file_sha256(path) != digest:
            return "its SHA-256 differs from the one recorded when it was written"
    except OSError as exc:
        return f"cannot be read ({type(exc).__name__})"
    return None


def completeness_problems(run_dir: Path, manifest: Mapping[str, Any]) -> list[str]:
    """What a finished run folder lacks against its own plan (for `hexgait check`): chunks
    of the plan not recorded as finished, episodes short of the plan's total, a table whose
    rows or bytes are not the recorded chunks'. One line each; [] for a whole run or a run
    the engine did not make."""
    state = manifest.get(ENGINE_KEY)
    if state is None:
        return []
    if not isinstance(state, dict) or not isinstance(state.get("chunks"), list):
        return [f"FAIL: {MANIFEST}: '{ENGINE_KEY}' is not the engine's record of the plan"]
    chunks = [c for c in state["chunks"] if isinstance(c, dict)]
    total, episodes = state.get("chunks_total"), state.get("episodes_total")
    ids = [c.get("id") for c in chunks]
    lines = []
    if not isinstance(total, int) or sorted(i for i in ids if isinstance(i, int)) != list(
            range(total)) or len(chunks) != len(state["chunks"]):
        lines.append(f"FAIL: {len(set(ids))} of the plan's {total} chunks are recorded as "
                     "finished (each once)")
    found = sum(c.get("episodes", 0) for c in chunks if isinstance(c.get("episodes"), int))
    if found != episodes or manifest.get("episodes_total") != episodes:
        lines.append(f"FAIL: {found} episodes finished, the plan has "
                     f"{manifest.get('episodes_total')}")
    table = state.get("table")
    if isinstance(table, str):
        try:
            with open_regular(Path(run_dir) / table) as source:
                lines += table_problems(source, table, chunks, check_rows=not lines)
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            return [*lines, f"FAIL: {table}: cannot be read ({one_line(str(exc), 80)})"]
    return lines
