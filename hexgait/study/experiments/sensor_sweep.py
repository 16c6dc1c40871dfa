"""Paper E3 and E4 (section 4.3, Figs. 7 and 8): touch-sensor faults by count (E3: k sensors
at every `count_interval`-th recall) and by interval (E4: `interval_count` sensors every n-th
recall), under each fault model side by side (`periodic`, `random`, `burst`, `stuck`), each
episode against its own seed's fault-free run (same randomization, no faults).

Files: `episodes/<condition>.npz` (the paths and outcomes of a condition's seeds, written
whole as each batch finishes), `episodes.csv` (a row per episode), `sweep.csv` (a row per
condition: n, mean, sd, Student-t interval, distinct outcomes), figures per fault model, and
the claims, per fault model, in the manifest. Every episode advances in lockstep with the
others of its batch (`hexgait.sim.runner`); its numbers do not depend on the batch
(tests/test_batch.py), so a sweep can be cut into batches, interrupted and resumed without
changing a number."""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.baselines import build_controller
from hexgait.gait.sensors import DistanceFaults, SensorFaults, TouchFaults
from hexgait.runs import (
    COMPLETED,
    MANIFEST,
    Run,
    RunFolderError,
    atomic_write,
    file_record,
    open_run,
    read_manifest,
    read_regular,
    resume_run,
    run_subdir,
)
from hexgait.sim.runner import BatchRun, run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.study.engine.executors import execute
from hexgait.study.engine.records import (
    Progress,
    claim,
    manifest_config,
    number_field,
    one_line,
)
from hexgait.study.engine.table import DataError, csv_rows, same, typed
from hexgait.study.measures.deviation import sample_aligned
from hexgait.study.measures.statistics import CONFIDENCE, distinct_outcomes, mean_ci, spearman

# ---------------------------------------------------------------------------------------------
# Conditions


@dataclass(frozen=True)
class Condition:
    model: str  # the touch-fault model; "none" for the fault-free reference
    count: int  # sensors a fault hits
    interval: int  # the model's n

    @property
    def key(self) -> str:
        return f"{self.model}_k{self.count}_i{self.interval}"

    def runs_as(self) -> Condition:
        """The condition whose episodes are this one's: the fault-free reference for k = 0;
        `periodic` for `random` at n = 1 (both hit every recall)."""
        if self.count == 0:
            return REFERENCE
        if self.model == "random" and self.interval == 1:
            return Condition("periodic", self.count, 1)
        return self


REFERENCE = Condition("none", 0, 1)


def sweep_conditions(config: ExperimentConfig) -> list[tuple[str, Condition]]:
    """(mode, condition) rows, fault model by fault model: "count" for E3, "interval" for E4."""
    s = config.experiments.sweep
    rows: list[tuple[str, Condition]] = []
    for model in s.fault_models:
        rows += [("count", Condition(model, k, s.count_interval)) for k in sorted(s.counts)]
        rows += [("interval", Condition(model, s.interval_count, n)) for n in s.intervals]
    return rows


def episode_conditions(config: ExperimentConfig) -> list[Condition]:
    """The conditions that are run (each once), the fault-free reference first."""
    unique = {REFERENCE.key: REFERENCE}
    for _, c in sweep_conditions(config):
        unique.setdefault(c.runs_as().key, c.runs_as())
    return list(unique.values())


def _faults(config: ExperimentConfig, c: Condition) -> SensorFaults:
    legs = config.experiments.sweep.fixed_legs
    d = config.sensors.distance_faults
    touch = TouchFaults(reversed=c.count, interval_steps=c.interval,
                        legs=None if legs is None else tuple(legs[:c.count]),
                        model="periodic" if c.model == "none" else c.model)
    return SensorFaults(touch, DistanceFaults(d.dropout_rate, d.spurious_rate, d.spurious_m))


def episode_specs(config: ExperimentConfig, c: Condition) -> list[EpisodeSpec]:
    """The condition's episodes: one per seed, each with its seed's randomization."""
    return [EpisodeSpec(seed=(config.seed, seed), faults=_faults(config, c), label=c.key,
                        randomize=config.randomization.in_experiments)
            for seed in range(config.experiments.sweep.seeds)]


# ---------------------------------------------------------------------------------------------
# Episode files

EPISODES = "episodes"
SWEEP_DATA = "episodes.csv"  # what the claims are recomputed from
EPISODE_FIELDS = ("fault_model", "mode", "k", "interval", "seed", "mean_deviation_m",
                  "final_error_m", "final_x_m", "final_y_m", "collided", "fell", "unstable",
                  "min_clearance_m")
CONDITION_FIELDS = ("fault_model", "mode", "k", "interval", "n", "mean_deviation_m", "sd_m",
                    "ci_low_m", "ci_high_m", "distinct_outcomes", "collided", "fell",
                    "unstable")
_EPISODE_ARRAYS = ("paths", "lengths", "collided", "fell", "unstable", "min_clearance")


def _episode_file(run_dir: Path, c: Condition) -> Path:
    return run_dir / EPISODES / f"{c.key}.npz"


def episode_rel(c: Condition) -> str:
    return f"{EPISODES}/{c.key}.npz"


def sweep_data_files(config: ExperimentConfig) -> set[str]:
    """Every file the sweep's claims are recomputed from."""
    return {SWEEP_DATA, "sweep.csv"} | {episode_rel(c) for c in episode_conditions(config)}


def condition_arrays(run: BatchRun, ids: list[int]) -> dict[str, np.ndarray]:
    """The arrays of a condition's episode file, from the batch rows `ids`."""
    world = run.world
    paths = [world.path(i) for i in ids]
    n = max(len(p) for p in paths)
    padded = np.full((len(ids), n, 4), np.nan)
    for j, p in enumerate(paths):
        padded[j, : len(p)] = p
    return {"paths": padded, "lengths": np.array([len(p) for p in paths]),
            "collided": world.collided[ids], "fell": world.fell[ids],
            "unstable": world.unstable[ids], "min_clearance": world.min_clearance[ids]}


def _save_condition(run_dir: Path, c: Condition, arrays: dict[str, np.ndarray]
                    ) -> dict[str, Any]:
    """Write the condition's episodes whole (or not at all); returns the file's record."""
    run_subdir(run_dir, EPISODES)
    target = _episode_file(run_dir, c)
    with atomic_write(target, "wb") as handle:
        np.savez(handle, **{k: arrays[k] for k in _EPISODE_ARRAYS})
    return file_record(target)


@dataclass(frozen=True)
class SweepChunk:
    """A batch of the sweep's conditions as plain data (the config as JSON, the conditions):
    what an executor ships to a worker (study.executors)."""

    id: int
    config: dict[str, Any]
    conditions: tuple[Condition, ...]


@dataclass(frozen=True)
class SweepChunkResult:
    arrays: tuple[dict[str, np.ndarray], ...]  # one per condition, in the chunk's order
    physics_steps: int


def run_sweep_chunk(chunk: SweepChunk, nthread: int | None = None) -> SweepChunkResult:
    """Run the chunk's conditions as one lockstep batch; the arrays of each condition's
    episode file. An episode's numbers do not depend on its batch (tests/test_batch.py)."""
    from hexgait.config import config_from_mapping

    config = config_from_mapping(chunk.config, f"sweep chunk {chunk.id}")
    seeds = config.experiments.sweep.seeds
    specs = [spec for c in chunk.conditions for spec in episode_specs(config, c)]
    batch = run_episodes(config, specs, build_controller(config),
                         nthread=nthread or config.experiments.threads or None)
    arrays = tuple(condition_arrays(batch, list(range(j * seeds, (j + 1) * seeds)))
                   for j in range(len(chunk.conditions)))
    return SweepChunkResult(arrays, int(batch.world.physics_steps * len(specs)))


def _load_condition(run_dir: Path, c: Condition, seeds: int | None = None
                    ) -> dict[str, Any]:
    """The condition's episodes; ValueError (one line) when the file is not a whole condition
    of `seeds` episodes."""
    path = _episode_file(run_dir, c)
    try:
        with np.load(io.BytesIO(read_regular(path)), allow_pickle=False) as data:
            out = {k: data[k] for k in _EPISODE_ARRAYS}
    except Exception as exc:  # zipfile, numpy and OS errors alike: the file is unusable
        raise ValueError(f"{path}: cannot be read ({type(exc).__name__}: "
                         f"{one_line(str(exc))})") from None
    lengths, paths = out["lengths"], out["paths"]
    n = len(lengths)
    if (paths.ndim != 3 or paths.shape[0] != n or paths.shape[2] != 4
            or lengths.ndim != 1 or not np.issubdtype(lengths.dtype, np.integer)
            or (n and (lengths.min() < 0 or lengths.max() > paths.shape[1]))
            or any(out[k].shape != (n,) for k in _EPISODE_ARRAYS[2:])
            or (seeds is not None and n != seeds)):
        raise ValueError(f"{path}: not a whole condition"
                         + (f" of {seeds} episodes" if seeds is not None else ""))
    out["paths"] = [paths[j, : lengths[j]] for j in range(n)]
    return out


# ---------------------------------------------------------------------------------------------
# Rows, statistics, claims


def episode_rows(config: ExperimentConfig, run_dir: Path,
                 loaded: dict[str, dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """One row per condition (of those finished) and seed; each deviation against the same
    seed's fault-free run. `loaded`: the conditions read so far, by key; each file is read
    once and added to it (a sweep passes the same dict after every batch)."""
    seeds = config.experiments.sweep.seeds
    loaded = {} if loaded is None else loaded

    def condition(c: Condition) -> dict[str, Any] | None:
        if c.key not in loaded:
            if not _episode_file(run_dir, c).exists():
                return None
            loaded[c.key] = _load_condition(run_dir, c, seeds)
        return loaded[c.key]

    reference = condition(REFERENCE)
    if reference is None:
        raise ValueError(f"{_episode_file(run_dir, REFERENCE)}: the fault-free reference is "
                         "missing")
    rows = []
    for mode, c in sweep_conditions(config):
        data = condition(c.runs_as())
        if data is None:
            continue
        for seed, path in enumerate(data["paths"]):
            mean, final = sample_aligned(reference["paths"][seed], path)
            last = path[-1] if len(path) else np.full(4, np.nan)
            rows.append({"fault_model": c.model, "mode": mode, "k": c.count,
                         "interval": c.interval, "seed": seed,
                         "mean_deviation_m": round(mean, 6), "final_error_m": round(final, 6),
                         "final_x_m": round(float(last[1]), 6),
                         "final_y_m": round(float(last[2]), 6),
                         "collided": int(data["collided"][seed]), "fell": int(data["fell"][seed]),
                         "unstable": int(data["unstable"][seed]),
                         "min_clearance_m": round(float(data["min_clearance"][seed]), 6)})
    return rows


def condition_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """A row per (fault model, mode, k, interval): the seeds' mean deviation with its sd and
    Student-t interval, how many distinct outcomes (final positions to 1 mm) the seeds gave,
    and how many collided, fell or went unstable."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["fault_model"], r["mode"], r["k"], r["interval"]), []).append(r)
    out = []
    for (model, mode, k, interval), sel in groups.items():
        stats = mean_ci([r["mean_deviation_m"] for r in sel])
        out.append({"fault_model": model, "mode": mode, "k": k, "interval": interval,
                    "n": stats.n, "mean_deviation_m": _r(stats.mean), "sd_m": _r(stats.sd),
                    "ci_low_m": _r(stats.ci_low), "ci_high_m": _r(stats.ci_high),
                    "distinct_outcomes": distinct_outcomes(
                        [(r["final_x_m"], r["final_y_m"]) for r in sel], decimals=3),
                    "collided": sum(r["collided"] for r in sel),
                    "fell": sum(r["fell"] for r in sel),
                    "unstable": sum(r["unstable"] for r in sel)})
    return out


def _r(value: float) -> float:
    return round(value, 6) if math.isfinite(value) else value


CLAIM_TEXT = {
    "count": ("k", 1, "E3 [{model}]: deviation grows with the number of faulty touch sensors"),
    "interval": ("interval", -1, "E4 [{model}]: deviation shrinks as the fault interval grows"),
}


def sweep_claims(config: ExperimentConfig, rows: Sequence[dict[str, Any]]
                 ) -> list[dict[str, Any]]:
    """E3 and E4 for each fault model: Spearman's rho (and its p-value) of k, or of the
    interval, against the mean deviation over the episodes; the verdict is rho against the
    config's threshold (`min_rank_correlation`). The rho over the condition means is
    recorded beside it."""
    s = config.experiments.sweep
    threshold = s.min_rank_correlation
    means = condition_rows(rows)
    out = []
    for model in s.fault_models:
        for mode, (var, sign, text) in CLAIM_TEXT.items():
            sel = [r for r in rows if r["fault_model"] == model and r["mode"] == mode]
            over = spearman([r[var] for r in sel], [r["mean_deviation_m"] for r in sel])
            cond = [r for r in means if r["fault_model"] == model and r["mode"] == mode]
            trend = spearman([r[var] for r in cond], [r["mean_deviation_m"] for r in cond])
            passed = bool(math.isfinite(over.rho) and sign * over.rho >= threshold)
            out.append(claim(
                text.format(model=model), _r4(over.rho), sign * threshold, passed,
                fault_model=model, p=_sig(over.p), n=over.n,
                rho_condition_means=_r4(trend.rho), p_condition_means=_sig(trend.p),
                conditions=trend.n,
                measure=f"Spearman rho of {var} against mean_deviation_m over {over.n} episodes",
                need="rho >= threshold" if sign > 0 else "rho <= threshold"))
    return out


def _r4(value: float) -> float:
    return round(value, 4) if math.isfinite(value) else value


def _sig(value: float) -> float:
    return float(f"{value:.4g}") if math.isfinite(value) else value


def _write_csv(path: Path, fields: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    with atomic_write(path, newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields))
        w.writeheader()
        w.writerows(rows)


def _write_tables(run_dir: Path, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """episodes.csv and sweep.csv; returns the condition rows written."""
    table = condition_rows(rows)
    _write_csv(run_dir / SWEEP_DATA, EPISODE_FIELDS, rows)
    _write_csv(run_dir / "sweep.csv", CONDITION_FIELDS, table)
    return table


# ---------------------------------------------------------------------------------------------
# Running it


def sweep_resume_config(run_dir: str | Path) -> ExperimentConfig:
    """The config of the sweep run in `run_dir` (for `--resume` without a config)."""
    return manifest_config(read_manifest(run_dir), str(Path(run_dir) / MANIFEST))


def _verify_episodes(run: Run, conditions: list[Condition], seeds: int) -> list[str]:
    """On resume: keep an episode file only when its SHA-256 is the one the manifest recorded
    when the condition finished and it loads as a whole condition; remove the others (they
    are run again). Returns one line per removed file."""
    recorded = run.manifest.get("episodes")
    recorded = recorded if isinstance(recorded, dict) else {}
    notes = []
    for c in conditions:
        path = _episode_file(run.path, c)
        if not path.exists():
            continue
        reason = None
        if recorded.get(c.key) is None:
            reason = "no SHA-256 recorded for it in the manifest"
        else:
            try:
                if file_record(path) != recorded[c.key]:
                    reason = "its SHA-256 differs from the one recorded when it was written"
                else:
                    _load_condition(run.path, c, seeds)
            except (OSError, ValueError) as exc:
                reason = one_line(str(exc))
        if reason is not None:
            path.unlink()
            recorded.pop(c.key, None)
            notes.append(f"{episode_rel(c)}: {reason}; running the condition again")
    run.update(episodes=recorded)
    return notes


def _open(config: ExperimentConfig, out_dir: str | Path, resume: Path | None,
          echo: Callable[[str], None]):
    from hexgait.sim.model import model_file

    if resume is None:
        return open_run(out_dir, "sweep-sensor-errors", config, model_path=model_file())
    source = str(Path(resume) / MANIFEST)
    manifest = read_manifest(resume)
    if manifest.get("command") != "sweep-sensor-errors":
        raise RunFolderError(f"--resume {resume}: not a sweep-sensor-errors run "
                             f"(command {one_line(repr(manifest.get('command')), 60)})")
    if manifest.get("config") != config.model_dump(mode="json"):
        manifest_config(manifest, source)  # an invalid recorded config says so first
        raise RunFolderError(f"--resume {resume}: the config differs from the one that run "
                             "started with; resume with the same config")
    if manifest.get("status") == COMPLETED:
        echo(f"{resume}: already complete")
        return None
    for key in ("physics_steps", "wall_seconds"):
        number_field(manifest, key, source)
    return resume_run(resume)


def run_sweep(config: ExperimentConfig, out_dir: str | Path = "results", *,
              resume: Path | None = None, threads: int | None = None,
              progress: Progress | None = None, echo: Callable[[str], None] = print,
              executor: Callable[..., Iterable[tuple[SweepChunk, SweepChunkResult]]]
              | None = None) -> Path:
    """Run (or finish) the sweep; returns the run folder. `executor`: where the batches run
    (`executors.bind(...)`; default this process, in order). Each finished batch's condition
    files are written at once, so an interrupted sweep resumes from them."""
    from hexgait.study.views import plots

    context = _open(config, out_dir, resume, echo)
    if context is None:
        return Path(resume)  # type: ignore[arg-type]
    s = config.experiments.sweep
    started = time.perf_counter()
    conditions = episode_conditions(config)
    with context as run:
        run_dir = run.path
        if resume is not None:
            for note in _verify_episodes(run, conditions, s.seeds):
                echo(f"resume: {note}")
        recorded: dict[str, Any] = dict(run.manifest.get("episodes") or {})
        pending = [c for c in conditions if not _episode_file(run_dir, c).exists()]
        run.update(conditions_total=len(conditions),
                   conditions_done=len(conditions) - len(pending),
                   episodes_total=len(conditions) * s.seeds)
        per_batch = max(1, s.batch_episodes // s.seeds)
        physics_steps = run.manifest.get("physics_steps", 0)
        loaded: dict[str, dict[str, Any]] = {}  # every condition file, read once
        rows: list[dict[str, Any]] | None = None
        dump = config.model_dump(mode="json")
        chunks = [SweepChunk(i, dump, tuple(pending[start:start + per_batch]))
                  for i, start in enumerate(range(0, len(pending), per_batch))]
        fn = partial(run_sweep_chunk, nthread=threads) if threads else run_sweep_chunk
        done = len(conditions) - len(pending)
        for chunk, result in (executor or execute)(chunks, fn):
            for c, arrays in zip(chunk.conditions, result.arrays, strict=True):
                recorded[c.key] = _save_condition(run_dir, c, arrays)
            physics_steps += result.physics_steps
            done += len(chunk.conditions)
            # the tables need the fault-free reference; a cluster may finish its batch later
            if _episode_file(run_dir, REFERENCE).exists():
                rows = episode_rows(config, run_dir, loaded)
                table = _write_tables(run_dir, rows)
            run.update(conditions_done=done, physics_steps=physics_steps, episodes=recorded)
            if progress is not None:
                progress(config.simulation.recall_steps)  # a batch is recall_steps steps
        if rows is None:  # a resume with nothing left to run
            rows = episode_rows(config, run_dir, loaded)
            table = _write_tables(run_dir, rows)
        claims = sweep_claims(config, rows)
        plots.sweep_plots(config.experiments.sweep, config.world.obstacles, run_dir, rows,
                          table, claims,
                          {c.key: loaded[c.key] for c in conditions},
                          sweep_conditions(config), REFERENCE)
        wall = round(time.perf_counter() - started + run.manifest.get("wall_seconds", 0), 3)
        run.update(claims=claims, wall_seconds=wall, confidence=CONFIDENCE,
                   distinct_outcomes_min=min(
                       (r["distinct_outcomes"] for r in table if r["k"] > 0), default=None))
    # each episode once (the reference and random at n = 1 stand in several rows)
    outcomes = {k: sum(int(loaded[c.key][k].sum()) for c in conditions)
                for k in ("collided", "fell", "unstable")}
    for c in claims:
        echo(f"claim: {c['name']}: rho = {c['value']:+.3f} (p = {c['p']:.2g}; over condition "
             f"means {c['rho_condition_means']:+.3f}), threshold {c['threshold']:+.2f} "
             f"{'PASS' if c['pass'] else 'FAIL'}")
    echo(f"sweep: {len(conditions)} conditions x {s.seeds} seeds = {len(conditions) * s.seeds} "
         f"episodes in {wall:.0f} s; {outcomes['collided']} collided, {outcomes['fell']} fell, "
         f"{outcomes['unstable']} unstable")
    echo(f"run folder: {run_dir}")
    return run_dir


def total_recall_steps(config: ExperimentConfig) -> int:
    """Recall steps the sweep will run (for progress bars)."""
    s = config.experiments.sweep
    batches = math.ceil(len(episode_conditions(config)) / max(1, s.batch_episodes // s.seeds))
    return batches * config.simulation.recall_steps


# ---------------------------------------------------------------------------------------------
# Recomputed by `hexgait check`

_KINDS = {"fault_model": str, "mode": str, "k": int, "interval": int, "seed": int,
          "collided": int, "fell": int, "unstable": int, "n": int, "distinct_outcomes": int}


def _read(run_dir: Path, name: str, fields: Sequence[str]) -> list[dict[str, Any]]:
    return [{key: typed(name, line, row[key], _KINDS.get(key, float)) for key in fields}
            for line, row in enumerate(csv_rows(run_dir, name, tuple(fields)), start=2)]


def _same_rows(name: str, got: list[dict[str, Any]], made: list[dict[str, Any]],
               fields: Sequence[str], source: str) -> None:
    if len(got) != len(made):
        raise DataError(f"{name}: {len(got)} rows, {source} give {len(made)}")
    for line, (a, b) in enumerate(zip(got, made, strict=True), start=2):
        if any(not same(a[k], b[k]) for k in fields):
            raise DataError(f"{name}: line {line} differs from the row recomputed from {source}")


def sweep_claims_from_csv(config: ExperimentConfig, run_dir: Path) -> list[dict[str, Any]]:
    """The E3 and E4 claims recomputed from episodes.csv, after checking that episodes.csv
    holds exactly the rows recomputed from episodes/*.npz (every condition and seed) and that
    sweep.csv holds the statistics of those rows."""
    rows = _read(run_dir, SWEEP_DATA, EPISODE_FIELDS)
    try:
        expected = episode_rows(config, run_dir)
    except ValueError as exc:
        raise DataError(one_line(str(exc).replace(f"{run_dir}/", ""))) from None
    want = len(sweep_conditions(config)) * config.experiments.sweep.seeds
    if len(expected) != want:
        raise DataError(f"{EPISODES}/: {want - len(expected)} of the config's {want} episodes "
                        "are missing")
    _same_rows(SWEEP_DATA, rows, expected, EPISODE_FIELDS, f"{EPISODES}/*.npz")
    _same_rows("sweep.csv", _read(run_dir, "sweep.csv", CONDITION_FIELDS), condition_rows(rows),
               CONDITION_FIELDS, SWEEP_DATA)
    return sweep_claims(config, rows)
