"""Issue 22 targets 2 and 3 (docs/irregular_touch.md): the touch-trust stage of
configs/irregular.yaml on synthetic sequences (a real contact passes, reversed switches
mostly do not, a switch reversed for good is masked), the cue-flip table of the memory alone,
and one short closed loop on steps and on flat ground with faults."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config, with_overrides
from hexgait.gait.memory import GaitMemory
from hexgait.gait.sensors import SensorFaults, TouchFaults
from hexgait.gait.touch_trust import TouchTrust, neutral_cues
from hexgait.names import LEGS
from hexgait.reading import ConfigError
from hexgait.study.experiments import touch_use

IRREGULAR = Path(__file__).resolve().parents[1] / "configs" / "irregular.yaml"


@pytest.fixture(scope="module")
def config():
    return load_config(IRREGULAR)


@pytest.fixture(scope="module")
def memory(config) -> GaitMemory:
    return GaitMemory.from_config(config)


def _poses(config, memory) -> list[np.ndarray]:
    forward = next(g for g in config.gaits if g.name == "forward")
    return [memory.codec.pose_angles({leg: forward.legs[leg][k] for leg in LEGS})
            for k in range(4)]


def _unloaded_rear(t: int, expected: np.ndarray) -> np.ndarray:
    """Flat ground as measured (docs/rough.md): the rear standing foot reads free every
    other recall (R3 at F2, L3 at F4)."""
    touch = expected.copy()
    if t % 2 == 1:
        touch[:, LEGS.index("R3" if t % 4 == 1 else "L3")] = False
    return touch


def _front_stumbles(t: int, expected: np.ndarray) -> np.ndarray:
    """Stairs: the lifted front foot (L1 or R1) touches the riser at every swing."""
    touch = _unloaded_rear(t, expected)
    for leg in ("L1", "R1"):
        i = LEGS.index(leg)
        touch[:, i] |= ~expected[:, i]
    return touch


def _run(config, memory, batch, recalls, sensed, faults=None, seed=0):
    """(passing (T, B), distrusted (T, B, 6)) of the stage over a forward walk."""
    stage = TouchTrust.from_parts(config.sensing.touch, memory.codec)
    stage.reset(batch)
    procs = ([SensorFaults(touch=faults).start(np.random.default_rng([seed, b]))
              for b in range(batch)] if faults else None)
    poses = _poses(config, memory)
    passing, distrusted = [], []
    for t in range(recalls):
        angles = np.repeat(poses[t % 4][None], batch, axis=0)
        touch = sensed(t, stage.expected(angles)[1])
        if procs:
            touch = np.array([p.touch(t, x) for p, x in zip(procs, touch, strict=True)])
        p, _ = stage.step(angles, touch)
        passing.append(p)
        distrusted.append(stage.distrusted.copy())
    return np.array(passing), np.array(distrusted)


def test_flat_ground_never_passes(config, memory):
    passing, distrusted = _run(config, memory, 2, 40, _unloaded_rear)
    assert not passing.any() and not distrusted.any()


def test_a_recurring_contact_passes_and_holds(config, memory):
    # from recall 6 (measured): the noise level starts above noise_above (noise_start) and
    # stairs with an unloaded rear foot read 1.5 disagreements a recall
    passing, _ = _run(config, memory, 2, 40, _front_stumbles)
    assert passing[8:].all() and not passing[:2].any()


def test_two_switches_reversed_at_every_recall_rarely_pass(config, memory):
    # 400 episodes x 40 recalls, legs drawn afresh at every recall: measured 0.1 to 0.25 %
    # (the noise gate); confirming at 2 of 4 recalls instead of 3 of 6: 0.7 %
    every = TouchFaults(2, 1, None, "periodic")
    passing, _ = _run(config, memory, 400, 40, _unloaded_rear, every)
    assert passing.mean() < 0.01
    # at a random third of the recalls the noise level stays low and the reversals look
    # like stairs more often: measured 3.4 % (at 2 of 4: 10 %)
    random3 = TouchFaults(2, 3, None, "random")
    passing, _ = _run(config, memory, 400, 40, _unloaded_rear, random3)
    assert passing.mean() < 0.06


def test_a_switch_reversed_for_good_is_masked(config, memory):
    fixed = TouchFaults(1, 1, ("L1",), "periodic")
    _, distrusted = _run(config, memory, 4, 40, _unloaded_rear, fixed)
    first = [int(np.flatnonzero(distrusted[:, b, 0])[0]) for b in range(4)]
    assert max(first) <= 12  # two and a half cycles
    assert distrusted[12:, :, 0].all() and not distrusted[:, :, 1:].any()
    # a real contact still passes on the five trusted switches (after L2 is masked)
    fixed2 = TouchFaults(1, 1, ("L2",), "periodic")
    passing, distrusted = _run(config, memory, 4, 40, _front_stumbles, fixed2)
    # (measured: masked at recall 10, passing from 18 once the noise level has decayed)
    assert distrusted[-1, :, LEGS.index("L2")].all() and passing[24:].all()


def test_config_bounds():
    base = load_config(IRREGULAR)
    with pytest.raises(ConfigError):
        with_overrides(base, {"sensing.touch.trust_below": 0.9})  # above distrust_above
    with pytest.raises(ConfigError):
        with_overrides(base, {"sensing.touch.confirm_count": 7})  # above confirm_window (6)


def test_cue_flip_table(memory):
    """The memory alone: the touch element changes no recalled next pose (as in walsh63),
    the mismatch segment changes 14 of 16: on at F1, F3 and both turns' T1..T4, off at
    R1..R4 (measured with turn_right in the table; 11 of 12 without it)."""
    table = touch_use.cue_flip_table(memory)["variants"]
    for name in ("touch reversed", "touch 0", "touch +1", "touch -1"):
        assert table[name]["changed"] == 0
    assert table["mismatch off"]["which"] == ["R1", "R2", "R3", "R4"]
    assert table["mismatch on"]["which"] == ["F1", "F3", "T1", "T2", "T3", "T4", "T1R", "T2R",
                                             "T3R", "T4R"]
    assert table["mismatch on"]["changed_gait"] >= 4
    # the neutral cue of a rough pattern is its forward neighbour's: the pose changes
    cue = memory.cue_of(8)
    angles = memory.codec.decode_angles(cue[memory.codec.current_angles.slice])
    blind = memory.recall(neutral_cues(memory.codec, cue[None], angles[None])[0])
    assert memory.gait_name(blind.nearest) != "rough"


def test_closed_loop_steps_and_faulty_flat(config):
    """Stairs at 1.5x the foot clearance without faults: touch changes the recalled pose in
    a tenth of the recalls or more (target 2; measured 0.147 over these 3 seeds with the
    shipped stance_free_max 0); flat ground with 2 switches reversed at every recall: no
    turning, no fall."""
    steps = touch_use.loop_row(config, "irregular", "steps_up_1.5x", "none", seeds=3)
    assert steps["touch_changed"] >= 0.10 and steps["rough_share"] >= 0.10
    flat = touch_use.loop_row(config, "irregular", "flat", "touch2_every", seeds=3)
    assert flat["turn_share"] < 0.05 and flat["falls"] == 0 and flat["success"] == 1.0


def test_more_disagreements_than_two_reversals_can_make_confirm(config, memory):
    """Two switches reversed at every recall: on flat ground (at most one foot really
    disagrees) nothing passes, on stairs (a lifted foot touching while the rear one is
    unloaded: two) a recall with four disagreeing feet confirms alone (strong_count 4; off
    in configs/irregular.yaml, docs/irregular.md "Slopes": a slope makes the same four)."""
    every = TouchFaults(2, 1, None, "periodic")
    strong = with_overrides(config, {"sensing.touch.strong_count": 4})
    passing, _ = _run(strong, memory, 200, 40, _front_stumbles, every)
    off = with_overrides(config, {"sensing.touch.strong_count": 7})
    passing_off, _ = _run(off, memory, 200, 40, _front_stumbles, every)
    # measured: 0.57 of the recalls pass with the rule, 0.002 without (the noise gate
    # closes); flat ground under the same faults: 0.001 either way
    assert passing.mean() > 0.4 and passing_off.mean() < 0.02
    flat, _ = _run(strong, memory, 200, 40, _unloaded_rear, every)
    assert flat.mean() < 0.01


def test_the_counterfactual_does_not_change_the_walk(config):
    from hexgait.gait.sensors import SensorFaults
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    cfg = with_overrides(config, {"world.obstacles": [], **touch_use.TERRAINS["steps_up_1.5x"],
                                  "sensors.touch_faults": touch_use.FAULTS["touch2_every"]})
    faults = SensorFaults.from_config(cfg.sensors)
    specs = [EpisodeSpec(seed=(cfg.seed, s), faults=faults, randomize=True) for s in range(2)]
    plain = run_episodes(cfg, specs, GaitMemory.from_config(cfg), steps=12, nthread=1)
    beside = run_episodes(cfg, specs, touch_use.Counterfactual(GaitMemory.from_config(cfg)),
                          steps=12, nthread=1)
    assert all(np.array_equal(plain.world.path(i), beside.world.path(i)) for i in range(2))


def test_one_switch_reversed_at_every_recall_and_the_across_rule(config, memory):
    """The shipped rule's known weakness (docs/irregular_touch.md): one switch reversed at
    every recall looks like stairs (a lifted foot touching, the standing feet as on flat
    ground), measured 0.59 of the recalls passing on flat ground with stance_free_max 1 and
    0.16 with the shipped 0 (the lone free standing foot no longer passes). stance_free_min 1 (a
    confirmation needs a loaded standing foot free beside it) closes that, measured 0.000,
    but it also rejects stairs whose only free standing foot is the rear one (these
    synthetic ones: 0.000), and in the loop it halves the use of touch on stairs (0.073 of
    the recalls against 0.149), so it is not shipped."""
    one = TouchFaults(1, 1, None, "periodic")
    loose = with_overrides(config, {"sensing.touch.stance_free_max": 1})
    passing, _ = _run(loose, memory, 200, 40, _unloaded_rear, one)
    assert passing.mean() > 0.3
    passing, _ = _run(config, memory, 200, 40, _unloaded_rear, one)
    assert 0.05 < passing.mean() < 0.3
    across = with_overrides(config, {"sensing.touch.stance_free_min": 1})
    passing, _ = _run(across, memory, 200, 40, _unloaded_rear, one)
    assert passing.mean() < 0.01
