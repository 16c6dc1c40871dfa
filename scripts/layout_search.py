"""Random search over 24-element layouts for the largest noise-table basins (issue 12,
docs/robustness.md "The paper's size cannot meet target 4"). Memory alone, no physics.

    python scripts/layout_search.py [--draws 3000] [--seed 7] [--size 24]

Each draw: the 5 pose variables plus a random set of their products as the angle code; touch
per foot, per tripod or 1 to 3 tripod votes; distance 0.30 m (obstacle) and 0.10 m (bias)
bits filling the rest of `size`; a quantiser tolerance, the diagonal option and the recall
setting (iterated, one-step, clamped). Layouts without full rank, a fixed point for every
pattern and every cue completed are skipped. Prints how many were drawn and kept, the best by
single and by double flips (as YAML `layout`/`memory` overrides), and for comparison how many
of the kept codes would meet target 4 with the ideal memory (`memory.recall: nearest`, the
stored pattern with the nearest cue): what the code allows, against what the Associatron
recalls.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import random
import sys

import yaml

from hexgait.config import _default_mapping, _merge, config_from_mapping
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.reading import ConfigError

VARS = ["tripod_lift", "a_left_swing", "a_right_swing", "b_left_swing", "b_right_swing"]
PRODUCTS = [list(c) for r in range(2, 6) for c in itertools.combinations(VARS, r)]
#: The Associatron's recall settings: iterated (the paper's), one-step, sensed elements clamped.
RECALL = {"iterated": {"recall": "iterated", "max_recall_steps": 20},
          "one_step": {"recall": "iterated", "max_recall_steps": 1},
          "clamped": {"recall": "clamped", "max_recall_steps": 20}}
VOTE = {"L1": 1, "R2": 1, "L3": 1, "R1": -1, "L2": -1, "R3": -1}
TOUCH = {"tripods": [{"L1": 1, "R2": 1, "L3": 1}, {"R1": 1, "L2": 1, "R3": 1}],
         "feet": [{leg: 1} for leg in ("L1", "L2", "L3", "R1", "R2", "R3")]}


def draw(rng: random.Random, size: int) -> dict | None:
    a = rng.choice([6, 7, 8, 8, 8, 9])
    kind = rng.choice(["vote", "vote", "tripods", "feet"])
    groups = [VOTE] * rng.randint(1, 3) if kind == "vote" else TOUCH[kind]
    d = size - 2 * a - len(groups)
    if d < 2:
        return None
    bias = rng.randint(1, d - 1)
    return {
        "layout": {
            "angle_code": [[v] for v in VARS] + rng.sample(PRODUCTS, a - 5),
            "segments": [
                {"name": "current_angles", "kind": "angles", "time": "current"},
                {"name": "touch", "kind": "touch", "groups": groups},
                {"name": "distance", "kind": "distance",
                 "thresholds_m": [0.30] * (d - bias) + [0.10] * bias},
                {"name": "next_angles", "kind": "angles", "time": "next"}]},
        "memory": {"zero_diagonal": rng.random() < 0.25,
                   "tolerance": rng.choice([1e-9, 0.05, 0.1, 0.2, 0.3, 0.45]),
                   **RECALL[rng.choice(sorted(RECALL))]}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--size", type=int, default=24)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    drawn = kept = 0
    best1 = best2 = (-1.0, -1.0, None)
    ideal_meets = 0
    for _ in range(args.draws):
        over = draw(rng, args.size)
        if over is None:
            continue
        drawn += 1
        try:
            memory = GaitMemory.from_config(config_from_mapping(
                _merge(_default_mapping(), over), "search"))
        except ConfigError:
            continue
        if not (analysis.ranks(memory).full and all(analysis.fixed_points(memory))
                and all(analysis.completes_exactly(memory))):
            continue
        kept += 1
        rows = analysis.noise_table(memory, 2, samples=10**6)
        # the learned matrix does not depend on the recall rule
        ideal = dataclasses.replace(memory, settings=memory.settings.model_copy(
            update={"recall": "nearest"}))
        ideal_rows = analysis.noise_table(ideal, 2, samples=10**6)
        ideal_meets += ideal_rows[1].next_exact >= 0.95 and ideal_rows[2].next_exact >= 0.80
        score = (rows[1].next_exact, rows[2].next_exact, over)
        if score[0] > best1[0]:
            best1 = score
        if score[1] > best2[1]:
            best2 = score
    print(f"size {args.size}: drew {drawn} layouts, kept {kept} (full rank, 8 fixed points, "
          "every cue completed)")
    print(f"ideal memory (nearest stored cue) on the kept codes: {ideal_meets} of {kept} meet "
          "target 4 (1 flip >= 0.95, 2 flips >= 0.80)")
    for label, (n1, n2, over) in (("best single flips", best1), ("best double flips", best2)):
        print(f"\n# {label}: 1 flip {n1:.4f}, 2 flips {n2:.4f}")
        print(yaml.safe_dump(over, sort_keys=False, default_flow_style=None).rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
