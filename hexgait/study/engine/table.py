"""The CSV tables of a run folder: the run's table the engine streams rows to (`TableSpec`,
`encode_rows`, `parse_records`), and reading any table back strictly: the header, the column
count and each value's type, with one-line errors naming the file and line."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


def _cell(value: Any) -> Any:
    return "" if value is None else value


def encode_rows(fields: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> str:
    """Rows as CSV text (the csv module's dialect: CRLF ends a row; None is an empty cell);
    ValueError for a row whose keys are not `fields`."""
    out = io.StringIO(newline="")
    writer = csv.DictWriter(out, fieldnames=list(fields))
    writer.writerows({k: _cell(v) for k, v in r.items()} for r in rows)
    return out.getvalue()


def encode_header(fields: Sequence[str]) -> str:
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


def typed_rows(spec: TableSpec, records: Iterable[Sequence[str]]) -> list[dict[str, Any]]:
    """Records (without the header) as dicts, typed with `parse_value`."""
    return [{k: parse_value(v, k in spec.text) for k, v in zip(spec.fields, r, strict=True)}
            for r in records]


def plan_order(spec: TableSpec, records: list[list[str]]) -> list[list[str]]:
    """The records sorted by the spec's `order` columns (as integers)."""
    index = [spec.fields.index(k) for k in spec.order]
    return sorted(records, key=lambda r: tuple(int(r[i]) for i in index))
