"""configs/irregular.yaml (issue 22, docs/irregular.md): the memory is learned by the
orthogonal method with every stored pattern a fixed point, and it keeps the paper's E1 (every
random pose completes a stored pattern within 10 recalls) and E2 (straight while the box is
unseen, then the turning gait, no collision), while the paper's default stays 24 x 8 with no
sensing stage."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hexgait.config import load_config, with_overrides
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.gait.touch_trust import TouchTrust
from hexgait.gait.turn_sense import TurnSense

IRREGULAR = Path(__file__).resolve().parents[1] / "configs" / "irregular.yaml"


def test_every_stored_pattern_is_a_fixed_point_and_its_cue_completes_it():
    memory = GaitMemory.from_config(load_config(IRREGULAR))
    assert memory.settings.learning == "orthogonal"
    assert (memory.size, len(memory.patterns.names)) == (114, 16)
    assert all(analysis.completes_exactly(memory))
    done = memory.recall_batch(memory.patterns.matrix)
    np.testing.assert_array_equal(done.states, memory.patterns.matrix)
    assert [type(s) for s in memory.stages] == [TouchTrust, TurnSense]
    default = GaitMemory.from_config(load_config(None))
    assert (default.size, len(default.patterns.names), default.stages) == (24, 8, ())


def test_e1_random_poses_complete_within_ten_recalls(tmp_path):
    from hexgait.study.experiments.recall import run_recall

    # 40 of E1's 100 poses, 32 and 34 among them: their pitched start reads the ground as
    # near, and the turn it starts must end at a walking pose (else a one-step mixture:
    # this fails with TurnSense.MAX_CARRY = 0)
    config = with_overrides(load_config(IRREGULAR), {"experiments.recall.poses": 40})
    run = run_recall(config, tmp_path, echo=lambda _: None)
    manifest = json.loads((run / "manifest.json").read_text())
    (claim,) = manifest["claims"]
    assert claim["pass"] and claim["value"] == 1.0 and claim["worst_first_step"] <= 10, claim


def test_e2_walks_straight_then_turns_at_the_box_without_touching_it(tmp_path):
    from hexgait.study.experiments.simulate import simulate

    config = with_overrides(load_config(IRREGULAR), {"simulation.recall_steps": 34})
    run = simulate(config, tmp_path, echo=lambda _: None)
    summary = json.loads((run / "manifest.json").read_text())["summary"]
    # measured over 120 recalls: the first turn at recall 19, 0.50 m from the start
    assert 12 <= summary["first_turn_step"] <= 26 and abs(summary["first_turn_y_m"]) < 0.05
    assert not summary["collided"] and not summary["fell"] and summary["min_clearance_m"] > 0.1
