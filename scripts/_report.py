"""What the analysis scripts share: build a result, then print it as a markdown table or as
JSON; a config's problems are `error:` lines on stderr and exit 2 (no traceback)."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from typing import Any

from hexgait.reading import ConfigError


def run_report(build: Callable[[], Any], markdown: Callable[[Any], str], as_json: bool) -> int:
    try:
        data = build()
    except ConfigError as exc:
        print("\n".join(f"error: {p}" for p in exc.problems), file=sys.stderr)
        return 2
    if as_json:
        print(json.dumps(data, indent=1))
    else:
        sys.stdout.write(markdown(data))
    return 0
