"""A table of an analysis command's run folder as two files: `<stem>.csv` (the engine's CSV
encoding: a header, then a row per record, None an empty cell) and `<stem>.md` (the markdown
the docs quote), each written whole or not at all (`hexgait.runs.atomic_write`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hexgait.runs import atomic_write
from hexgait.study.engine.table import encode_header, encode_rows


def write_table(run_dir: Path, stem: str, rows: Sequence[Mapping[str, Any]], markdown: str
                ) -> list[str]:
    """Write `<stem>.csv` (columns: the first row's keys, in order) and `<stem>.md`; returns
    their names."""
    fields = list(rows[0]) if rows else []
    with atomic_write(run_dir / f"{stem}.csv", newline="") as handle:
        handle.write(encode_header(fields, f"{stem}.csv") + encode_rows(fields, rows))
    with atomic_write(run_dir / f"{stem}.md") as handle:
        handle.write(markdown)
    return [f"{stem}.csv", f"{stem}.md"]
