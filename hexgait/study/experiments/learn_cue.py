"""The cue of a learned gait (`hexgait learn search`, docs/learning_search.md): the base
memory walks flat ground and the terrain, every recall's mismatch counts are recorded as the
memory saw them (feet touching while their lift joint reads up, free while it reads down, or
either: `PatternCodec.mismatch_count`), and the count seen (nearly) never on flat ground and
most often on the terrain becomes the threshold the new gait is stored with."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np

from hexgait.reading import ConfigError
from hexgait.study.engine.plan import Chunk
from hexgait.study.engine.runner import ChunkOutput
from hexgait.study.experiments.learn_gait import Cue

FEET = ("lifted", "lowered", "both")


def cue_table(flat: dict[str, np.ndarray], terrain: dict[str, np.ndarray]
              ) -> list[dict[str, Any]]:
    """A row per feet kind and count k = 1..6: the share of recalls with at least k such
    feet mismatching on flat ground and on the terrain (`flat[feet]`, `terrain[feet]`: the
    recalls with 0..6 mismatching feet)."""
    rows = []
    for feet in FEET:
        f, t = np.asarray(flat[feet], float), np.asarray(terrain[feet], float)
        for k in range(1, 7):
            rows.append({"feet": feet, "at_least": k,
                         "flat_rate": round(float(f[k:].sum() / max(f.sum(), 1)), 6),
                         "terrain_rate": round(float(t[k:].sum() / max(t.sum(), 1)), 6),
                         "flat_recalls": int(f.sum()), "terrain_recalls": int(t.sum())})
    return rows


def choose_cue(rows: Sequence[dict[str, Any]], max_flat_rate: float, min_terrain_rate: float
               ) -> Cue:
    """The count whose rate on the terrain most exceeds its rate on flat ground, among
    those at most `max_flat_rate` on flat ground and at least `min_terrain_rate` on the
    terrain (ties: the lower flat rate, then the order of `cue_table`); ConfigError when
    none is."""
    fit = [r for r in rows if r["flat_rate"] <= max_flat_rate
           and r["terrain_rate"] >= min_terrain_rate]
    if not fit:
        best = max(rows, key=lambda r: r["terrain_rate"] - r["flat_rate"])
        raise ConfigError([
            f"the sensed mismatch counts do not tell the terrain from flat ground: no count "
            f"is at most {max_flat_rate:g} of flat recalls and at least {min_terrain_rate:g} "
            f"of the terrain's (best: at least {best['at_least']} {best['feet']} feet, flat "
            f"{best['flat_rate']:.3f}, terrain {best['terrain_rate']:.3f})"])
    best = max(fit, key=lambda r: (r["terrain_rate"] - r["flat_rate"], -r["flat_rate"]))
    return Cue(best["feet"], int(best["at_least"]))


def mismatch_chunk(chunk: Chunk, nthread: int | None = None) -> ChunkOutput:
    """The base memory walking a chunk's episodes: per seed and feet kind, the recalls with
    0..6 feet mismatching (touch against the lift joint's sign, `PatternCodec.mismatch_count`)
    as the memory saw them."""
    from hexgait.config import config_from_mapping
    from hexgait.gait.memory import GaitMemory
    from hexgait.gait.patterns import PatternCodec
    from hexgait.gait.sensors import SensorFaults
    from hexgait.names import LEGS, joint_index
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.experiments.sensed_cues import LoggingMemory

    config = config_from_mapping(chunk.config, f"chunk {chunk.id}")
    faults = SensorFaults.from_config(config.sensors)
    specs = [EpisodeSpec(seed=(config.seed, s), faults=faults,
                         randomize=config.randomization.in_experiments) for s in chunk.seeds]
    log = LoggingMemory(GaitMemory.from_config(config))
    run = run_episodes(config, specs, log, nthread=nthread or config.experiments.threads or None)
    lifts = [joint_index(leg, "lift") for leg in LEGS]
    rows = []
    for j, seed in enumerate(chunk.seeds):
        hist = {feet: np.zeros(7, dtype=int) for feet in FEET}
        for step, sensed in zip(run.steps, log.steps, strict=True):
            if not step.active[j]:
                continue
            lift = log.codec.joint_signs(sensed.angles[j])[lifts]
            for feet in FEET:
                hist[feet][int(PatternCodec.mismatch_count(lift, sensed.touch[j], feet))] += 1
        for feet in FEET:
            rows.append({"seed": seed, "feet": feet, **{f"n{k}": int(hist[feet][k])
                                                        for k in range(7)}})
    return ChunkOutput(rows)


def calibrate(problem: Any, runner: Any) -> tuple[Cue, list[dict[str, Any]]]:
    """The base memory on flat ground and on the terrain, the training seeds of a search
    (`learn_search`: its problem and runner): the cue and its table."""
    flat_terrain = {"world.terrain.kind": "flat"}
    points = [problem.point({}, flat_terrain), problem.point({}, problem.training_terrain)]
    fn = mismatch_chunk
    if runner.threads:
        fn = partial(fn, nthread=runner.threads)
    flat, terrain = runner.rows(points, problem.settings.train_seeds, fn)

    def totals(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
        return {feet: np.sum([[r[f"n{k}"] for k in range(7)] for r in rows
                              if r["feet"] == feet], axis=0) for feet in FEET}

    table = cue_table(totals(flat), totals(terrain))
    cue = choose_cue(table, problem.settings.max_flat_rate, problem.settings.min_terrain_rate)
    for row in table:
        row["chosen"] = int(row["feet"] == cue.feet and row["at_least"] == cue.at_least)
    return cue, table
