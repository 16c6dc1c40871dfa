"""The tuning of the baselines for the benchmark (`hexgait tune-baseline`, docs/controllers.md,
"Tuning for the benchmark"): one tuner for every baseline, the same-size grid, so each gets
the same budget of episodes, run on training terrains, terrain seeds and episode seeds that
the benchmark does not use; the best set is then frozen in configs/benchmark/tuned.yaml.

The spec (configs/benchmark/tuning.yaml) is config data: the baselines (base overrides and a
grid of dotted keys, every combination a parameter set), the terrains (override mappings),
the seeds, the episode length and the score's progress weight. Each parameter set x terrain
x terrain seed is one chunk, its episode seeds one lockstep batch (`metrics.run_chunk`, the
benchmark's metrics), so an evaluation is fast and scored exactly as the benchmark scores."""

from __future__ import annotations

import hashlib
import itertools
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, default_config, examples_dir, steps_lasting
from hexgait.reading import ConfigError, read_yaml_mapping
from hexgait.study.engine.plan import Chunk, first_problem, plan_chunks, point_config
from hexgait.study.engine.records import one_line
from hexgait.study.experiments.spec_fields import bad as _bad
from hexgait.study.experiments.spec_fields import entry as _entry
from hexgait.study.experiments.spec_fields import number as _number
from hexgait.study.experiments.spec_fields import overrides as _mapping

COMMAND = "tune-baseline"
_KEYS = {"name", "tuner", "sets", "duration_s", "progress_weight", "base", "terrains",
         "terrain_seeds", "seeds", "baselines"}
_BASELINE_KEYS = {"overrides", "grid"}
#: The only tuner: every combination of the grid, the same number of sets for every baseline.
TUNERS = ("grid",)
MAX_SETS = 1000


def default_spec_path() -> Path:
    return examples_dir() / "benchmark" / "tuning.yaml"


def tuned_path() -> Path:
    """The frozen record of the last tuning (configs/benchmark/tuned.yaml)."""
    return examples_dir() / "benchmark" / "tuned.yaml"


@dataclass(frozen=True)
class Baseline:
    name: str
    overrides: dict[str, Any]  # the controller and whatever else the baseline fixes
    grid: dict[str, list[Any]]  # dotted key -> values; every combination is a set

    def sets(self) -> list[dict[str, Any]]:
        """Every combination of the grid, the last key varying fastest."""
        return [dict(zip(self.grid, values, strict=True))
                for values in itertools.product(*self.grid.values())]


@dataclass(frozen=True)
class TuningSpec:
    """A tuning spec: plain data (the manifest records it as is)."""

    name: str
    tuner: str
    sets: int  # parameter sets per baseline, the same for all
    duration_s: float  # each episode's time limit: recall_steps = duration_s / phase_s
    progress_weight: float  # per m of progress in the score (docs/controllers.md)
    base: dict[str, Any]
    terrains: dict[str, dict[str, Any]]
    terrain_seeds: list[int]  # world.terrain.seed of every terrain but flat (it has none)
    seeds: list[int]  # episode seeds
    baselines: dict[str, Baseline]
    source: str = "spec"

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("source")
        return out


def _seeds(data: Mapping[str, Any], key: str, source: str) -> list[int]:
    value = data.get(key)
    if (not isinstance(value, list) or not value or len(set(value)) != len(value)
            or any(isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**31
                   for s in value)):
        raise _bad(source, key, "must be a non-empty list of different integers 0..2**31-1, "
                                f"got {one_line(repr(value), 60)}")
    return list(value)


def parse_spec(data: Mapping[str, Any], source: str) -> TuningSpec:
    """A spec from plain data; ConfigError of one line naming `source` and the dotted key.
    Every baseline's grid must have exactly `sets` combinations (the equal budget)."""
    unknown = sorted(str(k) for k in data if k not in _KEYS)
    if unknown:
        raise _bad(source, unknown[0], f"not a tuning spec key (allowed: "
                                       f"{', '.join(sorted(_KEYS))})")
    tuner = data.get("tuner", "grid")
    if tuner not in TUNERS:
        raise _bad(source, "tuner", f"must be one of {', '.join(TUNERS)}, got {tuner!r}")
    sets = _number(data, "sets", source, None, low=1, high=MAX_SETS, integer=True,
                   required=True)
    terrains = _mapping(data.get("terrains"), source, "terrains")
    if not terrains:
        raise _bad(source, "terrains", "must be a non-empty mapping of names to overrides")
    terrains = {str(n): _mapping(v, source, f"terrains.{n}") for n, v in terrains.items()}
    raw = data.get("baselines")
    if not isinstance(raw, Mapping) or not raw:
        raise _bad(source, "baselines", "must be a non-empty mapping of names to "
                                        "{overrides, grid}")
    baselines = {}
    for name, entry in raw.items():
        where = f"baselines.{name}"
        entry = _entry(entry, source, where, _BASELINE_KEYS, "baseline")
        grid = _mapping(entry.get("grid"), source, f"{where}.grid")
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise _bad(source, f"{where}.grid.{key}", "must be a non-empty list of values")
        baseline = Baseline(str(name), _mapping(entry.get("overrides"), source,
                                                f"{where}.overrides"),
                            {k: list(v) for k, v in grid.items()})
        count = len(baseline.sets()) if grid else 0
        if count != sets:
            raise _bad(source, f"{where}.grid", f"has {count} combinations; every baseline "
                                                f"needs sets = {sets} (the same budget)")
        baselines[str(name)] = baseline
    return TuningSpec(
        name=str(data.get("name", "tuning")), tuner=tuner, sets=sets,
        duration_s=_number(data, "duration_s", source, None, low=0.01, high=3600,
                           required=True),
        progress_weight=_number(data, "progress_weight", source, 0.1, low=0, high=100),
        base=_mapping(data.get("base"), source, "base"), terrains=terrains,
        terrain_seeds=_seeds(data, "terrain_seeds", source),
        seeds=_seeds(data, "seeds", source), baselines=baselines, source=source)


def load_spec(path: str | Path | None = None) -> TuningSpec:
    """The spec at `path` (None: configs/benchmark/tuning.yaml); ConfigError."""
    path = Path(path) if path is not None else default_spec_path()
    data = read_yaml_mapping(path, empty="the file is empty; expected a tuning spec (see "
                                         "configs/benchmark/tuning.yaml)")
    return parse_spec(data, str(path))


def spec_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ---------------------------------------------------------------------------------------------
# The plan: a chunk per baseline x set x terrain x terrain seed


@dataclass(frozen=True)
class Evaluation:
    """One chunk of the tuning: which baseline, set and terrain it scores."""

    baseline: str
    set_index: int
    terrain: str
    terrain_seed: int | None  # None: flat, no features to draw


def _terrain_points(spec: TuningSpec, base: ExperimentConfig
                    ) -> list[tuple[str, int | None, dict[str, Any]]]:
    out = []
    for name, entry in spec.terrains.items():
        kind = point_config(base, entry, f"{spec.source}: terrains.{name}").world.terrain.kind
        # a flat floor draws nothing from its seed: one run, not the same episodes twice
        seeds: list[int | None] = [None] if kind == "flat" else list(spec.terrain_seeds)
        for ts in seeds:
            out.append((name, ts, entry if ts is None else {**entry, "world.terrain.seed": ts}))
    return out


def plan_tuning(spec: TuningSpec, base: ExperimentConfig | None = None
                ) -> tuple[ExperimentConfig, list[Chunk], list[Evaluation]]:
    """The base (the default with the spec's base), every chunk and what it evaluates,
    validated before anything runs; ConfigError of one line naming the entry."""
    try:
        root = point_config(base or default_config(), spec.base, f"{spec.source}: base")
        terrains = _terrain_points(spec, root)
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None
    from hexgait.study.experiments.metrics import check_world

    points, labels, evaluations = [], [], []
    for b in spec.baselines.values():
        for i, params in enumerate(b.sets()):
            for t, ts, terrain in terrains:
                label = f"baselines.{b.name} set {i} x terrains.{t}"
                point = {**b.overrides, **params, **terrain}
                config = point_config(root, point, f"{spec.source}: {label}")
                # every controller gets the same time, whatever its control period
                point["simulation.recall_steps"] = steps_lasting(
                    spec.duration_s, config.simulation.phase_s)
                points.append(point)
                labels.append(label)
                evaluations.append(Evaluation(b.name, i, t, ts))
    chunks = plan_chunks(root, points, spec.seeds, len(spec.seeds), source=spec.source,
                         labels=labels, check=check_world)
    return root, chunks, evaluations


def budget(spec: TuningSpec, evaluations: Sequence[Evaluation]) -> dict[str, int]:
    """Episodes each baseline costs (sets x terrain runs x episode seeds)."""
    out = dict.fromkeys(spec.baselines, 0)
    for e in evaluations:
        out[e.baseline] += len(spec.seeds)
    return out


# ---------------------------------------------------------------------------------------------
# The score


def episode_score(row: Mapping[str, Any], weight: float) -> float:
    """Success (1 or 0) plus `weight` per m of progress along the start heading, a fallen,
    collided or unstable episode's progress counting 0 (and never below 0): success decides,
    progress breaks ties between sets that fail alike."""
    failed = row["fell"] or row["collided"] or row["unstable"]
    progress = 0.0 if failed or row["progress_m"] is None else max(0.0, row["progress_m"])
    return row["success"] + weight * progress


def tune(spec: TuningSpec, *, run_chunk: Callable[[Chunk], Any] | None = None,
         echo: Callable[[str], None] = lambda _: None) -> dict[str, Any]:
    """Run every chunk and score every set: {"rows": one per baseline x set (its params,
    episodes, success rate, mean progress, falls, score), "best": {baseline: row} (the first
    of equal scores in grid order), "budget", "wall_s"}."""
    from hexgait.study.experiments.metrics import run_chunk as default_run

    run = run_chunk or (lambda c: default_run(c, nthread=1))
    _, chunks, evaluations = plan_tuning(spec)
    started = time.perf_counter()
    episodes: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for k, (chunk, e) in enumerate(zip(chunks, evaluations, strict=True)):
        episodes.setdefault((e.baseline, e.set_index), []).extend(run(chunk).rows)
        if (k + 1) % 10 == 0 or k + 1 == len(chunks):
            echo(f"{k + 1}/{len(chunks)} chunks, {time.perf_counter() - started:.0f} s")
    rows = []
    for b in spec.baselines.values():
        for i, params in enumerate(b.sets()):
            eps = episodes[(b.name, i)]
            progress = [0.0 if r["progress_m"] is None else r["progress_m"] for r in eps]
            rows.append({"baseline": b.name, "set": i, "params": params,
                         "episodes": len(eps),
                         "success_rate": round(float(np.mean([r["success"] for r in eps])), 4),
                         "progress_m": round(float(np.mean(progress)), 4),
                         "fell": sum(r["fell"] for r in eps),
                         "collided": sum(r["collided"] for r in eps),
                         "score": round(float(np.mean([episode_score(r, spec.progress_weight)
                                                       for r in eps])), 4)})
    best = {}
    for b in spec.baselines:
        mine = [r for r in rows if r["baseline"] == b]
        best[b] = max(mine, key=lambda r: r["score"])  # the first of equals: grid order
    return {"rows": rows, "best": best, "budget": budget(spec, evaluations),
            "wall_s": round(time.perf_counter() - started, 1)}


def _value(v: Any) -> str:
    return f"{v:g}" if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def csv_rows(data: Mapping[str, Any]) -> list[dict[str, Any]]:
    """A row per baseline x set: a column per tuned config key (empty where the baseline
    tunes no such key: one value a cell), the measures and whether it is its baseline's
    best."""
    keys = list(dict.fromkeys(k for r in data["rows"] for k in r["params"]))
    return [{"baseline": r["baseline"], "set": r["set"],
             **{k: _value(r["params"][k]) if k in r["params"] else None for k in keys},
             **{k: r[k] for k in ("episodes", "success_rate", "progress_m", "fell", "collided",
                                  "score")},
             "best": int(data["best"][r["baseline"]] is r)} for r in data["rows"]]


def markdown(spec: TuningSpec, data: Mapping[str, Any]) -> str:
    """The tables, one per baseline, and the best sets (docs/controllers.md quotes it)."""
    terrains = ", ".join(spec.terrains)
    out = [f"Tuning `{spec.name}` ({spec.tuner}: {spec.sets} sets per baseline): terrains "
           f"{terrains}, terrain seeds {spec.terrain_seeds} (flat: none), episode seeds "
           f"{spec.seeds}, {spec.duration_s:g} s episodes; score = success + "
           f"{spec.progress_weight:g} x progress (m, 0 when failed); {data['wall_s']} s.", ""]
    for b in spec.baselines.values():
        keys = list(b.grid)
        out += [f"`{b.name}` ({', '.join(f'{k}: {_value(v)}' for k, v in b.overrides.items())}"
                f"; {data['budget'][b.name]} episodes):", "",
                "| " + " | ".join(keys) + " | success % | progress (m) | fell | score |",
                "|" + "---:|" * (len(keys) + 4)]
        for r in (r for r in data["rows"] if r["baseline"] == b.name):
            score = f"{r['score']:.3f}"
            if data["best"][b.name] is r:  # the best in bold
                score = f"**{score}**"
            out.append("| " + " | ".join(_value(r["params"][k]) for k in keys)
                       + f" | {100 * r['success_rate']:.0f} | {r['progress_m']:.3f} | "
                       f"{r['fell']} | {score} |")
        out.append("")
    out.append("best: " + "; ".join(
        f"{b}: " + ", ".join(f"{k} = {_value(v)}" for k, v in r["params"].items())
        + f" (score {r['score']:.3f})" for b, r in data["best"].items()))
    return "\n".join(out) + "\n"


def record(spec: TuningSpec, data: Mapping[str, Any], sha256: str, date: str,
           command: str) -> dict[str, Any]:
    """What configs/benchmark/tuned.yaml freezes: per baseline its best overrides (the
    baseline's own and the best set, dotted keys), budget, score; the spec's digest, the date,
    the command, its wall time and the machine's load average at the end (the wall time means
    little without it on shared cores)."""
    import os

    load = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    return {"spec_sha256": sha256, "date": date, "command": command,
            "wall_s": data["wall_s"], "load_average": load, "tuner": spec.tuner,
            "sets": spec.sets, "seeds": spec.seeds, "terrain_seeds": spec.terrain_seeds,
            "baselines": {b.name: {"overrides": {**b.overrides,
                                                 **data["best"][b.name]["params"]},
                                   "budget_episodes": data["budget"][b.name],
                                   "score": data["best"][b.name]["score"]}
                          for b in spec.baselines.values()}}


def _shown(path: str | Path) -> str:
    """The spec's path as the record shows it: relative to the working directory when inside
    it (configs/benchmark/tuning.yaml from a checkout), so the command reads the same on any
    machine."""
    path = Path(path).resolve()
    try:
        return path.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def run_tuning(spec: TuningSpec, out_dir: str | Path, spec_path: str | Path | None = None,
               echo: Callable[[str], None] = print) -> Path:
    """`hexgait tune-baseline`: the tuning in a new run folder under `out_dir` (manifest with
    the spec and its digest, then the budget and the best sets; tuning.csv, tuning.md and
    tuned.yaml, the record to freeze)."""
    import datetime

    import yaml

    from hexgait.runs import atomic_write, open_run
    from hexgait.study.experiments.table_files import write_table

    root, _, evaluations = plan_tuning(spec)  # every problem before a folder is made
    sha = spec_sha256(spec_path) if spec_path is not None else ""
    with open_run(out_dir, COMMAND, root, extra={"tuning": {
            "spec": spec.as_json(), "spec_sha256": sha,
            "budget": budget(spec, evaluations)}}) as run:
        data = tune(spec, echo=echo)
        text = markdown(spec, data)
        written = write_table(run.path, "tuning", csv_rows(data), text)
        date = datetime.date.today().isoformat()
        command = f"hexgait tune-baseline --spec {_shown(spec_path or default_spec_path())}"
        frozen = record(spec, data, sha, date, command)
        with atomic_write(run.path / "tuned.yaml") as handle:
            handle.write(yaml.safe_dump(frozen, sort_keys=False))
        run.update(best={b: {k: r[k] for k in ("params", "score")}
                         for b, r in data["best"].items()},
                   budget=data["budget"], wall_s=data["wall_s"])
    for b, r in data["best"].items():
        echo(f"best {b}: {', '.join(f'{k} = {_value(v)}' for k, v in r['params'].items())} "
             f"(score {r['score']:.3f} over {data['budget'][b]} episodes)")
    echo(f"run folder: {run.path} ({', '.join([*written, 'tuned.yaml'])})")
    return run.path
