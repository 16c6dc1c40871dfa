"""Reading the plain-data specs of the benchmark (`benchmark_suite`) and of its tuning
(`benchmark_tuning`): one-line errors naming the file and the dotted key, numbers in a range,
mappings of dotted config overrides."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from hexgait.reading import ConfigError
from hexgait.study.engine.records import one_line


def bad(source: str, key: str, message: str) -> ConfigError:
    return ConfigError([one_line(f"{source}: {key}: {message}", 400)])


def number(data: Mapping[str, Any], key: str, source: str, default: Any, *, low: float,
           high: float, integer: bool = False, where: str = "", required: bool = False
           ) -> Any:
    """data[key] (`default` when absent), a finite number (an integer when `integer`) in
    low..high; None (absent or null) is allowed when the default is None and the key is not
    `required`. `where` prefixes the key's name in the message."""
    value = data.get(key, default)
    if value is None and default is None and not required:
        return None
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value) \
            or not low <= value <= high:
        what = "an integer" if integer else "a number"
        raise bad(source, where + key, f"must be {what} in {low:g}..{high:g}, got "
                                       f"{one_line(repr(value), 60)}")
    return value


def overrides(value: Any, source: str, key: str) -> dict[str, Any]:
    """A mapping of dotted config keys to values (None: empty)."""
    if value is None:
        return {}
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise bad(source, key, "must be a mapping of dotted config keys to values, e.g. "
                               "{world.terrain.kind: steps}")
    return dict(value)


def entry(value: Any, source: str, where: str, allowed: set[str], kind: str) -> Mapping[str, Any]:
    """A spec's named entry: a mapping whose keys are all `allowed` (a `kind` key)."""
    if not isinstance(value, Mapping):
        raise bad(source, where, f"must be a mapping with keys {', '.join(sorted(allowed))}")
    unknown = sorted(str(k) for k in value if k not in allowed)
    if unknown:
        raise bad(source, f"{where}.{unknown[0]}", f"not a {kind} key (allowed: "
                                                   f"{', '.join(sorted(allowed))})")
    return value
