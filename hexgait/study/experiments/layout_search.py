"""A random search over 24-element layouts for the largest noise-table basins
(docs/robustness.md, "The paper's size cannot meet target 4"). Memory alone, no physics.

Each draw: the 5 pose variables plus a random set of their products as the angle code; touch
per foot, per tripod or 1 to 3 tripod votes; distance 0.30 m (obstacle) and 0.10 m (bias)
bits filling the rest of `size`; a quantiser tolerance, the diagonal option and the recall
setting (iterated, one-step, clamped). Layouts without full rank, a fixed point for every
pattern and every cue completed are skipped. `search` returns how many were drawn and kept,
the best by single and by double flips (as `layout`/`memory` overrides), and how many of the
kept codes would meet target 4 with the ideal memory (`memory.recall: nearest`): what the code
allows, against what the Associatron recalls. `scripts/layout_search.py` prints it."""

from __future__ import annotations

import dataclasses
import itertools
import random
from dataclasses import dataclass
from typing import Any

from hexgait.config import overlay_config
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


@dataclass(frozen=True)
class Best:
    one_flip: float  # next angles exact with 1 flipped cue element
    two_flips: float
    overrides: dict[str, Any] | None


@dataclass(frozen=True)
class SearchResult:
    size: int
    drawn: int
    kept: int
    ideal_meets: int  # kept codes on which the ideal memory meets target 4
    best_single: Best
    best_double: Best
    scores: tuple[tuple[float, float], ...]  # (1 flip, 2 flips) of every kept layout


def memory_of(overrides: dict[str, Any]) -> GaitMemory:
    """The memory of a drawn layout laid over the default (ConfigError when invalid)."""
    return GaitMemory.from_config(overlay_config(overrides, "search"))


def kept_scores(memory: GaitMemory) -> tuple[float, float, bool] | None:
    """(1 flip, 2 flips, ideal meets target 4) of a memory that is full rank, fixes every
    pattern and completes every cue; None for one that does not."""
    if not (analysis.ranks(memory).full and all(analysis.fixed_points(memory))
            and all(analysis.completes_exactly(memory))):
        return None
    rows = analysis.noise_table(memory, 2, samples=10**6)
    # the learned matrix does not depend on the recall rule
    ideal = dataclasses.replace(memory, settings=memory.settings.model_copy(
        update={"recall": "nearest"}))
    ideal_rows = analysis.noise_table(ideal, 2, samples=10**6)
    meets = ideal_rows[1].next_exact >= 0.95 and ideal_rows[2].next_exact >= 0.80
    return rows[1].next_exact, rows[2].next_exact, bool(meets)


def search(draws: int = 3000, seed: int = 7, size: int = 24) -> SearchResult:
    """`draws` random layouts of `size` elements from random.Random(seed)."""
    rng = random.Random(seed)
    drawn = kept = ideal_meets = 0
    best1 = best2 = (-1.0, -1.0, None)
    scores = []
    for _ in range(draws):
        over = draw(rng, size)
        if over is None:
            continue
        drawn += 1
        try:
            memory = memory_of(over)
        except ConfigError:
            continue
        found = kept_scores(memory)
        if found is None:
            continue
        kept += 1
        ideal_meets += found[2]
        score = (found[0], found[1], over)
        scores.append(found[:2])
        if score[0] > best1[0]:
            best1 = score
        if score[1] > best2[1]:
            best2 = score
    return SearchResult(size, drawn, kept, ideal_meets, Best(*best1), Best(*best2),
                        tuple(scores))
