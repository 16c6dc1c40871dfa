"""Issue 13 part 2: the rough-ground gait of configs/rough/walsh_high.yaml (docs/rough.md),
pinned by its memory-alone properties (fast), the codec features it uses, and one short
closed loop showing the memory selects it on blocks and not on flat ground."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexgait.config import _default_mapping, _merge, config_from_mapping, load_config
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import PatternCodec
from hexgait.names import JOINTS
from hexgait.reading import ConfigError

ROOT = Path(__file__).resolve().parents[1]
ROUGH = ROOT / "configs" / "rough" / "walsh_high.yaml"


@pytest.fixture(scope="module")
def rough() -> GaitMemory:
    return GaitMemory.from_config(load_config(ROUGH))


def _of(memory: GaitMemory, gait: str) -> list[int]:
    return [i for i, g in enumerate(memory.patterns.gait_of) if g == gait]


def test_default_has_no_rough_features():
    codec = PatternCodec.from_layout(load_config(None).layout)
    assert codec.mismatch is None and codec.high_matrix is None and codec.size == 24


def test_rough_layout_fixed_points_and_completion(rough):
    assert rough.size == 83 and rough.codec.cue_size == 52
    assert [s.size for s in rough.codec.segments] == [31, 1, 12, 8, 31]
    assert rough.patterns.names[8:] == ("R1", "R2", "R3", "R4")
    r = analysis.ranks(rough)
    assert (r.patterns, r.stored_rank, r.cue_rank) == (12, 12, 12)
    assert all(analysis.fixed_points(rough))
    assert all(analysis.completes_exactly(rough))


def test_rough_patterns_store_a_high_step_and_a_lifted_foot_touching(rough):
    lifts = [j for j, name in enumerate(JOINTS) if name.endswith("_lift")]
    r1 = rough.patterns.index("R1")
    target = np.degrees(rough.codec.decode_next(rough.patterns.matrix[r1]))[lifts]
    # R1 -> R2: tripod A (L1, R2, L3) stays lifted, at the high level
    assert target.tolist() == [40.0, 0.0, 40.0, 0.0, 40.0, 0.0]
    f1 = rough.patterns.index("F1")
    assert np.degrees(rough.codec.decode_next(rough.patterns.matrix[f1]))[lifts].max() == 25.0
    seg = rough.codec.mismatch.slice
    assert (rough.patterns.matrix[_of(rough, "rough")][:, seg] == 1).all()
    assert (rough.patterns.matrix[_of(rough, "forward") + _of(rough, "turn_left")][:, seg]
            == -1).all()


def test_mismatch_segment_counts_lifted_feet_that_touch(rough):
    codec = rough.codec
    state = analysis.pose_state(rough, rough.patterns.index("F1"), 0.8)  # A up, B down
    touch = state.touch.copy()
    assert (codec.encode_mismatch(state.angles[None], touch[None]) == -1).all()
    touch[0] = True  # L1 is lifted and touches: a stumble
    assert (codec.encode_mismatch(state.angles[None], touch[None]) == 1).all()
    free = state.touch.copy()
    free[1] = False  # L2 is down and free: not counted by feet: lifted
    assert (codec.encode_mismatch(state.angles[None], free[None]) == -1).all()
    lift = np.array([[1, -1, 1, -1, 1, -1]])
    both = np.array([[True, False, False, True, False, True]])
    assert [int(PatternCodec.mismatch_count(lift, both, k)[0])
            for k in ("lifted", "lowered", "both")] == [1, 1, 2]


def test_switch_into_and_out_of_the_rough_gait(rough):
    stumble = analysis.one_lifted_foot_touches
    into = [analysis.next_switch_recalls(rough, i, 0.8, "rough", touch_flips=stumble)
            for i in _of(rough, "forward")]
    exact = [analysis.switch_recalls(rough, i, 0.8, touch_flips=stumble, to="rough")
             for i in _of(rough, "forward")]
    out = [analysis.next_switch_recalls(rough, i, 0.8, "forward") for i in _of(rough, "rough")]
    from_turn = [analysis.next_switch_recalls(rough, i, 0.8, "rough", touch_flips=stumble)
                 for i in _of(rough, "turn_left")]
    assert into == [2, 2, 2, 3] and exact == [2, 2, 2, 3]
    assert out == [2, 2, 2, 2]
    assert from_turn == [3, 4, 3, 2]
    # the rough gait cycles on its own while the stumbles go on
    walk = analysis.kinematic_walk(rough, analysis.pose_state(rough, 8, 0.8), [0.8] * 8, stumble)
    assert [rough.pattern_name(c.nearest) for c in walk] == ["R2", "R3", "R4", "R1"] * 2 or \
        [rough.pattern_name(c.nearest) for c in walk] == ["R1", "R2", "R3", "R4"] * 2
    assert all(c.similarity == 1.0 for c in walk)


def test_obstacle_switch_is_the_default_one_and_a_stumble_outweighs_it(rough):
    got = [analysis.switch_recalls(rough, i, 0.2 if g == "forward" else 0.8)
           for i, g in enumerate(rough.patterns.gait_of[:8])]
    assert got == [4, 3, 2, 1, 1, 4, 3, 2]
    stumble = analysis.one_lifted_foot_touches
    # a known limit (docs/rough.md): a stumble at every recall keeps the rough gait even
    # with an obstacle ahead
    assert [analysis.next_switch_recalls(rough, i, 0.2, "turn_left", touch_flips=stumble)
            for i in _of(rough, "rough")] == [None] * 4


def test_rough_noise_table(rough):
    rows = analysis.noise_table(rough, 1, samples=5000)
    assert rows[1].cues == 12 * 52
    assert rows[1].next_exact == pytest.approx(0.9471, abs=5e-5)


def _bad(extra: dict) -> list[str]:
    with pytest.raises(ConfigError) as info:
        config_from_mapping(_merge(_default_mapping(), extra), "bad.yaml")
    return [str(p) for p in info.value.problems]


def test_rough_config_errors_name_the_key():
    gaits = _default_mapping()["gaits"]
    high = dict(gaits[0], name="rough", patterns=["R1", "R2", "R3", "R4"],
                legs={leg: [s.replace("U", "H") for s in st]
                      for leg, st in gaits[0]["legs"].items()})
    problems = " ".join(_bad({"gaits": [*gaits, high]}))
    assert "gaits[2].legs.L1" in problems and "lift_high_deg" in problems
    problems = " ".join(_bad({"gaits": [dict(gaits[0], mismatch_feet=1), gaits[1]]}))
    assert "gaits[0].mismatch_feet" in problems and "mismatch" in problems
    segs = _default_mapping()["layout"]["segments"]
    problems = " ".join(_bad({"layout": {"segments": [segs[0], dict(segs[1], at_least=[1]),
                                                      *segs[2:]]}}))
    assert "layout.segments[1].at_least" in problems
    problems = " ".join(_bad({"layout": {"angles": {"lift_high_deg": 30.0}}}))
    assert "layout.angles.lift_high_deg" in problems and "35" in problems


@pytest.mark.parametrize("terrain", ["flat", "blocks 1.0"])
def test_closed_loop_selects_rough_on_blocks_not_on_flat(terrain):
    from hexgait.sim.runner import run_grouped
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.experiments import rough_gaits as table

    base = load_config(ROUGH)
    memory = GaitMemory.from_config(base)
    items = []
    for s in range(2):
        config = table.terrain_config(base, table.TERRAINS[terrain], s)
        items.append((config, EpisodeSpec(seed=(config.seed, s), randomize=True)))
    done = run_grouped(items, memory, steps=24, nthread=2)
    gaits = [memory.gait_name(int(step.patterns[g.index])) for g in done
             for step in g.run.steps if step.active[g.index]]
    share = gaits.count("rough") / len(gaits)
    if terrain == "flat":
        assert share == 0.0
    else:
        assert share >= 0.05  # measured 0.0625 (3 of 48); 10 seeds x 40: 0.180
