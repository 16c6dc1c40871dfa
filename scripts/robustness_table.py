"""Evaluate gait-memory layouts against the robustness targets of issue 12 (docs/robustness.md):

1. keeps walking: k = 0..6 touch sensors reversed at every recall (random legs, and every fixed
   pair): no fall; net progress >= 70 % of the same seed's fault-free run for k <= 2, >= 40 %
   for k <= 4; on open ground turning selected in < 10 % of recalls for k <= 2;
2. degrades gracefully: under the random fault-timing model the deviation grows with k (E3)
   and falls with the interval n (E4), Spearman |rho| >= 0.8 over condition means, and no
   cliff (no step between neighbouring conditions larger than half the total rise);
3. selects its gait from anywhere: from `home` and every stored pattern's pose the basic
   motion turns before the box and never collides, for every seed;
4. remembers well: single flips of a cue recall the right next angles in >= 95 % of cases,
   double flips >= 80 %; every stored pattern a fixed point, every cue completed.

    python scripts/robustness_table.py [CONFIG ...] [--seeds N] [--quick] [--json]

No CONFIG: the default layout. Every episode is randomized (`randomization`), seed s of a
condition is the episode seed (config.seed, s), so condition k and its fault-free reference
share the robot. Net progress: displacement along the start heading, as a fraction of the
same seed's fault-free run (mean over seeds).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import stats

from hexgait.config import (
    ConfigError,
    ExperimentConfig,
    load_config,
    parse_override,
    with_overrides,
)
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import start_joint_angles
from hexgait.gait.sensors import TouchFaults
from hexgait.names import LEGS
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report

PROGRESS_K2 = 0.70
PROGRESS_K4 = 0.40
TURN_FRACTION = 0.10
MIN_RHO = 0.8
MAX_STEP_SHARE = 0.5  # "no cliff": no single step above this share of the total rise
NOISE_1 = 0.95
NOISE_2 = 0.80
INTERVALS = (1, 2, 3, 5, 10, 20)


@dataclass
class Outcome:
    """Per-seed results of one condition."""

    progress_m: np.ndarray
    fell: np.ndarray
    collided: np.ndarray
    turned: np.ndarray  # a turning recall happened at all
    turn_fraction: np.ndarray  # share of recalls that recalled a turning pattern
    paths: list[np.ndarray] = field(repr=False, default_factory=list)


def run_condition(config: ExperimentConfig, memory: GaitMemory, faults: list[TouchFaults],
                  seeds: int) -> list[Outcome]:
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

    run = run_episodes(config, specs, memory, on_step=on_step)
    world = run.world
    heading = math.radians(config.start.heading_deg)
    direction = np.array([math.cos(heading), math.sin(heading)])
    out = []
    for f in range(len(faults)):
        ids = range(f * seeds, (f + 1) * seeds)
        paths = [world.path(i) for i in ids]
        progress = np.array([float((p[-1, 1:3] - p[0, 1:3]) @ direction) for p in paths])
        out.append(Outcome(progress, world.fell[list(ids)].copy(),
                           world.collided[list(ids)].copy(), turn_count[list(ids)] > 0,
                           turn_count[list(ids)] / np.maximum(recalls[list(ids)], 1), paths))
    return out


def deviation(paths: list[np.ndarray], refs: list[np.ndarray]) -> float:
    """Mean over seeds of the mean distance between time-aligned torso samples."""
    values = []
    for p, r in zip(paths, refs, strict=True):
        n = min(len(p), len(r))
        values.append(float(np.linalg.norm(p[:n, 1:3] - r[:n, 1:3], axis=1).mean()))
    return float(np.mean(values))


def no_cliff(means: list[float]) -> tuple[bool, float]:
    """The largest step between neighbours as a share of the total range."""
    rise = max(means) - min(means)
    if rise <= 0:
        return True, 0.0
    share = max(abs(b - a) for a, b in itertools.pairwise(means)) / rise
    return share <= MAX_STEP_SHARE, share


def memory_targets(memory: GaitMemory, samples: int) -> dict:
    table = analysis.noise_table(memory, 2, samples=samples)
    fixed = sum(analysis.fixed_points(memory))
    completed = sum(analysis.completes_exactly(memory))
    p = len(memory.patterns.names)
    return {"fixed_points": fixed, "completed": completed, "patterns": p,
            "noise_1": table[1].next_exact, "noise_2": table[2].next_exact,
            "pass": bool(fixed == p and completed == p and table[1].next_exact >= NOISE_1
                         and table[2].next_exact >= NOISE_2)}


def evaluate(path: str | None, seeds: int, quick: bool, overrides: dict | None = None,
             targets: frozenset[int] = frozenset({1, 2, 3, 4})) -> dict:
    started = time.perf_counter()
    config = load_config(path)
    label = path or "default"
    if overrides:
        config = with_overrides(config, overrides)
        label += " " + " ".join(f"{k}={v}" for k, v in overrides.items())
    memory = GaitMemory.from_config(config)
    result: dict = {"config": label, "size": memory.size, "seeds": seeds}
    result["memory"] = memory_targets(memory, 300 if quick else 5000)
    if targets & {1, 2}:
        result.update(walking_targets(config, memory, seeds, quick))
    if 3 in targets:
        result["selects"] = start_targets(config, memory, seeds)
    result["wall_s"] = round(time.perf_counter() - started, 1)
    return result


def walking_targets(config: ExperimentConfig, memory: GaitMemory, seeds: int, quick: bool
                    ) -> dict:
    """Targets 1 and 2: k reversed sensors on the basic-motion world and on open ground."""
    result: dict = {}
    # 1 and 2: the basic-motion world, k reversed at every recall (random legs, then pairs)
    counts = list(range(7))
    pairs = list(itertools.combinations(LEGS, 2))
    if quick:
        pairs = pairs[:3]
    faults = [TouchFaults(k, 1, None, "periodic") for k in counts]
    faults += [TouchFaults(2, 1, pair, "periodic") for pair in pairs]
    faults += [TouchFaults(2, n, None, "random") for n in INTERVALS[1:]]
    outcomes = run_condition(config, memory, faults, seeds)
    ref = outcomes[0]
    by_k = outcomes[: len(counts)]
    by_pair = outcomes[len(counts): len(counts) + len(pairs)]
    by_n = [outcomes[2], *outcomes[len(counts) + len(pairs):]]  # random n = 1 is periodic

    def ratio(o: Outcome) -> float:
        return float(np.mean(o.progress_m) / np.mean(ref.progress_m))

    progress = {f"k{k}": ratio(o) for k, o in zip(counts, by_k, strict=True)}
    pair_ratio = {f"{a}+{b}": ratio(o) for (a, b), o in zip(pairs, by_pair, strict=True)}
    falls = int(sum(o.fell.sum() for o in outcomes))
    worst_k2 = min([progress["k1"], progress["k2"], *pair_ratio.values()])
    worst_k4 = min(progress[f"k{k}"] for k in range(5))

    open_config = with_overrides(config, {"world.obstacles": []})
    opens = run_condition(open_config, memory, [TouchFaults(k, 1, None, "periodic")
                                                for k in range(3)], seeds)
    turn_open = {f"k{k}": float(np.mean(o.turn_fraction)) for k, o in enumerate(opens)}
    open_net = {f"k{k}": float(np.mean(o.progress_m)) for k, o in enumerate(opens)}
    t1 = (falls == 0 and worst_k2 >= PROGRESS_K2 and worst_k4 >= PROGRESS_K4
          and max(turn_open.values()) < TURN_FRACTION)
    result["keeps_walking"] = {
        "fault_free_progress_m": float(np.mean(ref.progress_m)), "progress": progress,
        "pairs": pair_ratio, "worst_k_le_2": worst_k2, "worst_k_le_4": worst_k4,
        "falls": falls, "open_turn_fraction": turn_open, "open_progress_m": open_net,
        "pass": bool(t1)}

    dev_k = [deviation(o.paths, ref.paths) for o in by_k]
    dev_n = [deviation(o.paths, ref.paths) for o in by_n]
    # a memory the faults never move (deviation 0 everywhere) has no trend to rank: "immune"
    immune = max(dev_k + dev_n) == 0.0
    rho_k = math.nan if immune else float(stats.spearmanr(counts, dev_k).statistic)
    rho_n = math.nan if immune else float(stats.spearmanr(INTERVALS, dev_n).statistic)
    cliff_k, share_k = no_cliff(dev_k)
    cliff_n, share_n = no_cliff(dev_n)
    result["degrades"] = {
        "deviation_by_k_m": dev_k, "deviation_by_n_m": dev_n, "rho_k": rho_k, "rho_n": rho_n,
        "largest_step_share_k": share_k, "largest_step_share_n": share_n, "immune": immune,
        "pass": bool(immune or (rho_k >= MIN_RHO and rho_n <= -MIN_RHO and cliff_k
                                and cliff_n))}

    return result


def start_targets(config: ExperimentConfig, memory: GaitMemory, seeds: int) -> dict:
    """Target 3: the fault-free basic motion from `home` and from every stored pose."""
    poses = ["home", *memory.patterns.names]
    starts = {}
    for pose in poses:
        cfg = with_overrides(config, {"start.pose": pose})
        start_joint_angles(cfg.start.pose, cfg.gaits, memory.codec)  # validates the pose
        o = run_condition(cfg, memory, [TouchFaults()], seeds)[0]
        starts[pose] = {"turned": int(o.turned.sum()), "collided": int(o.collided.sum()),
                        "fell": int(o.fell.sum())}
    return {"starts": starts, "pass": bool(all(
        s["turned"] == seeds and s["collided"] == 0 and s["fell"] == 0
        for s in starts.values()))}


def _mark(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def markdown(r: dict) -> str:
    lines = [f"### {r['config']} (N = {r['size']}, {r['seeds']} seeds, {r['wall_s']} s)", "",
             "| target | measured | result |", "|---|---|---|"]
    if "keeps_walking" in r:
        lines += _walking_lines(r)
    if "selects" in r:
        lines.append(_selects_line(r))
    m = r["memory"]
    lines.append(
        f"| 4 remembers well | 1 flip {m['noise_1']:.3f} (>= {NOISE_1}), 2 flips "
        f"{m['noise_2']:.3f} (>= {NOISE_2}); fixed points {m['fixed_points']}/{m['patterns']}, "
        f"completed {m['completed']}/{m['patterns']} | {_mark(m['pass'])} |")
    return "\n".join(lines) + "\n"


def _selects_line(r: dict) -> str:
    s = r["selects"]
    bad = [p for p, v in s["starts"].items()
           if v["turned"] < r["seeds"] or v["collided"] or v["fell"]]
    return (f"| 3 selects from anywhere | {len(s['starts']) - len(bad)}/{len(s['starts'])} start "
            "poses turn and never collide"
            + (": fails " + ", ".join(f"{p} (turned {s['starts'][p]['turned']}, collided "
                                      f"{s['starts'][p]['collided']})" for p in bad)
               if bad else "")
            + f" | {_mark(s['pass'])} |")


def _walking_lines(r: dict) -> list[str]:
    w, d = r["keeps_walking"], r["degrades"]
    prog = ", ".join(f"{v:.2f}" for v in w["progress"].values())
    pairs = w["pairs"].values()
    return [
        f"| 1 keeps walking | progress / fault-free for k = 0..6: {prog}; fixed pairs "
        f"{min(pairs):.2f}..{max(pairs):.2f}; worst k <= 2: {w['worst_k_le_2']:.2f} "
        f"(>= {PROGRESS_K2}), k <= 4: {w['worst_k_le_4']:.2f} (>= {PROGRESS_K4}); falls "
        f"{w['falls']}; fault-free {w['fault_free_progress_m']:.2f} m; open ground turning "
        + ", ".join(f"{v:.3f}" for v in w["open_turn_fraction"].values())
        + f" (< {TURN_FRACTION}), net " + ", ".join(f"{v:.2f}" for v in
                                                w["open_progress_m"].values())
        + f" m | {_mark(w['pass'])} |",
        "| 2 degrades gracefully | deviation (m) k = 0..6: "
        + ", ".join(f"{v:.2f}" for v in d["deviation_by_k_m"])
        + f" (rho {d['rho_k']:.2f}, largest step {d['largest_step_share_k']:.0%}); random "
        "n = 1, 2, 3, 5, 10, 20: " + ", ".join(f"{v:.2f}" for v in d["deviation_by_n_m"])
        + f" (rho {d['rho_n']:.2f}, largest step {d['largest_step_share_n']:.0%})"
        + ("; immune: no fault moves the walk" if d["immune"] else "")
        + f" | {_mark(d['pass'])} |",
    ]


def summary(results: list[dict]) -> str:
    """One row per layout: the headline number of each target and PASS/FAIL."""
    lines = ["| config | N | 1 keeps walking: worst progress k<=2 / k<=4, open turning k<=2, "
             "falls | 2 degrades: rho k / rho n, largest step | 3 start poses ok | "
             "4 noise 1 / 2 flips |", "|---|---:|---|---|---|---|"]
    for r in results:
        m = r["memory"]
        walk = deg = starts = "not run"
        if "keeps_walking" in r:
            w, d = r["keeps_walking"], r["degrades"]
            walk = (f"{w['worst_k_le_2']:.2f} / {w['worst_k_le_4']:.2f}, "
                    f"{max(w['open_turn_fraction'].values()):.3f}, {w['falls']} "
                    f"**{_mark(w['pass'])}**")
            deg = ("immune (deviation 0)" if d["immune"] else
                   f"{d['rho_k']:.2f} / {d['rho_n']:.2f}, "
                   f"{max(d['largest_step_share_k'], d['largest_step_share_n']):.0%}")
            deg += f" **{_mark(d['pass'])}**"
        if "selects" in r:
            s = r["selects"]
            ok = sum(v["turned"] == r["seeds"] and not v["collided"] and not v["fell"]
                     for v in s["starts"].values())
            starts = f"{ok}/{len(s['starts'])} **{_mark(s['pass'])}**"
        lines.append(
            f"| {r['config']} | {r['size']} | {walk} | {deg} | {starts} | "
            f"{m['noise_1']:.3f} / {m['noise_2']:.3f} **{_mark(m['pass'])}** |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", default=[None])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--quick", action="store_true",
                        help="3 fixed pairs instead of 15, a sampled noise table")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a dotted config key in every config (repeatable), "
                             "e.g. --set memory.recall=clamped")
    parser.add_argument("--targets", default="1,2,3,4",
                        help="which targets to measure, e.g. 3 or 1,2 (4 is always reported)")
    parser.add_argument("--render", nargs="+", metavar="JSON", default=None,
                        help="print the tables of earlier --json outputs instead of running")
    args = parser.parse_args()

    def build() -> list[dict]:
        if args.render:
            return [r for path in args.render for r in json.loads(open(path).read())]
        overrides = dict(parse_override(text) for text in args.set)
        try:
            targets = frozenset(int(t) for t in args.targets.split(","))
        except ValueError:
            targets = frozenset({0})
        if not targets <= {1, 2, 3, 4}:
            raise ConfigError([f"--targets: {args.targets!r}: expected numbers from 1, 2, 3, 4"])
        return [evaluate(c, args.seeds, args.quick, overrides, targets)
                for c in (args.configs or [None])]

    return run_report(build, lambda results: summary(results) + "\n"
                      + "\n".join(markdown(r) for r in results), args.json)


if __name__ == "__main__":
    sys.exit(main())
