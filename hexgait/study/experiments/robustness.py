"""The robustness targets of issue 12 (docs/robustness.md) measured for one memory layout:

1. keeps walking: k = 0..6 touch sensors reversed at every recall (random legs, and every fixed
   pair): no fall; net progress >= 70 % of the fault-free run for k <= 2, >= 40 % for k <= 4;
   on open ground a turning pattern recalled in < 10 % of recalls for k <= 2;
2. degrades gracefully: the deviation from the same seed's fault-free run grows with k and,
   under the random timing model with 2 sensors, falls with the interval n (Spearman rho
   >= 0.8 / <= -0.8 over the condition means), with no cliff (no step between neighbouring
   conditions above half the total rise); a memory no fault moves at all is "immune";
3. selects its gait from anywhere: from `home` and every stored pattern's pose the fault-free
   basic motion turns and never collides or falls, for every seed;
4. remembers well: the noise table's single flips recall the right next angles in >= 95 %,
   double flips >= 80 %; every stored pattern a fixed point, every cue completed.

Every episode is randomized; seed s of every condition is the episode seed (config.seed, s),
so a faulty run and its fault-free reference share the robot and the sensor noise. The
measurement gives plain rows (one an episode, one a flip count, one a stored pattern:
`measure`), and everything else is computed from those rows (`summarize`, `target_claims`),
so `hexgait check` recomputes the claims from the run's CSV files with the same code. The run
folder and the tables: `robustness_run`."""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, with_overrides
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import start_joint_angles
from hexgait.gait.sensors import TouchFaults
from hexgait.names import LEGS
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.study.engine.records import Progress, claim
from hexgait.study.engine.table import DataError
from hexgait.study.measures.deviation import index_aligned_mean
from hexgait.study.measures.statistics import spearman

PROGRESS_K2 = 0.70
PROGRESS_K4 = 0.40
TURN_FRACTION = 0.10
MIN_RHO = 0.8
MAX_STEP_SHARE = 0.5  # "no cliff": no single step above this share of the total rise
NOISE_1 = 0.95
NOISE_2 = 0.80
COUNTS = tuple(range(7))  # k reversed sensors
INTERVALS = (1, 2, 3, 5, 10, 20)  # random timing, 2 sensors; n = 1 is the periodic k = 2
TARGETS = frozenset({1, 2, 3, 4})
FULL_SAMPLES, QUICK_SAMPLES = 5000, 300  # noise-table samples per flip count (target 4)
QUICK_PAIRS = 3  # --quick: the first 3 of the 15 fixed pairs
HOME = "home"

EPISODE_FIELDS = ("world", "condition", "sensors", "interval", "legs", "timing", "start_pose",
                  "seed", "progress_m", "fell", "collided", "turned", "turn_fraction",
                  "deviation_m")
NOISE_FIELDS = ("flips", "cues", "next_exact", "pattern_exact")
PATTERN_FIELDS = ("pattern", "gait", "fixed_point", "completed")


# ---------------------------------------------------------------------------------------------
# Conditions


@dataclass(frozen=True)
class Condition:
    """One fault setting in one world: `box` (the config's world), `open` (no obstacles) or
    `start` (the config's world from start pose `pose`)."""

    label: str
    world: str
    faults: TouchFaults
    pose: str | None = None  # world "start": the start pose; otherwise the config's


def box_conditions(quick: bool) -> list[Condition]:
    """Targets 1 and 2 in the config's world: k = 0..6 random legs, the fixed pairs (the first
    QUICK_PAIRS with `quick`), 2 sensors under random timing at n = 2..20."""
    pairs = list(itertools.combinations(LEGS, 2))[: QUICK_PAIRS if quick else None]
    return ([Condition(f"k={k}", "box", TouchFaults(k, 1, None, "periodic")) for k in COUNTS]
            + [Condition(f"pair {a}+{b}", "box", TouchFaults(2, 1, (a, b), "periodic"))
               for a, b in pairs]
            + [Condition(f"random n={n}", "box", TouchFaults(2, n, None, "random"))
               for n in INTERVALS[1:]])


def open_conditions() -> list[Condition]:
    """Target 1 on open ground: k = 0, 1, 2."""
    return [Condition(f"open k={k}", "open", TouchFaults(k, 1, None, "periodic"))
            for k in range(3)]


def start_conditions(poses: Sequence[str]) -> list[Condition]:
    """Target 3: the fault-free basic motion from each start pose."""
    return [Condition(f"start {p}", "start", TouchFaults(), p) for p in poses]


def start_poses(memory: GaitMemory) -> list[str]:
    return [HOME, *memory.patterns.names]


def conditions(targets: Iterable[int], quick: bool, poses: Sequence[str]) -> list[Condition]:
    """Every condition a measurement of `targets` runs, in the order of episodes.csv."""
    chosen = set(targets)
    out = box_conditions(quick) + open_conditions() if chosen & {1, 2} else []
    return out + (start_conditions(poses) if 3 in chosen else [])


def parse_targets(text: str) -> frozenset[int]:
    """'1,2,3,4' -> the set; ValueError (one line) for anything else."""
    parts = [p.strip() for p in text.split(",")]
    if not all(p.isdigit() and int(p) in TARGETS for p in parts):
        raise ValueError(f"--targets {text!r}: expected target numbers from 1, 2, 3, 4, "
                         "comma-separated (e.g. 1,2 or 3)")
    return frozenset(int(p) for p in parts)


# ---------------------------------------------------------------------------------------------
# Measuring


@dataclass
class Outcome:
    """Per-seed results of one condition."""

    progress_m: np.ndarray  # displacement along the start heading
    fell: np.ndarray
    collided: np.ndarray
    turned: np.ndarray  # a turning recall happened at all
    turn_fraction: np.ndarray  # share of recalls that recalled a turning pattern
    paths: list[np.ndarray] = field(repr=False, default_factory=list)


def run_condition(config: ExperimentConfig, memory: GaitMemory, faults: list[TouchFaults],
                  seeds: int, progress: Progress | None = None) -> list[Outcome]:
    """One batch: every fault setting of `faults` for seeds 0..seeds-1, randomized."""
    specs = [EpisodeSpec(seed=(config.seed, s), faults=f, randomize=True)
             for f in faults for s in range(seeds)]
    turning = memory.turning
    is_turn = np.array([g in turning for g in memory.patterns.gait_of])
    turn_count = np.zeros(len(specs))
    recalls = np.zeros(len(specs))

    def on_step(step) -> None:
        turn_count[:] += is_turn[step.patterns] & step.active
        recalls[:] += step.active
        if progress is not None:
            progress(1)

    run = run_episodes(config, specs, memory, on_step=on_step)
    world = run.world
    heading = math.radians(config.start.heading_deg)
    direction = np.array([math.cos(heading), math.sin(heading)])
    out = []
    for f in range(len(faults)):
        ids = list(range(f * seeds, (f + 1) * seeds))
        paths = [world.path(i) for i in ids]
        progress_m = np.array([float((p[-1, 1:3] - p[0, 1:3]) @ direction) for p in paths])
        out.append(Outcome(progress_m, world.fell[ids].copy(), world.collided[ids].copy(),
                           turn_count[ids] > 0, turn_count[ids] / np.maximum(recalls[ids], 1),
                           paths))
    return out


def _rows(conds: Sequence[Condition], outcomes: Sequence[Outcome], pose: str,
          reference: Outcome | None) -> list[dict[str, Any]]:
    """episodes.csv rows; `reference`: the fault-free outcome the deviation is taken from
    (None: no deviation, the start-pose rows)."""
    rows = []
    for c, o in zip(conds, outcomes, strict=True):
        for s in range(len(o.progress_m)):
            rows.append({
                "world": c.world, "condition": c.label, "sensors": c.faults.reversed,
                "interval": c.faults.interval_steps, "legs": "+".join(c.faults.legs or ()),
                "timing": c.faults.model, "start_pose": c.pose or pose, "seed": s,
                "progress_m": float(o.progress_m[s]), "fell": int(o.fell[s]),
                "collided": int(o.collided[s]), "turned": int(o.turned[s]),
                "turn_fraction": float(o.turn_fraction[s]),
                "deviation_m": ("" if reference is None else
                                index_aligned_mean(reference.paths[s], o.paths[s]))})
    return rows


def measure_walking(config: ExperimentConfig, memory: GaitMemory, seeds: int, quick: bool,
                    progress: Progress | None = None) -> list[dict[str, Any]]:
    """Targets 1 and 2: the episodes of the config's world (one batch) and of open ground."""
    rows = []
    for conds, cfg in ((box_conditions(quick), config),
                       (open_conditions(), with_overrides(config, {"world.obstacles": []}))):
        outcomes = run_condition(cfg, memory, [c.faults for c in conds], seeds, progress)
        rows += _rows(conds, outcomes, config.start.pose, outcomes[0])
    return rows


def measure_starts(config: ExperimentConfig, memory: GaitMemory, seeds: int,
                   progress: Progress | None = None) -> list[dict[str, Any]]:
    """Target 3: the fault-free basic motion from `home` and from every stored pose."""
    rows = []
    for c in start_conditions(start_poses(memory)):
        cfg = with_overrides(config, {"start.pose": c.pose})
        start_joint_angles(c.pose, cfg.gaits, memory.codec)  # validates the pose
        rows += _rows([c], run_condition(cfg, memory, [c.faults], seeds, progress), c.pose,
                      None)
    return rows


def measure_memory(memory: GaitMemory, samples: int
                   ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Target 4: the noise table for 0, 1, 2 flips (counts of exact recalls) and, per stored
    pattern, whether it is a fixed point and whether its cue is completed."""
    noise = [{"flips": r.flips, "cues": r.cues, "next_exact": round(r.next_exact * r.cues),
              "pattern_exact": round(r.pattern_exact * r.cues)}
             for r in analysis.noise_table(memory, 2, samples=samples)]
    patterns = [{"pattern": name, "gait": gait, "fixed_point": int(fixed),
                 "completed": int(done)}
                for name, gait, fixed, done in zip(
                    memory.patterns.names, memory.patterns.gait_of,
                    analysis.fixed_points(memory), analysis.completes_exactly(memory),
                    strict=True)]
    return noise, patterns


@dataclass(frozen=True)
class Measured:
    """The rows of one layout's measurement (episodes.csv, noise.csv, patterns.csv)."""

    episodes: list[dict[str, Any]]
    noise: list[dict[str, Any]]
    patterns: list[dict[str, Any]]
    poses: list[str]


def measure(config: ExperimentConfig, memory: GaitMemory, *, seeds: int, quick: bool,
            targets: frozenset[int] = TARGETS, progress: Progress | None = None) -> Measured:
    episodes = measure_walking(config, memory, seeds, quick, progress) if targets & {1, 2} \
        else []
    if 3 in targets:
        episodes += measure_starts(config, memory, seeds, progress)
    noise, patterns = (measure_memory(memory, QUICK_SAMPLES if quick else FULL_SAMPLES)
                       if 4 in targets else ([], []))
    return Measured(episodes, noise, patterns, start_poses(memory))


def total_recall_steps(recall_steps: int, targets: frozenset[int], poses: int) -> int:
    """Recall steps a measurement runs (for progress bars), `recall_steps` an episode: one
    batch for the config's world and one for open ground (targets 1, 2), one per start pose
    (target 3)."""
    batches = (2 if targets & {1, 2} else 0) + (poses if 3 in targets else 0)
    return batches * recall_steps


# ---------------------------------------------------------------------------------------------
# From the rows to the targets


def group_episodes(rows: Sequence[dict[str, Any]], conds: Sequence[Condition], seeds: int
                   ) -> dict[str, list[dict[str, Any]]]:
    """The rows of each condition in seed order; DataError unless the rows are exactly the
    conditions' episodes for seeds 0..seeds-1, each with its condition's settings."""
    want = {c.label: c for c in conds}
    got: dict[str, dict[int, dict[str, Any]]] = {c.label: {} for c in conds}
    for line, row in enumerate(rows, start=2):
        c = want.get(row["condition"])
        if c is None:
            raise DataError(f"episodes.csv: line {line}: condition {row['condition']!r} is not "
                            "one this measurement runs")
        settings = (c.world, c.faults.reversed, c.faults.interval_steps,
                    "+".join(c.faults.legs or ()), c.faults.model)
        if settings != (row["world"], row["sensors"], row["interval"], row["legs"],
                        row["timing"]) or (c.pose is not None and row["start_pose"] != c.pose):
            raise DataError(f"episodes.csv: line {line}: the settings of {c.label!r} are not "
                            "the condition's")
        if not 0 <= row["seed"] < seeds or row["seed"] in got[c.label]:
            raise DataError(f"episodes.csv: line {line}: seed {row['seed']} of {c.label!r} is "
                            f"outside 0..{seeds - 1} or repeated")
        got[c.label][row["seed"]] = row
    for label, by_seed in got.items():
        if len(by_seed) != seeds:
            raise DataError(f"episodes.csv: {label!r} has {len(by_seed)} of {seeds} seeds")
    return {label: [by_seed[s] for s in range(seeds)] for label, by_seed in got.items()}


def no_cliff(means: list[float]) -> tuple[bool, float]:
    """The largest step between neighbours as a share of the total range."""
    rise = max(means) - min(means)
    if rise <= 0:
        return True, 0.0
    share = max(abs(b - a) for a, b in itertools.pairwise(means)) / rise
    return share <= MAX_STEP_SHARE, share


def _mean(rows: Sequence[dict[str, Any]], key: str) -> float:
    return float(np.mean(np.array([r[key] for r in rows], dtype=float)))


def walking_result(groups: dict[str, list[dict[str, Any]]], quick: bool) -> dict[str, Any]:
    """Targets 1 and 2 from the episodes of `box_conditions` and `open_conditions`."""
    box = box_conditions(quick)
    ref = np.mean(np.array([r["progress_m"] for r in groups["k=0"]], dtype=float))

    def ratio(label: str) -> float:
        return float(np.mean(np.array([r["progress_m"] for r in groups[label]], dtype=float))
                     / ref)

    by_k = [f"k={k}" for k in COUNTS]
    pairs = [c.label for c in box if c.faults.legs]
    by_n = ["k=2", *(c.label for c in box if c.faults.model == "random")]
    progress = {f"k{k}": ratio(label) for k, label in zip(COUNTS, by_k, strict=True)}
    pair_ratio = {label.removeprefix("pair "): ratio(label) for label in pairs}
    falls = int(sum(r["fell"] for c in box for r in groups[c.label]))
    worst_k2 = min([progress["k1"], progress["k2"], *pair_ratio.values()])
    worst_k4 = min(progress[f"k{k}"] for k in range(5))
    opens = [c.label for c in open_conditions()]
    turn_open = {f"k{k}": _mean(groups[label], "turn_fraction") for k, label in enumerate(opens)}
    open_net = {f"k{k}": _mean(groups[label], "progress_m") for k, label in enumerate(opens)}
    keeps = {"fault_free_progress_m": float(ref), "progress": progress, "pairs": pair_ratio,
             "worst_k_le_2": worst_k2, "worst_k_le_4": worst_k4, "falls": falls,
             "open_turn_fraction": turn_open, "open_progress_m": open_net,
             "pass": bool(falls == 0 and worst_k2 >= PROGRESS_K2 and worst_k4 >= PROGRESS_K4
                          and max(turn_open.values()) < TURN_FRACTION)}

    def deviation(label: str) -> float:
        return float(np.mean([r["deviation_m"] for r in groups[label]]))

    dev_k = [deviation(label) for label in by_k]
    dev_n = [deviation(label) for label in by_n]
    # a memory the faults never move (deviation 0 everywhere) has no trend to rank: "immune"
    immune = max(dev_k + dev_n) == 0.0
    rho_k = math.nan if immune else spearman(COUNTS, dev_k).rho
    rho_n = math.nan if immune else spearman(INTERVALS, dev_n).rho
    cliff_k, share_k = no_cliff(dev_k)
    cliff_n, share_n = no_cliff(dev_n)
    degrades = {"deviation_by_k_m": dev_k, "deviation_by_n_m": dev_n, "rho_k": rho_k,
                "rho_n": rho_n, "largest_step_share_k": share_k,
                "largest_step_share_n": share_n, "immune": immune,
                "pass": bool(immune or (rho_k >= MIN_RHO and rho_n <= -MIN_RHO and cliff_k
                                        and cliff_n))}
    return {"keeps_walking": keeps, "degrades": degrades}


def starts_result(groups: dict[str, list[dict[str, Any]]], poses: Sequence[str], seeds: int
                  ) -> dict[str, Any]:
    """Target 3 from the episodes of `start_conditions`."""
    starts = {p: {k: int(sum(r[k] for r in groups[f"start {p}"]))
                  for k in ("turned", "collided", "fell")} for p in poses}
    return {"starts": starts, "pass": bool(all(
        s["turned"] == seeds and s["collided"] == 0 and s["fell"] == 0
        for s in starts.values()))}


def memory_result(noise: Sequence[dict[str, Any]], patterns: Sequence[dict[str, Any]]
                  ) -> dict[str, Any]:
    """Target 4 from the noise rows (flips 0, 1, 2) and the stored-pattern rows."""
    if [r["flips"] for r in noise] != [0, 1, 2]:
        raise DataError("noise.csv: expected the rows of 0, 1 and 2 flips, in that order")
    for line, r in enumerate(noise, start=2):
        if not 0 <= r["next_exact"] <= r["cues"] or not 0 <= r["pattern_exact"] <= r["cues"] \
                or r["cues"] < 1:
            raise DataError(f"noise.csv: line {line}: counts outside 0..cues")
    if not patterns:
        raise DataError("patterns.csv: no stored pattern")
    fraction = [r["next_exact"] / r["cues"] for r in noise]
    fixed = sum(r["fixed_point"] for r in patterns)
    completed = sum(r["completed"] for r in patterns)
    p = len(patterns)
    return {"fixed_points": fixed, "completed": completed, "patterns": p,
            "noise_1": fraction[1], "noise_2": fraction[2],
            "pass": bool(fixed == p and completed == p and fraction[1] >= NOISE_1
                         and fraction[2] >= NOISE_2)}


def summarize(measured: Measured, *, seeds: int, quick: bool, targets: frozenset[int]
              ) -> dict[str, Any]:
    """The per-target results (as the tables and claims use them) from a measurement's rows;
    DataError when the rows are not what a measurement of `targets` gives."""
    groups = group_episodes(measured.episodes, conditions(targets, quick, measured.poses),
                            seeds)
    result: dict[str, Any] = {}
    if 4 in targets:
        result["memory"] = memory_result(measured.noise, measured.patterns)
    elif measured.noise or measured.patterns:
        raise DataError("noise.csv, patterns.csv: rows for target 4, which was not measured")
    if targets & {1, 2}:
        walking = walking_result(groups, quick)
        result.update({key: walking[key] for key, t in (("keeps_walking", 1), ("degrades", 2))
                       if t in targets})
    if 3 in targets:
        result["selects"] = starts_result(groups, measured.poses, seeds)
    return result


# ---------------------------------------------------------------------------------------------
# Claims


def target_claims(result: dict[str, Any], targets: frozenset[int]) -> list[dict[str, Any]]:
    """The targets as claims (several a target: each a measured value against its threshold;
    a target is met when all of its claims pass)."""
    out = []
    if 1 in targets:
        w = result["keeps_walking"]
        out += [
            claim("1 keeps walking: falls in the basic-motion world under every fault",
                  w["falls"], 0, w["falls"] == 0, target=1, need="value <= threshold"),
            claim("1 keeps walking: worst progress / fault-free, k <= 2 (random legs and every "
                  "fixed pair)", w["worst_k_le_2"], PROGRESS_K2,
                  w["worst_k_le_2"] >= PROGRESS_K2, target=1, need="value >= threshold"),
            claim("1 keeps walking: worst progress / fault-free, k <= 4", w["worst_k_le_4"],
                  PROGRESS_K4, w["worst_k_le_4"] >= PROGRESS_K4, target=1,
                  need="value >= threshold"),
            claim("1 keeps walking: largest share of turning recalls on open ground, k <= 2",
                  max(w["open_turn_fraction"].values()), TURN_FRACTION,
                  max(w["open_turn_fraction"].values()) < TURN_FRACTION, target=1,
                  need="value < threshold")]
    if 2 in targets:
        d = result["degrades"]
        immune = d["immune"]
        step = max(d["largest_step_share_k"], d["largest_step_share_n"])
        out += [
            claim("2 degrades gracefully: Spearman rho of the deviation against k",
                  d["rho_k"], MIN_RHO, immune or d["rho_k"] >= MIN_RHO, target=2,
                  immune=immune, need="value >= threshold, or immune"),
            claim("2 degrades gracefully: Spearman rho of the deviation against the interval n "
                  "(random timing, 2 sensors)", d["rho_n"], -MIN_RHO,
                  immune or d["rho_n"] <= -MIN_RHO, target=2, immune=immune,
                  need="value <= threshold, or immune"),
            claim("2 degrades gracefully: largest step between neighbouring conditions, share "
                  "of the rise", step, MAX_STEP_SHARE, immune or step <= MAX_STEP_SHARE,
                  target=2, immune=immune, need="value <= threshold, or immune")]
    if 3 in targets:
        s = result["selects"]["starts"]
        seeds = result["seeds"]
        ok = sum(v["turned"] == seeds and not v["collided"] and not v["fell"]
                 for v in s.values())
        out.append(claim("3 selects from anywhere: start poses (home and every stored pose) "
                         "from which every seed turns and none collides or falls", ok, len(s),
                         ok == len(s), target=3, need="value >= threshold"))
    if 4 in targets:
        m = result["memory"]
        out += [
            claim("4 remembers well: 1 flipped cue element, next angles exact", m["noise_1"],
                  NOISE_1, m["noise_1"] >= NOISE_1, target=4, need="value >= threshold"),
            claim("4 remembers well: 2 flipped cue elements, next angles exact", m["noise_2"],
                  NOISE_2, m["noise_2"] >= NOISE_2, target=4, need="value >= threshold"),
            claim("4 remembers well: stored patterns that are fixed points", m["fixed_points"],
                  m["patterns"], m["fixed_points"] == m["patterns"], target=4,
                  need="value >= threshold"),
            claim("4 remembers well: stored cues completed exactly", m["completed"],
                  m["patterns"], m["completed"] == m["patterns"], target=4,
                  need="value >= threshold")]
    return out


def evaluate(config: ExperimentConfig, label: str, *, seeds: int, quick: bool,
             targets: frozenset[int] = TARGETS, progress: Progress | None = None
             ) -> tuple[dict[str, Any], Measured]:
    """Measure one layout: (the result, as the tables show it, the rows it came from)."""
    started = time.perf_counter()
    memory = GaitMemory.from_config(config)
    measured = measure(config, memory, seeds=seeds, quick=quick, targets=targets,
                       progress=progress)
    result = {"config": label, "size": memory.size, "seeds": seeds,
              "targets": sorted(targets), "quick": quick,
              **summarize(measured, seeds=seeds, quick=quick, targets=targets)}
    result["wall_s"] = round(time.perf_counter() - started, 1)
    return result, measured
