"""The benchmark's suite (docs/benchmark.md): plain YAML data saying what to run, parsed and
validated here into a `Suite`, then into every point's overrides (`plan_suite`).

Three shorthands are expanded when the file is read, so that a run's manifest records the
suite as plain overrides (and `--resume` needs no other file):
- `ladders`: a terrain kind at levels that are multiples of a physical anchor measured on the
  model (`hexgait.sim.anchors`), e.g. a step rise of 0.5, 1, 1.5, 2 and 2.5 foot clearances;
  each level becomes a terrain named `<ladder>_<level>x` and the ladder a `levels` group;
- a controller's `config_file`: a config file (relative to the suite's folder) whose top-level
  sections (layout, gaits, ...) become the controller's overrides;
- `reference`: the controller every other one is compared with, seed by seed (default: the
  first)."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

from hexgait.config import (
    ExperimentConfig,
    default_config,
    examples_dir,
    steps_lasting,
    with_overrides,
)
from hexgait.reading import ConfigError, read_yaml_mapping
from hexgait.study.engine.plan import first_problem
from hexgait.study.engine.records import one_line
from hexgait.study.experiments.spec_fields import bad as _bad
from hexgait.study.experiments.spec_fields import entry as _entry
from hexgait.study.experiments.spec_fields import number as _number
from hexgait.study.experiments.spec_fields import overrides as _overrides

AXES = ("controllers", "terrains", "faults")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}$")
_KEYS = {"name", "seeds", "first_seed", "chunk_size", "duration_s", "pass_rate", "base", *AXES,
         "levels", "quick", "ladders", "reference", "ladder_levels", "controller_files"}
_QUICK_KEYS = {"seeds", "chunk_size", "duration_s", "base", *AXES}
_LADDER_KEYS = {"terrain", "key", "anchor", "levels"}
MAX_SEEDS = 10000
MAX_LEVELS = 12


def default_suite_path() -> Path:
    return examples_dir() / "benchmark" / "default.yaml"


@dataclass(frozen=True)
class Suite:
    """A benchmark suite: plain data (the manifest records it as is)."""

    name: str
    seeds: int
    chunk_size: int
    duration_s: float | None  # None: each point's own simulation.recall_steps
    pass_rate: float
    base: dict[str, Any]
    controllers: dict[str, dict[str, Any]]
    terrains: dict[str, dict[str, Any]]
    faults: dict[str, dict[str, Any]]
    levels: dict[str, list[str]] = field(default_factory=dict)
    quick: dict[str, Any] = field(default_factory=dict)
    reference: str = ""
    #: per ladder: its key, anchor, the anchor's measured value and each level's value
    ladder_levels: dict[str, dict[str, Any]] = field(default_factory=dict)
    controller_files: dict[str, str] = field(default_factory=dict)  # where each came from
    #: the first seed of every cell: seeds first_seed .. first_seed + seeds - 1 (a suite
    #: held out from a study that chose its controller on seeds 0..)
    first_seed: int = 0
    source: str = "suite"

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.seeds))

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("source")
        return out


def _check_name(name: Any, source: str, key: str) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad(source, key, "a name must be 1-64 letters, digits or _ . + - (it names "
                                "table rows and files)")
    return name


def _axis(data: Mapping[str, Any], key: str, source: str, *, required: bool = True
          ) -> dict[str, dict[str, Any]]:
    entries = data.get(key)
    if entries is None and not required:
        return {}
    if not isinstance(entries, Mapping) or not entries:
        raise _bad(source, key, "must be a non-empty mapping of names to override mappings")
    return {_check_name(name, source, f"{key}.{name}"): _overrides(value, source,
                                                                     f"{key}.{name}")
            for name, value in entries.items()}


def _config_sections(path_text: Any, folder: Path | None, source: str, key: str
                     ) -> tuple[dict[str, Any], str]:
    """A controller's `config_file` as overrides: each top-level section the file sets, as
    the loaded config has it (the file laid over the embedded default)."""
    from hexgait.config import load_config

    if not isinstance(path_text, str) or not path_text:
        raise _bad(source, key, "must be the path of a config file (relative to the suite's "
                                "folder)")
    path = Path(path_text)
    if not path.is_absolute() and folder is not None:
        path = folder / path
    if not path.is_file():
        raise _bad(source, key, f"no such config file: {path}")
    raw = read_yaml_mapping(path, empty="the file is empty; expected a config")
    try:
        dump = load_config(path).model_dump(mode="json")
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None
    return {section: dump[section] for section in raw}, path_text


def _ladders(data: Any, source: str) -> tuple[dict[str, dict[str, Any]],
                                              dict[str, dict[str, Any]]]:
    """The terrains of each ladder (name -> overrides) and what each level was anchored to."""
    from hexgait.sim.anchors import ANCHOR_MEANING, anchors

    if not isinstance(data, Mapping):
        raise _bad(source, "ladders", "must map a ladder name to {terrain, key, anchor, "
                                      "levels}")
    measured = anchors().as_dict()
    terrains: dict[str, dict[str, Any]] = {}
    info: dict[str, dict[str, Any]] = {}
    for name, spec in data.items():
        where = f"ladders.{_check_name(name, source, f'ladders.{name}')}"
        spec = _entry(spec, source, where, _LADDER_KEYS, "ladder")
        terrain = _overrides(spec.get("terrain"), source, f"{where}.terrain")
        key = spec.get("key")
        if not isinstance(key, str) or not key.startswith("world.terrain."):
            raise _bad(source, f"{where}.key", "must be a dotted world.terrain.* key (the size "
                                               f"the levels set), got {one_line(repr(key), 60)}")
        anchor = spec.get("anchor")
        if anchor not in ANCHOR_MEANING:
            raise _bad(source, f"{where}.anchor", f"must be one of {', '.join(ANCHOR_MEANING)}, "
                                                  f"got {one_line(repr(anchor), 60)}")
        levels = spec.get("levels")
        if (not isinstance(levels, list) or not 1 <= len(levels) <= MAX_LEVELS
                or any(isinstance(v, bool) or not isinstance(v, (int, float))
                       or not math.isfinite(v) or v < 0 for v in levels)
                or sorted(levels) != list(levels) or len(set(levels)) != len(levels)):
            raise _bad(source, f"{where}.levels", f"must be 1-{MAX_LEVELS} increasing numbers "
                                                  f">= 0 (multiples of the anchor), got "
                                                  f"{one_line(repr(levels), 80)}")
        values = {}
        for level in levels:
            level_name = f"{name}_{level:g}x"
            value = round(float(level) * measured[anchor], 5)
            terrains[_check_name(level_name, source, f"{where}.levels")] = {**terrain,
                                                                            key: value}
            values[level_name] = {"level": level, "value": value}
        info[name] = {"key": key, "anchor": anchor, "anchor_value": measured[anchor],
                      "anchor_meaning": ANCHOR_MEANING[anchor], "levels": values}
    return terrains, info


def parse_suite(data: Mapping[str, Any], source: str, folder: Path | None = None) -> Suite:
    """A suite from plain data; ConfigError (one line naming `source` and the key).
    `folder`: where a controller's config_file is looked for (the suite file's)."""
    unknown = sorted(str(k) for k in data if k not in _KEYS)
    if unknown:
        raise _bad(source, unknown[0], f"not a suite key (allowed: {', '.join(sorted(_KEYS))})")
    name = data.get("name", "suite")
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad(source, "name", "must be 1-64 letters, digits or _ . + -")
    raw_controllers = data.get("controllers")
    files = dict(data.get("controller_files") or {})
    if isinstance(raw_controllers, Mapping):
        expanded = {}
        for cname, entry in raw_controllers.items():
            if isinstance(entry, Mapping) and "config_file" in entry:
                where = f"controllers.{cname}.config_file"
                sections, files[str(cname)] = _config_sections(entry["config_file"], folder,
                                                              source, where)
                entry = {**sections, **{k: v for k, v in entry.items() if k != "config_file"}}
            expanded[cname] = entry
        data = {**data, "controllers": expanded}
    axes = {"controllers": _axis(data, "controllers", source),
            "terrains": _axis(data, "terrains", source, required="ladders" not in data),
            "faults": _axis(data, "faults", source)}
    levels_raw = dict(data.get("levels") or {})
    ladder_levels = dict(data.get("ladder_levels") or {})
    if "ladders" in data:
        ladder_terrains, ladder_levels = _ladders(data["ladders"], source)
        clash = sorted(set(ladder_terrains) & set(axes["terrains"]))
        if clash:
            raise _bad(source, f"terrains.{clash[0]}", "is also a ladder level's name")
        axes["terrains"] = {**axes["terrains"], **ladder_terrains}
        for ladder, info in ladder_levels.items():
            if ladder in levels_raw:
                raise _bad(source, f"levels.{ladder}", "is also a ladder's name")
            levels_raw[ladder] = list(info["levels"])
    if not axes["terrains"]:
        raise _bad(source, "terrains", "the suite has no terrain (give terrains or ladders)")
    if not isinstance(levels_raw, Mapping):
        raise _bad(source, "levels", "must map a name to a list of terrain names")
    levels = {}
    for group, names in levels_raw.items():
        if (not isinstance(names, list) or not names
                or any(n not in axes["terrains"] for n in names)):
            raise _bad(source, f"levels.{group}", "must be a non-empty list of terrain names "
                       f"(terrains: {', '.join(axes['terrains'])}), got "
                       f"{one_line(repr(names), 80)}")
        levels[str(group)] = list(names)
    reference = data.get("reference") or next(iter(axes["controllers"]))
    if reference not in axes["controllers"]:
        raise _bad(source, "reference", f"must name a controller ({', '.join(axes['controllers'])}"
                                        f"), got {one_line(repr(reference), 60)}")
    quick = data.get("quick") or {}
    if not isinstance(quick, Mapping):
        raise _bad(source, "quick", "must be a mapping")
    for key, value in quick.items():
        if key not in _QUICK_KEYS:
            raise _bad(source, f"quick.{key}", "not a quick key (allowed: "
                                               f"{', '.join(sorted(_QUICK_KEYS))})")
        if key == "base":
            _overrides(value, source, "quick.base")
        elif key in AXES and (not isinstance(value, list) or not value
                            or any(v not in axes[key] for v in value)):
            raise _bad(source, f"quick.{key}", f"must be a non-empty list of {key} names "
                       f"({', '.join(axes[key])}), got {one_line(repr(value), 80)}")
    if "controllers" in quick and reference not in quick["controllers"]:
        raise _bad(source, "quick.controllers", f"must keep the reference controller "
                                                f"{reference!r}")
    number = partial(_number, source=source)
    for key, default, integer, low, high in (("seeds", 1, True, 1, MAX_SEEDS),
                                             ("chunk_size", 1, True, 1, 1000),
                                             ("duration_s", 1.0, False, 0.01, 3600)):
        if key in quick:
            number(quick, key, default=default, integer=integer, low=low, high=high,
                   where="quick.")
    return Suite(
        name=name,
        seeds=number(data, "seeds", default=30, integer=True, low=1, high=MAX_SEEDS),
        first_seed=number(data, "first_seed", default=0, integer=True, low=0,
                          high=2**31 - MAX_SEEDS),
        chunk_size=number(data, "chunk_size", default=30, integer=True, low=1, high=1000),
        duration_s=number(data, "duration_s", default=None, integer=False, low=0.01,
                          high=3600),
        pass_rate=number(data, "pass_rate", default=0.8, integer=False, low=0, high=1),
        base=_overrides(data.get("base"), source, "base"), levels=levels, quick=dict(quick),
        reference=reference, ladder_levels=ladder_levels, controller_files=files,
        source=source, **axes)


def load_suite(path: str | Path | None = None) -> Suite:
    """The suite file at `path` (None: configs/benchmark/default.yaml); ConfigError."""
    path = Path(path) if path is not None else default_suite_path()
    data = read_yaml_mapping(path, empty="the file is empty; expected a benchmark suite "
                                         "(see configs/benchmark/default.yaml)")
    return parse_suite(data, str(path), folder=path.parent)


def quick_suite(suite: Suite) -> Suite:
    """The suite cut to its `quick` section (a tiny run for CI)."""
    q = suite.quick
    keep = {key: {n: getattr(suite, key)[n] for n in q[key]} for key in AXES if key in q}
    terrains = keep.get("terrains", suite.terrains)
    levels = {g: [n for n in names if n in terrains] for g, names in suite.levels.items()}
    return replace(suite, **{k: q[k] for k in ("seeds", "chunk_size", "duration_s") if k in q},
                   **keep, base={**suite.base, **(q.get("base") or {})},
                   levels={g: n for g, n in levels.items() if n},
                   name=f"{suite.name}-quick", quick={})


def only_terrains(suite: Suite, names: list[str]) -> Suite:
    """The suite cut to these terrains (`--terrain`), its levels and ladders to what is left
    of them; ConfigError of one line for a name the suite does not have. A cut suite has no
    `quick` section (it may name what was cut; the manifest records the suite as run)."""
    _check_names(suite, "terrains", "--terrain", names)
    keep = {n: suite.terrains[n] for n in suite.terrains if n in names}
    levels = {g: [n for n in v if n in keep] for g, v in suite.levels.items()}
    ladders = {g: {**info, "levels": {n: v for n, v in info["levels"].items() if n in keep}}
               for g, info in suite.ladder_levels.items()}
    return replace(suite, terrains=keep, levels={g: v for g, v in levels.items() if v},
                   ladder_levels={g: i for g, i in ladders.items() if i["levels"]}, quick={})


def only_controllers(suite: Suite, names: list[str]) -> Suite:
    """The suite cut to these controllers (`--controller`). A cut without the reference
    compares with its first controller (cells.csv's `reference` column says which); runs of
    one suite cut differently pair up afterwards by seed (the same seed of the same cell is
    the same episode: `hexgait.study.experiments.targets`)."""
    _check_names(suite, "controllers", "--controller", names)
    keep = {n: e for n, e in suite.controllers.items() if n in names}
    reference = suite.reference if suite.reference in keep else next(iter(keep))
    return replace(suite, controllers=keep, reference=reference, quick={},
                   controller_files={n: f for n, f in suite.controller_files.items()
                                     if n in keep})


def only_faults(suite: Suite, names: list[str]) -> Suite:
    """The suite cut to these fault conditions (`--fault`)."""
    _check_names(suite, "faults", "--fault", names)
    return replace(suite, faults={n: e for n, e in suite.faults.items() if n in names},
                   quick={})


def _check_names(suite: Suite, axis: str, option: str, names: list[str]) -> None:
    for name in names:
        if name not in getattr(suite, axis):
            known = ", ".join(getattr(suite, axis))
            raise ConfigError([one_line(f"{option}: {name!r} is not a {axis[:-1]} of "
                                        f"{suite.source} ({axis}: {known})", 400)])


def total_episodes(suite: Suite) -> int:
    return len(suite.controllers) * len(suite.terrains) * len(suite.faults) * suite.seeds


@dataclass(frozen=True)
class Plan:
    base: ExperimentConfig  # the embedded default with the suite's base
    points: list[dict[str, Any]]
    labels: list[dict[str, str]]  # controller, terrain, fault of each point
    kinds: list[str]  # controller.kind of each point


def plan_suite(suite: Suite) -> Plan:
    """Every point's overrides, each axis entry validated on its own first (so that an error
    names it); ConfigError of one line."""
    try:
        base = with_overrides(default_config(), suite.base, f"{suite.source}: base")
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None
    for axis in AXES:
        for name, entry in getattr(suite, axis).items():
            try:
                with_overrides(base, entry, f"{suite.source}: {axis}.{name}")
            except ConfigError as exc:
                raise ConfigError([first_problem(exc)]) from None
    points, labels, kinds = [], [], []
    for c, controller in suite.controllers.items():
        for t, terrain in suite.terrains.items():
            for f, fault in suite.faults.items():
                point = {**controller, **terrain, **fault}
                where = f"{suite.source}: {c} x {t} x {f}"
                try:
                    config = with_overrides(base, point, where)
                except ConfigError as exc:
                    raise ConfigError([first_problem(exc)]) from None
                if suite.duration_s is not None:
                    point["simulation.recall_steps"] = steps_lasting(
                        suite.duration_s, config.simulation.phase_s)
                points.append(point)
                labels.append({"controller": c, "terrain": t, "fault": f})
                kinds.append(config.controller.kind)
    return Plan(base, points, labels, kinds)
