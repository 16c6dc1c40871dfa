"""The run's table as it is stored, never held whole: `TableRows` reads it back a row at a
time, `finish_table` puts a finished run's table in plan order by copying whole chunk
segments (`COPY_BYTES` at a time, each checked against the SHA-256 recorded when it was
written), and the checks of resume and `hexgait check` hash it a segment at a time. So a
run's memory does not grow with its table (docs/engine.md, "Bounded memory")."""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from hexgait.runs import RunFolderError, atomic_write, open_regular
from hexgait.study.engine.records import one_line
from hexgait.study.engine.table import DataError, TableSpec, encode_header, typed_row

NOT_ONE_RUN = ("chunk {chunk}: its rows are not one run of the table in plan order; the "
               "plan's chunks must follow TableSpec.order")
#: The bytes read (and written) at a time when the finished table is checked and ordered.
COPY_BYTES = 1 << 20


def unlike_chunk(source: IO[bytes], start: int, finished: Sequence[Mapping[str, Any]]
                 ) -> int | None:
    """The first chunk (by id) whose rows are not, in the finished table `source` (in plan
    order, its rows from byte `start`), one run with the digest recorded when they were
    written; None when every chunk's are. A plan's chunks follow its table's order, so they
    are. Read a segment at a time."""
    offset = start
    for rec in sorted(finished, key=lambda r: r["id"]):
        if segment_sha256(source, offset, rec["bytes"]) != rec.get("sha256"):
            return rec["id"]
        offset += rec["bytes"]
    return None


def _header_and_rows(source: IO[bytes], name: str) -> tuple[list[str] | None, int]:
    """The header of a CSV and how many records follow it, read a row at a time from the
    start of `source` (left open); DataError naming `name` when it is not CSV."""
    source.seek(0)
    text = io.TextIOWrapper(source, encoding="utf-8", newline="")
    try:
        reader = csv.reader(text, strict=True)
        header = next(reader, None)
        return header, sum(1 for _ in reader)
    except csv.Error as exc:
        raise DataError(f"{name}: not CSV ({one_line(str(exc), 80)})") from None
    finally:
        text.detach()


class TableRows:
    """The rows of a run's table as they are on disk: each iteration reads the file again,
    a row at a time, typed as `table.typed_rows` types them; `len()` is the finished chunks'
    recorded row count (nothing read). So a finished run's rows never need to fit in memory.
    Indexing reads up to the row asked for (for a test or a small table, not for a loop)."""

    def __init__(self, path: Path, spec: TableSpec, count: int):
        self.path, self.spec, self.count = path, spec, count

    def __len__(self) -> int:
        return self.count

    def __bool__(self) -> bool:
        return self.count > 0

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for line, record in self.records():
            try:
                yield typed_row(self.spec, record)
            except ValueError:
                raise DataError(f"{self.spec.file}: line {line}: {len(record)} fields, the "
                                f"table has {len(self.spec.fields)}") from None

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not -self.count <= index < self.count:
            raise IndexError(f"row {index} of {self.count}")
        return next(itertools.islice(iter(self), index % self.count, None))

    def records(self) -> Iterator[tuple[int, list[str]]]:
        """(line, record) of every row after the header, the header checked first."""
        with open_regular(self.path) as raw, \
                io.TextIOWrapper(raw, encoding="utf-8", newline="") as text:
            reader = csv.reader(text, strict=True)
            try:
                if next(reader, None) != list(self.spec.fields):
                    raise RunFolderError(f"{self.path}: its columns are not the experiment's")
                for record in reader:
                    yield reader.line_num, record
            except csv.Error as exc:
                raise DataError(f"{self.spec.file}: not CSV ({one_line(str(exc), 80)})"
                                ) from None


def finish_table(path: Path, table: TableSpec, finished: Sequence[Mapping[str, Any]], *,
                 complete: bool) -> TableRows:
    """The run's table and its rows (`TableRows`); when the plan is `complete`, first put in
    plan order (`_write_in_plan_order`) and its rows checked to follow `table.order`: a
    segment not as recorded, or rows out of order (a preset's bug), is a ValueError naming
    the chunk, said before the folder is sealed."""
    rows = TableRows(path, table, sum(int(r["rows"]) for r in finished))
    if complete:
        _write_in_plan_order(path, table, finished)
        bad = _unordered_chunk(rows, table, finished)
        if bad is not None:
            raise ValueError(NOT_ONE_RUN.format(chunk=bad))
    return rows


def _write_in_plan_order(path: Path, table: TableSpec, finished: Sequence[Mapping[str, Any]]
                         ) -> None:
    """The table in plan order: the chunks' byte segments (in the order they were appended,
    `finished`) copied in chunk-id order, `COPY_BYTES` at a time, into a temporary file that
    then replaces it; left as it is when the chunks came in id order. Either way each
    segment's SHA-256 is checked against the one recorded when it was written, and the first
    chunk (by id) whose segment is not as recorded is a ValueError."""
    header = encode_header(table.fields, table.file).encode("utf-8")
    starts, at = {}, len(header)
    for rec in finished:
        starts[rec["id"]], at = at, at + rec["bytes"]
    by_id = sorted(finished, key=lambda r: r["id"])
    with open_regular(path) as source:
        if source.read(len(header)) != header:
            raise RunFolderError(f"{path}: its columns are not the experiment's")
        size = os.fstat(source.fileno()).st_size
        if size != at:
            raise RunFolderError(f"{path}: {size} bytes, the finished chunks wrote {at}")
        if [r["id"] for r in finished] == [r["id"] for r in by_id]:
            for rec in by_id:
                copy_segment(source, rec, None)
            return
        with atomic_write(path, "wb") as out:
            out.write(header)
            for rec in by_id:
                source.seek(starts[rec["id"]])
                copy_segment(source, rec, out)


def copy_segment(source: IO[bytes], rec: Mapping[str, Any], out: IO[bytes] | None) -> None:
    """The chunk's rows from `source`'s position to `out` (None: only checked), its digest
    checked as they pass."""
    digest, left = hashlib.sha256(), rec["bytes"]
    while left > 0:
        data = source.read(min(left, COPY_BYTES))
        if not data:
            break
        digest.update(data)
        left -= len(data)
        if out is not None:
            out.write(data)
    if left or digest.hexdigest() != rec.get("sha256"):
        raise ValueError(NOT_ONE_RUN.format(chunk=rec["id"]))


def _unordered_chunk(rows: TableRows, table: TableSpec, finished: Sequence[Mapping[str, Any]]
                     ) -> int | None:
    """The chunk (by id) holding the first row that sorting the finished table by
    `table.order` would move, or None when it is sorted: a chunk whose rows are out of order,
    or chunk ids that do not follow the order, are a preset's bug."""
    if not table.order:
        return None
    index = [table.fields.index(k) for k in table.order]

    def keys() -> Iterator[tuple[int, ...]]:
        return (tuple(int(record[i]) for i in index) for _, record in rows.records())

    last, late = None, None
    for key in keys():
        if last is not None and key < last:
            late = key
            break
        last = key
    if late is None:
        return None
    # a stable sort puts `late` before the first row whose key is greater: the first row moved
    moved = next(i for i, key in enumerate(keys()) if key > late)
    end = 0
    for rec in sorted(finished, key=lambda r: r["id"]):
        end += int(rec["rows"])
        if moved < end:
            return int(rec["id"])
    return None  # pragma: no cover - `moved` is a row of the table


def segment_sha256(source: IO[bytes] | None, start: int, length: int) -> str:
    """The SHA-256 of the bytes of `source` (None: an empty file) from `start`, at most
    `length` of them (fewer where the file ends), read `COPY_BYTES` at a time."""
    digest = hashlib.sha256()
    if source is not None:
        source.seek(start)
        while length > 0 and (data := source.read(min(length, COPY_BYTES))):
            digest.update(data)
            length -= len(data)
    return digest.hexdigest()


def table_problems(source: IO[bytes], table: str, chunks: Sequence[Mapping[str, Any]], *,
                    check_rows: bool) -> list[str]:
    """A finished table's rows and bytes against the recorded chunks' (`check_rows`: also
    each chunk's digest), the table read a row (a segment) at a time."""
    header, count = _header_and_rows(source, table)
    length = os.fstat(source.fileno()).st_size
    rows = sum(c.get("rows", 0) for c in chunks if isinstance(c.get("rows"), int))
    head = len(encode_header(header, check=False).encode()) if header is not None else 0
    size = head + sum(c.get("bytes", 0) for c in chunks if isinstance(c.get("bytes"), int))
    if header is None or count != rows or length != size:
        found = count if header is not None else 0
        return [f"FAIL: {table}: {found} rows in {length} bytes, the finished chunks wrote "
                f"{rows} rows in {size} bytes"]
    bad = unlike_chunk(source, head, chunks) if check_rows else None
    if bad is not None:
        return [f"FAIL: {table}: the rows of chunk {bad} are not the ones it wrote (edited "
                "after the chunk finished)"]
    return []
