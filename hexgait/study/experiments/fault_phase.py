"""Per-phase vulnerability to reversed touch sensors (docs/analysis.md, section 1;
`python scripts/fault_phase_table.py`).

Part A, the memory alone (`subset_table`): for each stored cue as the robot senses it (the
stored pose's angles and touch states, the gait's stored distance: far for F*, near for T*)
and each k = 1..6, every one of the C(6, k) subsets of reversed touch sensors is recalled; a
row gives how many still recall the stored next angles and what the others recall.

Part B, the closed loop (`closed_loop`): 2 sensors reversed every n recalls (the config's
`sensors.touch_faults` with `reversed: 2, interval_steps: n, model: ...`) over the 120-recall
basic motion, one episode per seed exactly as `hexgait simulate` runs it with that config
(`run_episode`'s robot is a batch of one; here the episodes share a batch, which gives the
same numbers). For each faulty recall: the phase of the pose the robot sensed, and whether the
fault changed the recalled next angles (the same cue with the true touch states, recalled by
the memory alone). Deviation: mean distance to the same seed's basic motion (k = 0).
"""

from __future__ import annotations

import itertools
from collections import Counter
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.analysis import gait_distance, pose_state
from hexgait.gait.memory import GaitMemory
from hexgait.gait.sensors import SensorFaults
from hexgait.names import LEGS
from hexgait.study.experiments.sensed_cues import OFF_GAIT, LoggingMemory, cue_pose

INTERVALS = (1, 2, 3, 5, 10, 20)
MODELS = ("periodic", "random")
PHASE_COLUMNS = ("F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4", OFF_GAIT)


# ---------------------------------------------------------------------------------------------
# Part A: the memory alone, every subset


def describe_recall(memory: GaitMemory, state: np.ndarray) -> str:
    """A recall in words: the stored pattern it is, or the nearest one with its similarity and
    what its next angles are (a stored pattern's, "hybrid", or "incomplete")."""
    stored = memory.patterns.matrix
    seg = memory.codec.next_angles.slice
    hits = [i for i in range(len(stored)) if np.array_equal(stored[i], state)]
    if hits:
        return memory.pattern_name(hits[0])
    overlaps = stored.astype(int) @ state.astype(int) / stored.shape[1]
    nearest = int(np.argmax(overlaps))
    nxt = state[seg]
    same_next = [memory.pattern_name(i) for i in range(len(stored))
                 if np.array_equal(stored[i, seg], nxt)]
    if (nxt == 0).any():
        what = f"incomplete next ({int((nxt == 0).sum())} unknown)"
    elif same_next:
        what = "next of " + "/".join(same_next)
    else:
        what = "hybrid next pose"
    return f"~{memory.pattern_name(nearest)} ({overlaps[nearest]:.2f}, {what})"


def reversed_subsets(touch: np.ndarray, k: int) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """Every subset of k of the 6 legs, and (C(6, k), 6) copies of `touch` with that subset
    reversed."""
    subsets = list(itertools.combinations(range(len(LEGS)), k))
    out = np.repeat(np.asarray(touch, dtype=bool)[None], len(subsets), axis=0)
    for row, subset in zip(out, subsets, strict=True):
        row[list(subset)] ^= True
    return subsets, out


def subset_table(memory: GaitMemory) -> list[dict[str, Any]]:
    """One row per stored cue and k: how many of the C(6, k) reversed subsets keep the stored
    next angles, the distinct outcomes, and what the wrong recalls are (the three most
    common, with their counts)."""
    seg = memory.codec.next_angles.slice
    stored = memory.patterns.matrix
    rows = []
    for i, name in enumerate(memory.patterns.names):
        sensed = pose_state(memory, i, gait_distance(memory, memory.patterns.gait_of[i]))
        for k in range(1, len(LEGS) + 1):
            subsets, touch = reversed_subsets(sensed.touch, k)
            done = memory.complete_batch(np.repeat(sensed.angles[None], len(subsets), axis=0),
                                         touch, np.full(len(subsets), sensed.distance_m))
            correct = np.all(done.states[:, seg] == stored[i, seg], axis=1)
            wrong = Counter(describe_recall(memory, s) for s, ok in zip(done.states, correct,
                                                                        strict=True) if not ok)
            rows.append({
                "pattern": name, "k": k, "subsets": len(subsets), "correct": int(correct.sum()),
                "fraction_correct": float(correct.mean()),
                "distinct_outcomes": len({s.tobytes() for s in done.states}),
                "wrong_recalls": wrong.most_common(3),
            })
    return rows


def claim_two_reversed(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The code review's claim: "two reversed touches never change the recalled next pose at
    F2/F4 and always at F3"."""
    at = {r["pattern"]: r for r in rows if r["k"] == 2}
    never = {p: at[p]["fraction_correct"] for p in ("F2", "F4")}
    always = at["F3"]["fraction_correct"]
    return {"F2_F4_fraction_correct": never, "F3_fraction_correct": always,
            "holds": all(v == 1.0 for v in never.values()) and always == 0.0,
            "k2_fraction_correct": {p: r["fraction_correct"] for p, r in at.items()}}


# ---------------------------------------------------------------------------------------------
# Part B: the closed loop


def fault_config(config: ExperimentConfig, reversed_: int, interval: int, model: str
                 ) -> ExperimentConfig:
    """The config with `reversed_` touch sensors reversed every `interval` recalls under the
    fault timing `model`, the legs drawn at random."""
    faults = config.sensors.touch_faults.model_copy(update={
        "reversed": reversed_, "interval_steps": interval, "model": model, "legs": None})
    return config.model_copy(update={"sensors": config.sensors.model_copy(
        update={"touch_faults": faults})})


def closed_loop(config: ExperimentConfig, intervals: list[int], seeds: int,
                models: list[str], count: int = 2, threads: int | None = None
                ) -> dict[str, Any]:
    """Run the basic motion and every (model, n) condition for seeds 0..seeds-1 in one batch;
    per condition the phases at which faults landed, how many changed the recall, and the
    deviation from the same seed's basic motion. Returns {"conditions": [...], "episodes":
    [...], "spearman": {model: rho(n, deviation) over its episodes}}."""
    from scipy.stats import spearmanr

    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.measures.deviation import sample_aligned

    memory = GaitMemory.from_config(config)
    conditions = [("basic", 1, 0)] + [(m, n, count) for m in models for n in intervals]
    specs, keys = [], []
    for model, n, k in conditions:
        cfg = fault_config(config, k, n, "periodic" if model == "basic" else model)
        for seed in range(seeds):
            specs.append(EpisodeSpec(seed=seed, faults=SensorFaults.from_config(cfg.sensors),
                                     randomize=config.randomization.in_simulate))
            keys.append((model, n, seed))
    log = LoggingMemory(memory)
    run = run_episodes(config, specs, log, nthread=threads)
    world = run.world
    cues = np.stack([s.cues for s in log.steps])  # (steps, B, N)
    reversed_ = np.stack([s.reversed for s in run.steps])  # (steps, B, 6)
    active = np.stack([s.active for s in run.steps])
    touch = memory.codec.touch.slice
    seg = memory.codec.next_angles.slice
    basic = {seed: world.path(b) for b, (m, _, seed) in enumerate(keys) if m == "basic"}

    out: dict[str, Any] = {"conditions": [], "episodes": []}
    for model, n, _ in conditions[1:]:
        phases: Counter = Counter()
        faults = changed = 0
        changed_at: Counter = Counter()
        deviations = []
        for b, key in enumerate(keys):
            if key[:2] != (model, n):
                continue
            steps = np.flatnonzero(reversed_[:, b].any(axis=1) & active[:, b])
            seen = cues[steps, b]
            true = seen.copy()
            true[:, touch] = np.where(reversed_[steps, b], -seen[:, touch], seen[:, touch])
            got = memory.recall_batch(seen).states[:, seg] if len(steps) else np.empty((0, 0))
            want = memory.recall_batch(true).states[:, seg] if len(steps) else got
            labels = [cue_pose(memory, c) for c in seen]
            hit = Counter(labels)
            mask = (got != want).any(axis=1) if len(steps) else np.zeros(0, dtype=bool)
            ep_changed = int(mask.sum())
            changed_at += Counter(p for p, m in zip(labels, mask, strict=True) if m)
            dev, _ = sample_aligned(basic[key[2]], world.path(b))
            phases += hit
            faults += len(steps)
            changed += ep_changed
            deviations.append(dev)
            out["episodes"].append({
                "model": model, "interval": n, "seed": key[2], "faults": len(steps),
                "first_fault_step": int(steps[0]) if len(steps) else None,
                "phases": dict(sorted(hit.items())), "changed": ep_changed,
                "mean_deviation_m": dev})
        out["conditions"].append({
            "model": model, "interval": n, "seeds": seeds, "faults": faults,
            "phases": dict(sorted(phases.items())), "changed": changed,
            "changed_at": dict(sorted(changed_at.items())),
            "changed_fraction": changed / faults if faults else None,
            "mean_deviation_m": float(np.mean(deviations)),
            "sd_deviation_m": float(np.std(deviations, ddof=1)) if seeds > 1 else 0.0})
    out["spearman"] = {}
    for model in models:
        eps = [e for e in out["episodes"] if e["model"] == model]
        x = [e["interval"] for e in eps]
        y = [e["mean_deviation_m"] for e in eps]
        rho = spearmanr(x, y).statistic if len(set(x)) > 1 and len(set(y)) > 1 else None
        out["spearman"][model] = None if rho is None else float(rho)
    return out


def fault_phase_report(config: ExperimentConfig, intervals: list[int] | tuple[int, ...] = INTERVALS,
                       seeds: int = 5, models: list[str] | tuple[str, ...] = MODELS,
                       threads: int | None = None) -> dict[str, Any]:
    """Parts A and B (B skipped with seeds = 0): {"subsets", "claim_two_reversed",
    "closed_loop"}."""
    memory = GaitMemory.from_config(config)
    rows = subset_table(memory)
    loop = (closed_loop(config, list(intervals), seeds, list(models), threads=threads)
            if seeds > 0 else None)
    return {"subsets": rows, "claim_two_reversed": claim_two_reversed(rows), "closed_loop": loop}


# ---------------------------------------------------------------------------------------------
# Output


def _fraction(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def markdown(data: dict[str, Any]) -> str:
    """The tables of docs/analysis.md, section 1, from `fault_phase_report`."""
    rows, claim, loop = data["subsets"], data["claim_two_reversed"], data["closed_loop"]
    names = list(dict.fromkeys(r["pattern"] for r in rows))
    lines = ["## A. Stored cues with k reversed touch sensors, all C(6, k) subsets", "",
             "Fraction of subsets whose recall keeps the stored next angles; after the arrow, "
             "the most common wrong recall (`~X (s, ...)`: nearest stored pattern X at "
             "whole-pattern similarity s).", "",
             "| cue | " + " | ".join(f"k = {k}" for k in range(1, 7)) + " |",
             "|---|" + "---|" * 6]
    for name in names:
        cells = []
        for r in (r for r in rows if r["pattern"] == name):
            cell = f"{r['correct']}/{r['subsets']}"
            if r["wrong_recalls"]:
                cell += f" → {r['wrong_recalls'][0][0]}"
            cells.append(cell)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    distinct = max(r["distinct_outcomes"] for r in rows)
    lines += ["", f"Distinct recalls over the subsets of one (cue, k): at most {distinct}.",
              "", "Claim \"two reversed touches never change the recalled next pose at F2/F4 "
              "and always at F3\": fraction correct at k = 2: "
              + ", ".join(f"{p} {v:.2f}" for p, v in claim["k2_fraction_correct"].items())
              + f" → **{'holds' if claim['holds'] else 'does not hold'}**."]
    if loop is None:
        return "\n".join(lines) + "\n"
    lines += ["", "## B. Closed loop: 2 sensors reversed every n recalls (120-recall basic "
              "motion)", "",
              "Faulty recalls over all seeds, by the phase of the sensed pose (`off`: no "
              "stored pose); changed: faults that changed the recalled next angles; deviation: "
              "mean distance to the same seed's basic motion.", "",
              "| model | n | faults | " + " | ".join(PHASE_COLUMNS)
              + " | changed | changed at | deviation (m), mean ± sd |",
              "|---|---:|---:|" + "---:|" * len(PHASE_COLUMNS) + "---:|---|---:|"]
    for c in loop["conditions"]:
        cells = [str(c["phases"].get(p, 0)) for p in PHASE_COLUMNS]
        lines.append(f"| {c['model']} | {c['interval']} | {c['faults']} | " + " | ".join(cells)
                     + f" | {c['changed']} ({_fraction(c['changed_fraction'])}) | "
                     + (", ".join(f"{p} {n}" for p, n in c["changed_at"].items()) or "–")
                     + f" | {c['mean_deviation_m']:.3f} ± {c['sd_deviation_m']:.3f} |")
    lines += ["", "Spearman ρ(n, deviation) over the episodes: " + ", ".join(
        f"{m} {_fraction(r)}" for m, r in loop["spearman"].items()) + "."]
    lines += ["", "Per seed (periodic): the phases the faults landed on, and the deviation.", "",
              "| n | seed | first fault | phases hit | changed | deviation (m) |",
              "|---:|---:|---:|---|---:|---:|"]
    for e in loop["episodes"]:
        if e["model"] != "periodic":
            continue
        hit = ", ".join(f"{p} {c}" for p, c in e["phases"].items())
        lines.append(f"| {e['interval']} | {e['seed']} | {e['first_fault_step']} | {hit} | "
                     f"{e['changed']}/{e['faults']} | {e['mean_deviation_m']:.3f} |")
    return "\n".join(lines) + "\n"
