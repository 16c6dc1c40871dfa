"""The sensed turn (hexgait.gait.turn_sense, issue 22 target 4): the scan's choices on
synthetic distance sequences, the memory's recall of the side the stage writes, and a short
closed-loop case each way."""

from pathlib import Path

import numpy as np
import pytest

from hexgait.config import TurnSenseConfig, load_config, with_overrides
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import start_joint_angles
from hexgait.gait.turn_sense import TurnScan, TurnSense
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec
from hexgait.sim.worlds import PathFrame
from hexgait.study.experiments.avoidance import placement

ROOT = Path(__file__).resolve().parents[1]
IRREGULAR = ROOT / "configs" / "irregular.yaml"
FAR, NEAR = float("inf"), 0.2


def drive(scan: TurnScan, readings, recalled_follows: bool = True) -> list[int]:
    """The side the scan writes for each reading; the memory is taken to recall the gait of
    that side each time (`recalled_follows`)."""
    sides = []
    for d in readings:
        side, _ = scan.sense(d)
        sides.append(side)
        scan.recalled(side if recalled_follows else 0)
    return sides


def test_a_turn_that_clears_keeps_its_side_and_a_margin():
    s = TurnSenseConfig(enabled=True, scan_steps=6, turn_deg_per_step=7.5, half_width_m=0.2)
    scan = TurnScan(s)
    sides = drive(scan, [FAR, NEAR, NEAR, NEAR] + [FAR] * 20)
    assert sides[0] == 0 and sides[1:4] == [1, 1, 1]  # left first
    margin = scan.margin_steps(NEAR)  # asin(0.2 / 0.2) = 90 deg -> 12 recalls
    assert margin == 12
    assert sides[4:4 + margin] == [1] * margin and sides[4 + margin] == 0
    assert scan.turns == [1]


def test_the_side_flips_when_the_beam_does_not_clear():
    s = TurnSenseConfig(enabled=True, scan_steps=6)
    scan = TurnScan(s)
    sides = drive(scan, [NEAR] * 15 + [FAR] * 20)
    assert sides[:6] == [1] * 6  # six recalls to the left, still blocked ...
    assert sides[6:15] == [-1] * 9  # ... then right, and right stays while blocked
    assert all(v in (-1, 0) for v in sides[15:]) and scan.turns == [-1]


def test_the_turn_length_grows_with_what_was_sensed():
    s = TurnSenseConfig(enabled=True, turn_deg_per_step=7.5, half_width_m=0.2,
                        max_margin_steps=50)
    scan = TurnScan(s)
    steps = [scan.margin_steps(d) for d in (0.25, 0.4, 0.8)]
    assert steps == sorted(steps, reverse=True) and steps[0] > steps[-1]
    assert steps == [8, 4, 2]  # asin(0.8), asin(0.5), asin(0.25) over 7.5 deg

    def length(near_m):
        scan = TurnScan(s)
        return sum(1 for v in drive(scan, [near_m] * 3 + [FAR] * 30) if v)

    assert length(0.12) > length(0.28)


def test_a_new_obstacle_soon_after_turns_the_same_side():
    s = TurnSenseConfig(enabled=True, scan_steps=3, keep_steps=20, max_margin_steps=2)
    scan = TurnScan(s)
    drive(scan, [NEAR] * 8 + [FAR] * 6)  # flipped: ended on the right
    assert scan.turns == [-1]
    again = drive(scan, [NEAR] * 2)
    assert again == [-1, -1]  # hysteresis: not back to left
    late = TurnScan(TurnSenseConfig(enabled=True, scan_steps=3, keep_steps=2,
                                    max_margin_steps=2))
    drive(late, [NEAR] * 8 + [FAR] * 10)
    assert drive(late, [NEAR]) == [1]  # long after: the first side again


def test_the_memory_recalls_the_side_the_stage_writes():
    memory = GaitMemory.from_config(load_config(IRREGULAR))
    codec = memory.codec
    for pose, side, expect in (("F4", 1, "T1"), ("F2", -1, "T1R"), ("T2", -1, "T3R"),
                               ("T3R", 1, "T2"), ("F2", 1, "F2"), ("F4", -1, "F4")):
        cue = memory.cue_of(memory.patterns.index(pose))
        cue[codec.distance.slice] = codec.encode_distance(NEAR)
        cue[codec.side.slice] = codec.side_code(side, cue[codec.current_angles.slice])
        done = memory.recall(cue)
        assert memory.pattern_name(done.nearest) == expect, (pose, side)
        assert done.next_similarity == 1.0, (pose, side, done.next_similarity)
    # through the stage: a near reading at the F4 pose starts a left turn (the first side)
    angles = start_joint_angles("F4", memory.gaits, codec)[None]
    memory.reset(1)
    done = memory.complete_batch(angles, np.array([[True, False, True, False, True, False]]),
                                 np.array([NEAR]))
    assert memory.gait_name(int(done.nearest[0])) == "turn_left"


def _box_world(side: float):
    config = load_config(IRREGULAR)
    frame = PathFrame.of(config.start)
    box = frame.box(0.62, side * 0.3, 0.2, 0.9, 0.0)
    return with_overrides(config, {"world.obstacles": [box.model_dump()]})


@pytest.mark.parametrize(("side", "turn"), [(1.0, -1), (-1.0, 1)])
def test_a_box_to_the_left_turns_right_and_its_mirror_left(side, turn):
    config = _box_world(side)
    memory = GaitMemory.from_config(config)
    specs = [EpisodeSpec(seed=(0, 1), joint_angles=start_joint_angles("F1", config.gaits,
                                                                      memory.codec))]
    run = run_episodes(config, specs, memory, steps=55)
    stage = next(s for s in memory.stages if isinstance(s, TurnSense))
    assert stage.scans[0].turns[:1] == [turn]
    assert not run.world.collided[0] and not run.world.fell[0]


def test_placements_are_seeded_and_cover_the_kinds():
    config = load_config(IRREGULAR)
    kinds = {placement(config, s).kind for s in range(8)}
    assert kinds == {"left", "right", "centred", "two"}
    a, b = placement(config, 5), placement(config, 5)
    assert a == b and abs(a.heading_offset_deg) <= 30
    assert all(abs(((bx.yaw_deg - config.start.heading_deg - a.heading_offset_deg * 0) + 180)
                   % 360 - 180) <= 45 for bx in a.boxes)


def test_a_sweep_looks_both_ways_and_turns_away_from_what_it_saw():
    s = TurnSenseConfig(enabled=True, sweep_every=4, sweep_steps=2, max_margin_steps=30)
    assert drive(TurnScan(s), [FAR] * 9) == [1, 1, -1, -1, -1, -1, 1, 1, 0]  # at the start
    scan = TurnScan(s, walked=0)
    sides = drive(scan, [FAR] * 12)
    assert sides[:3] == [0, 0, 0]  # walking ...
    assert sides[3:11] == [1, 1, -1, -1, -1, -1, 1, 1]  # ... then 2 left, 4 right, 2 back
    assert scan.sweeps == 1 and sides[11] == 0
    # a box seen at 0.5 m while the beam looks left (nothing to the right): turn right
    scan = TurnScan(s, walked=0)
    sides = drive(scan, [FAR] * 4 + [0.5] + [FAR] * 12)
    assert sides[3:11] == [1, 1, -1, -1, -1, -1, 1, 1]
    margin = scan.margin_steps(0.5)
    assert margin == 4 and sides[11:11 + margin] == [-1] * margin and scan.turns == [-1]
    # a near reading while the beam looks right: the turn goes left at once, no flip
    scan = TurnScan(s, walked=0)
    sides = drive(scan, [FAR] * 8 + [NEAR] * 10 + [FAR] * 30)
    assert sides[3:8] == [1, 1, -1, -1, -1]  # the beam looks right at the 9th reading
    assert set(sides[8:18]) == {1} and scan.turns == [1]


def test_a_sweep_can_wait_for_the_beam_to_see_something():
    s = TurnSenseConfig(enabled=True, sweep_every=4, sweep_steps=2, sweep_seen_steps=5)
    scan = TurnScan(s)
    assert drive(scan, [FAR] * 20) == [0] * 20 and scan.sweeps == 0  # open ground: never
    sides = drive(scan, [0.7] + [FAR] * 9)  # something in the window (not near) ...
    assert sides[:8] == [1, 1, -1, -1, -1, -1, 1, 1] and scan.sweeps == 1  # ... look around
