"""`hexgait noise-table` (docs/noise_table.md): each stored cue with 0..K elements flipped,
recalled, for both learning rules (the config's memory with `memory.learning` orthogonal and
correlation): the fraction whose recalled next angles, and whose whole recall, equal the
stored pattern. Every k-subset is tried when there are at most `samples`, otherwise
`samples` random ones per pattern (seeded; `hexgait.gait.analysis.noise_table`).

The run folder holds noise.csv (rule, flips, cues tried, cues recalled exactly), noise_table.md
(the table docs/noise_table.md quotes) and a manifest whose claims are docs/robustness.md's
target 4 for each rule: 1 flip >= 0.95, 2 flips >= 0.80 of the next angles exact."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hexgait.config import ExperimentConfig
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.runs import RunFolderError, atomic_write, open_run
from hexgait.study.engine.records import claim
from hexgait.study.engine.table import DataError, csv_rows, typed, write_csv

COMMAND = "noise-table"
DATA_FILE, REPORT = "noise.csv", "noise_table.md"
RULES = ("orthogonal", "correlation")
FIELDS = ("rule", "flips", "cues", "next_exact", "pattern_exact")
#: docs/robustness.md's target 4, by flip count
THRESHOLDS = {1: 0.95, 2: 0.80}
MAX_FLIPS, SAMPLES, SEED = 6, 300, 0
LIMITS = {"max_flips": (0, 30), "samples": (1, 100_000), "seed": (0, 2**32 - 1)}


def rule_memory(config: ExperimentConfig, rule: str) -> GaitMemory:
    """The config's memory learnt with `rule`."""
    return GaitMemory.from_config(config.model_copy(update={"memory": config.memory.model_copy(
        update={"learning": rule})}))


def noise_rows(config: ExperimentConfig, max_flips: int, samples: int, seed: int
               ) -> list[dict[str, Any]]:
    """noise.csv: for each rule and k = 0..max_flips, the cues tried and the counts recalled
    exactly (next angles; whole pattern)."""
    rows = []
    for rule in RULES:
        for r in analysis.noise_table(rule_memory(config, rule), max_flips, samples=samples,
                                      seed=seed):
            rows.append({"rule": rule, "flips": r.flips, "cues": r.cues,
                         "next_exact": round(r.next_exact * r.cues),
                         "pattern_exact": round(r.pattern_exact * r.cues)})
    return rows


def _by_rule(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    return {rule: [r for r in rows if r["rule"] == rule] for rule in RULES}


def table(rows: Sequence[dict[str, Any]], *, cue_size: int, max_recall_steps: int,
          config_name: str | None, max_flips: int, samples: int, seed: int) -> str:
    """docs/noise_table.md: the rows as its markdown table, with what made them (`cue_size`
    elements a cue, recalled at most `max_recall_steps` times)."""
    command = " ".join(["hexgait noise-table", *([config_name] if config_name else []),
                        f"--max-flips {max_flips} --samples {samples} --seed {seed}"])
    lines = [
        "# Noise table",
        "",
        f"Made by `{command}` (the run folder's noise_table.md; noise.csv holds the counts, "
        "`hexgait check` verifies them).",
        "",
        f"Each stored pattern's cue (its {cue_size} current elements, next angles unknown) with k "
        "elements flipped (+1 <-> -1), recalled to a fixed point (cap "
        f"{max_recall_steps} steps). Every k-subset is tried when there are at "
        f"most {samples}, otherwise {samples} random ones per pattern (seed {seed}). "
        "\"next exact\": the recalled next angles equal the stored ones; \"pattern exact\": the "
        "whole recall equals the stored pattern.",
        "",
        "| k flipped | cues | orthogonal: next exact | orthogonal: pattern exact | "
        "correlation: next exact | correlation: pattern exact |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    by = _by_rule(rows)
    for o, c in zip(by["orthogonal"], by["correlation"], strict=True):
        lines.append(f"| {o['flips']} | {o['cues']} | {o['next_exact'] / o['cues']:.3f} | "
                     f"{o['pattern_exact'] / o['cues']:.3f} | "
                     f"{c['next_exact'] / c['cues']:.3f} | {c['pattern_exact'] / c['cues']:.3f} |")
    return "\n".join(lines) + "\n"


def noise_claims(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Target 4's noise thresholds for each rule, at the flip counts the table has."""
    out = []
    for rule, mine in _by_rule(rows).items():
        for r in mine:
            if r["flips"] in THRESHOLDS:
                value, threshold = r["next_exact"] / r["cues"], THRESHOLDS[r["flips"]]
                out.append(claim(
                    f"{rule}: {r['flips']} flipped cue element{'s' if r['flips'] > 1 else ''}, "
                    "next angles exact (docs/robustness.md target 4)", value, threshold,
                    value >= threshold, rule=rule, flips=r["flips"], cues=r["cues"],
                    need="value >= threshold"))
    return out


def run_noise_table(config: ExperimentConfig, out_dir: str | Path = "results", *,
                    config_name: str | None = None, max_flips: int = MAX_FLIPS,
                    samples: int = SAMPLES, seed: int = SEED,
                    echo: Callable[[str], None] = print) -> tuple[Path, str]:
    """The noise table into a new run folder; (the folder, the markdown)."""
    from hexgait.sim.model import model_file

    started = time.perf_counter()
    extra = {"max_flips": max_flips, "samples": samples, "noise_seed": seed}
    with open_run(out_dir, COMMAND, config, model_path=model_file(), extra=extra) as run:
        rows = noise_rows(config, max_flips, samples, seed)
        write_csv(run.path / DATA_FILE, FIELDS, rows, exact=True)
        text = table(rows, cue_size=GaitMemory.from_config(config).codec.cue_size,
                     max_recall_steps=config.memory.max_recall_steps, config_name=config_name,
                     max_flips=max_flips, samples=samples, seed=seed)
        with atomic_write(run.path / REPORT) as f:
            f.write(text)
        claims = noise_claims(rows)
        run.update(claims=claims, wall_seconds=round(time.perf_counter() - started, 3))
    echo(text.rstrip("\n"))
    echo(f"run folder: {run.path}")
    return run.path, text


def _whole(manifest: dict[str, Any], key: str) -> int:
    value = manifest.get(key)
    lo, hi = LIMITS[key]
    if type(value) is not int or not lo <= value <= hi:
        raise RunFolderError(f"manifest.json: {key!r} is not a whole number {lo}..{hi}: "
                             f"{str(value)[:40]}")
    return value


def claims_from_csv(config: ExperimentConfig, run_dir: Path, manifest: dict[str, Any]
                    ) -> list[dict[str, Any]]:
    """The claims recomputed from noise.csv, after checking that it holds, for each rule,
    the rows of k = 0..max_flips (the manifest's) with counts within the cues tried."""
    max_flips = _whole(manifest, "max_flips")
    rows = []
    for line, row in enumerate(csv_rows(run_dir, DATA_FILE, FIELDS), start=2):
        r = {"rule": row["rule"], **{k: typed(DATA_FILE, line, row[k], int) for k in FIELDS[1:]}}
        if r["cues"] < 1 or not (0 <= r["next_exact"] <= r["cues"]
                                 and 0 <= r["pattern_exact"] <= r["next_exact"]):
            raise DataError(f"{DATA_FILE}: line {line}: counts outside 0..cues (or more whole "
                            "patterns exact than next angles)")
        rows.append(r)
    want = [(rule, k) for rule in RULES for k in range(max_flips + 1)]
    if [(r["rule"], r["flips"]) for r in rows] != want:
        raise DataError(f"{DATA_FILE}: expected the rows of k = 0..{max_flips} for "
                        f"{' and '.join(RULES)}, in that order")
    return noise_claims(rows)
