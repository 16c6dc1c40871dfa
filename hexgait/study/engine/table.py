"""Reading the CSV files of a run folder back, strictly: the header, the column count and
each value's type, with one-line errors naming the file and line."""

from __future__ import annotations

import csv
import io
import math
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


