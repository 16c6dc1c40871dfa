"""The CSV tables of a run folder: the run's table the engine streams rows to (`TableSpec`,
`encode_rows`, `parse_records`), and reading any table back strictly: the header, the column
count and each value's type, with one-line errors naming the file and line."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.columns import cell, check_columns
from hexgait.runs import read_regular
from hexgait.study.engine.records import one_line


class DataError(ValueError):
    """A data file whose content cannot give the claims (one line)."""


def csv_rows(run_dir: Path, name: str, fields: tuple[str, ...]) -> list[dict[str, str]]:
    try:
        text = read_regular(run_dir / name).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{name}: cannot be read ({one_line(str(exc), 80)})") from None
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        if tuple(reader.fieldnames or ()) != fields:
            raise DataError(f"{name}: the header is not {','.join(fields)}")
        rows = list(reader)
    except csv.Error as exc:
        raise DataError(f"{name}: not CSV ({one_line(str(exc), 80)})") from None
    for line, row in enumerate(rows, start=2):
        if None in row or any(v is None for v in row.values()):
            raise DataError(f"{name}: line {line}: not {len(fields)} columns")
    return rows


def typed(name: str, line: int, value: str, kind: type) -> Any:
    try:
        return kind(value)
    except ValueError:
        raise DataError(f"{name}: line {line}: {value!r} is not {kind.__name__}") from None


def same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return type(a) is type(b) and a == b




# ---------------------------------------------------------------------------------------------
# The run's table: rows streamed as chunks finish


@dataclass(frozen=True)
class TableSpec:
    """The CSV an experiment streams its rows to: its columns, the columns kept as text
    (labels; the others are read back as int, float or None for an empty cell), and the
    integer columns whose order the finished file is written in (plan order)."""

    file: str
    fields: tuple[str, ...]
    text: tuple[str, ...] = ()
    order: tuple[str, ...] = ()


def _cell(name: str, value: Any) -> Any:
    return "" if value is None else cell(name, value)


def encode_rows(fields: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> str:
    """Rows as CSV text (the csv module's dialect: CRLF ends a row; None is an empty cell;
    each number at its unit's resolution, `hexgait.columns.cell`); ValueError for a row
    whose keys are not `fields`."""
    out = io.StringIO(newline="")
    writer = csv.DictWriter(out, fieldnames=list(fields))
    writer.writerows({k: _cell(k, v) for k, v in r.items()} for r in rows)
    return out.getvalue()


def encode_header(fields: Sequence[str], table: str = "table", check: bool = True,
                  free: Sequence[str] = ()) -> str:
    """The header row; its column names checked against the naming rule
    (`hexgait.columns.check_columns`, ColumnNameError naming `table`) unless `check` is
    False (a header read back from an existing file); `free`: columns named by data."""
    if check:
        check_columns(fields, table, free)
    out = io.StringIO(newline="")
    csv.writer(out).writerow(fields)
    return out.getvalue()


def parse_value(value: str, text: bool = False) -> Any:
    """A cell as written by `encode_rows`: int, float, None for empty, else the string."""
    if text:
        return value
    if value == "":
        return None
    try:
        return int(value)
    except ValueError:
        pass
    try:
        return float(value)
    except ValueError:
        return value


def parse_records(content: str, source: str) -> list[list[str]]:
    """The CSV records of `content` (never split on anything but the CSV's own row ends, so
    a value may hold any character); DataError naming `source` when it is not CSV."""
    try:
        return list(csv.reader(io.StringIO(content, newline=""), strict=True))
    except csv.Error as exc:
        raise DataError(f"{source}: not CSV ({one_line(str(exc), 80)})") from None


def typed_row(spec: TableSpec, record: Sequence[str]) -> dict[str, Any]:
    """A record as a dict, typed with `parse_value`; ValueError when it is not one value a
    column."""
    return {k: parse_value(v, k in spec.text) for k, v in zip(spec.fields, record, strict=True)}


def typed_rows(spec: TableSpec, records: Iterable[Sequence[str]]) -> list[dict[str, Any]]:
    """Records (without the header) as dicts, typed with `parse_value`."""
    return [typed_row(spec, r) for r in records]


# ---------------------------------------------------------------------------------------------
# Bounded reading of files that come from a user or a run folder

#: The largest table hexgait reads whole (a run's CSV given to `load_run`, a measured
#: track): checked before reading. The engine streams the table of the run it writes
#: (`runner.TableRows`), which may be larger.
MAX_TABLE_BYTES = 64 << 20
#: The most rows a measured track may have, and the longest field of any CSV read here.
MAX_TABLE_ROWS = 1_000_000
MAX_FIELD_CHARS = 4096
#: Times and coordinates of a measured track (s, m): finite and at most this large.
MAX_MAGNITUDE = 1e6


def read_limited(path: Path, source: str, max_bytes: int | None = None) -> str:
    """A regular text file's content, its size checked before it is read (DataError, one
    line naming `source`); a UTF-8 byte-order mark is dropped."""
    try:
        size = os.lstat(path).st_size
    except OSError as exc:
        raise DataError(f"{source}: cannot be read ({one_line(exc.strerror or str(exc), 60)})"
                        ) from None
    max_bytes = MAX_TABLE_BYTES if max_bytes is None else max_bytes
    if size > max_bytes:
        raise DataError(f"{source}: {size:,} bytes; at most {max_bytes:,} are read")
    try:
        return read_regular(path).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise DataError(f"{source}: cannot be read ({one_line(exc.strerror or str(exc), 60)})"
                        ) from None


def numeric_columns(path: Path, columns: Sequence[str], source: str, *,
                    max_rows: int | None = None, magnitude: float = MAX_MAGNITUDE
                    ) -> np.ndarray:
    """The named columns of a CSV with a header as an (n, len(columns)) float array, read
    within limits (file size, rows, field length) and checked: each column named once,
    every value a finite number of at most `magnitude`. DataError (one line) otherwise."""
    max_rows = MAX_TABLE_ROWS if max_rows is None else max_rows
    text = read_limited(path, source)
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    try:
        header = [h.strip() for h in next(reader, [])]
        if any(len(h) > MAX_FIELD_CHARS for h in header):
            raise DataError(f"{source}: a header field is over {MAX_FIELD_CHARS} characters")
        missing = [c for c in columns if c not in header]
        if missing:
            raise DataError(f"{source}: missing column(s) {', '.join(missing)}; the header must "
                            f"name {', '.join(columns)} (found: "
                            f"{one_line(', '.join(header), 120) or 'none'})")
        twice = [c for c in columns if header.count(c) > 1]
        if twice:
            raise DataError(f"{source}: column {twice[0]} appears {header.count(twice[0])} "
                            "times; name each column once")
        index = [header.index(c) for c in columns]
        rows = []
        for line, record in enumerate(reader, start=2):
            if len(rows) >= max_rows:
                raise DataError(f"{source}: more than {max_rows:,} rows")
            if any(len(v) > MAX_FIELD_CHARS for v in record):
                raise DataError(f"{source}: line {line}: a field is over {MAX_FIELD_CHARS} "
                                "characters")
            if len(record) != len(header):
                raise DataError(f"{source}: line {line}: {len(record)} fields, the header has "
                                f"{len(header)}")
            try:
                values = [float(record[i]) for i in index]
            except ValueError:
                raise DataError(f"{source}: line {line}: {', '.join(columns)} must be numbers, "
                                f"got {one_line(repr([record[i] for i in index]), 80)}"
                                ) from None
            if not all(math.isfinite(v) and abs(v) <= magnitude for v in values):
                raise DataError(f"{source}: line {line}: a value is not finite or beyond "
                                f"±{magnitude:g}")
            rows.append(values)
    except csv.Error as exc:
        raise DataError(f"{source}: not CSV ({one_line(str(exc), 80)})") from None
    return np.array(rows, dtype=float).reshape(len(rows), len(columns))


def write_csv(path: Path, fields: Sequence[str], rows: Iterable[Mapping[str, Any]], *,
              exact: bool = False, free: Sequence[str] = ()) -> None:
    """A whole table to `path` (written whole or not at all): the header checked against the
    naming rule, each row's `fields` in order, None an empty cell, numbers at their unit's
    resolution (`hexgait.columns.cell`) unless `exact` (floats as repr: a table whose claims
    `hexgait check` recomputes from the values as measured, bit for bit)."""
    from hexgait.runs import atomic_write

    header = encode_header(fields, path.name, free=free)
    if exact:
        out = io.StringIO(newline="")
        csv.writer(out).writerows([_exact(r[k]) for k in fields] for r in rows)
        body = out.getvalue()
    else:
        body = encode_rows(fields, ({k: r[k] for k in fields} for r in rows))
    with atomic_write(path, newline="") as handle:
        handle.write(header + body)


def _exact(value: Any) -> Any:
    return "" if value is None else value
