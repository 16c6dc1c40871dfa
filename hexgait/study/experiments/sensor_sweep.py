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

import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.baselines import build_controller
from hexgait.gait.sensors import DistanceFaults, SensorFaults, TouchFaults
from hexgait.runs import Run, read_regular
from hexgait.sim.runner import BatchRun, run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.study.engine.plan import Chunk
from hexgait.study.engine.records import Progress, claim, one_line
from hexgait.study.engine.runner import (
    ChunkOutput,
    EngineResult,
    Executor,
    Experiment,
    run_experiment,
)
from hexgait.study.engine.table import DataError, csv_rows, same, typed, write_csv
from hexgait.study.measures.deviation import sample_aligned
from hexgait.study.measures.statistics import CONFIDENCE, distinct_outcomes, mean_ci, spearman

COMMAND = "sweep-sensor-errors"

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
CONDITION_FIELDS = ("fault_model", "mode", "k", "interval", "n", "mean_deviation_m",
                    "mean_deviation_sd_m", "mean_deviation_ci_low_m", "mean_deviation_ci_high_m",
                    "distinct_outcomes", "collided", "fell",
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


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    out = io.BytesIO()
    np.savez(out, **{k: arrays[k] for k in _EPISODE_ARRAYS})
    return out.getvalue()


def sweep_chunks(config: ExperimentConfig) -> list[Chunk]:
    """The sweep's plan: its conditions (`episode_conditions`, the points) in batches of
    `batch_episodes // seeds` conditions, each batch every seed of its conditions."""
    s = config.experiments.sweep
    count = len(episode_conditions(config))
    per_batch = max(1, s.batch_episodes // s.seeds)
    dump = config.model_dump(mode="json")
    return [Chunk(i, start, dump, tuple(range(s.seeds)),
                  points=tuple(range(start, min(start + per_batch, count))))
            for i, start in enumerate(range(0, count, per_batch))]


def run_sweep_chunk(chunk: Chunk, nthread: int | None = None) -> ChunkOutput:
    """Run the chunk's conditions as one lockstep batch: each condition's episode file, and
    the physics steps. An episode's numbers do not depend on its batch (tests/test_batch.py)."""
    from hexgait.config import config_from_mapping

    config = config_from_mapping(chunk.config, f"sweep chunk {chunk.id}")
    seeds = config.experiments.sweep.seeds
    every = episode_conditions(config)
    conditions = [every[i] for i in chunk.covers]
    specs = [spec for c in conditions for spec in episode_specs(config, c)]
    batch = run_episodes(config, specs, build_controller(config),
                         nthread=nthread or config.experiments.threads or None)
    files = {episode_rel(c): _npz_bytes(condition_arrays(
        batch, list(range(j * seeds, (j + 1) * seeds)))) for j, c in enumerate(conditions)}
    return ChunkOutput(files=files,
                       record={"physics_steps": int(batch.world.physics_steps * len(specs))})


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
                    "n": stats.n, "mean_deviation_m": _r(stats.mean),
                    "mean_deviation_sd_m": _r(stats.sd),
                    "mean_deviation_ci_low_m": _r(stats.ci_low),
                    "mean_deviation_ci_high_m": _r(stats.ci_high),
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



def _write_tables(run_dir: Path, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """episodes.csv and sweep.csv; returns the condition rows written."""
    table = condition_rows(rows)
    write_csv(run_dir / SWEEP_DATA, EPISODE_FIELDS, rows)
    write_csv(run_dir / "sweep.csv", CONDITION_FIELDS, table)
    return table


# ---------------------------------------------------------------------------------------------
# Running it


def sweep_experiment(config: ExperimentConfig, *, threads: int | None = None) -> Experiment:
    """The sweep as an engine experiment: batches of conditions, each condition's episodes a
    file (episodes/<condition>.npz); episodes.csv, sweep.csv, figures and claims derived."""
    s = config.experiments.sweep
    conditions = episode_conditions(config)

    def finish(run: Run, result: EngineResult) -> list[str]:
        """episodes.csv, sweep.csv, the figures and the claims, from the condition files (the
        sweep has no engine table). It holds a row per episode (the rows of episodes.csv, which
        the claims rank over all episodes) and every condition's paths, which the overlays
        draw: both grow with conditions x seeds, not with the steps of an episode."""
        from hexgait.study.views.fault_sweep_plots import sweep_plots

        loaded: dict[str, dict[str, Any]] = {}  # every condition file, read once
        rows = episode_rows(config, run.path, loaded)
        table = _write_tables(run.path, rows)
        claims = sweep_claims(config, rows)
        sweep_plots(config.experiments.sweep, config.world.obstacles, run.path, rows, table,
                    claims, {c.key: loaded[c.key] for c in conditions},
                    sweep_conditions(config), REFERENCE)
        run.update(claims=claims, confidence=CONFIDENCE, conditions_total=len(conditions),
                   conditions_done=len(conditions),
                   physics_steps=sum(int(r.get("physics_steps", 0))
                                     for r in result.records.values()),
                   distinct_outcomes_min=min(
                       (r["distinct_outcomes"] for r in table if r["k"] > 0), default=None))
        # each episode once (the reference and random at n = 1 stand in several rows)
        outcomes = {k: sum(int(loaded[c.key][k].sum()) for c in conditions)
                    for k in ("collided", "fell", "unstable")}
        lines = [f"claim: {c['name']}: rho = {c['value']:+.3f} (p = {c['p']:.2g}; over "
                 f"condition means {c['rho_condition_means']:+.3f}), threshold "
                 f"{c['threshold']:+.2f} {'PASS' if c['pass'] else 'FAIL'}" for c in claims]
        lines.append(f"sweep: {len(conditions)} conditions x {s.seeds} seeds = "
                     f"{len(conditions) * s.seeds} episodes in {result.wall_s:.0f} s; "
                     f"{outcomes['collided']} collided, {outcomes['fell']} fell, "
                     f"{outcomes['unstable']} unstable")
        return lines

    runner = partial(run_sweep_chunk, nthread=threads) if threads else run_sweep_chunk
    return Experiment(COMMAND, config, sweep_chunks(config), runner, finish,
                      mismatch="the config differs from the one that run started with; "
                               "resume with the same config")


def run_sweep(config: ExperimentConfig, out_dir: str | Path = "results", *,
              resume: Path | None = None, threads: int | None = None,
              progress: Progress | None = None, echo: Callable[[str], None] = print,
              executor: Executor | None = None) -> Path:
    """Run (or finish) the sweep; returns the run folder. `executor`: where the batches run
    (`executors.bind(...)`; default this process, in order). Each finished batch's condition
    files are written at once, so an interrupted sweep resumes from them."""
    return run_experiment(sweep_experiment(config, threads=threads), out_dir, resume=resume,
                          executor=executor, progress=progress, echo=echo)


def total_episodes(config: ExperimentConfig) -> int:
    """Episodes the sweep runs (for progress bars)."""
    return len(episode_conditions(config)) * config.experiments.sweep.seeds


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
