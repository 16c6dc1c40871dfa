"""The 24-element layout search of docs/robustness.md (study.experiments.layout_search): the
counts are consistent, the best layouts are the best of the scores, and a best layout's
scores are its memory's noise table, recomputed from its overrides."""

from __future__ import annotations

import random

from hexgait.gait import analysis
from hexgait.study.experiments.layout_search import draw, memory_of, search


def test_a_small_search_is_consistent_and_its_best_is_recomputed():
    result = search(draws=60, seed=3)
    assert 0 < result.kept <= result.drawn <= 60
    assert len(result.scores) == result.kept and 0 <= result.ideal_meets <= result.kept
    assert result.best_single.one_flip == max(s[0] for s in result.scores)
    assert result.best_double.two_flips == max(s[1] for s in result.scores)
    memory = memory_of(result.best_single.overrides)
    rows = analysis.noise_table(memory, 2, samples=10**6)
    assert (rows[1].next_exact, rows[2].next_exact) == (result.best_single.one_flip,
                                                        result.best_single.two_flips)
    assert analysis.ranks(memory).full and all(analysis.fixed_points(memory))
    assert search(draws=60, seed=3) == result  # same seed, same search


def test_a_drawn_layout_has_the_requested_size():
    rng = random.Random(11)
    for _ in range(50):
        over = draw(rng, 24)
        if over is None:
            continue
        memory = memory_of(over)
        assert memory.codec.size == 24, over
