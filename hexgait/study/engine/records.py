"""What the experiments share: claims as records, one-line messages, the config a run was
made with, progress callbacks and their totals."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from hexgait.config import ExperimentConfig, config_from_mapping
from hexgait.reading import ConfigError
from hexgait.runs import RunFolderError

Progress = Callable[[int], None]  # told what just finished (recall steps, or episodes; a sink
#                                  with a `partial` method is also told shares of the chunk
#                                  in flight: `engine.runner._InsideChunk`)


def claim(name: str, value: float, threshold: float, passed: bool, **extra: Any
          ) -> dict[str, Any]:
    """A claim as the manifest records it and `hexgait check` recomputes it."""
    return {"name": name, "value": value, "threshold": threshold, "pass": bool(passed), **extra}


def one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def manifest_config(manifest: dict[str, Any], source: str) -> ExperimentConfig:
    """The config a run was made with, or RunFolderError (one line)."""
    data = manifest.get("config")
    if not isinstance(data, dict):
        raise RunFolderError(f"{source}: 'config' is missing or not a mapping")
    try:
        return config_from_mapping(data, source)
    except ConfigError as exc:
        more = len(exc.problems) - 1
        first = one_line(exc.problems[0] if exc.problems else str(exc))
        raise RunFolderError(f"{first} (the run's config is not valid"
                             + (f"; {more} more problem(s))" if more > 0 else ")")) from None


def number_field(manifest: dict[str, Any], key: str, source: str) -> float:
    value = manifest.get(key, 0)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RunFolderError(f"{source}: '{key}' is not a number: {one_line(repr(value), 60)}")
    return value


