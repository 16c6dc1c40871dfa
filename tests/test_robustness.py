"""Issue 12: the robust layout configs/robust/walsh63.yaml (docs/robustness.md) pinned by its
memory-alone properties, and the touch `groups` coding it uses. Memory only: fast."""

from __future__ import annotations

import dataclasses
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import _default_mapping, _merge, config_from_mapping, load_config
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.reading import ConfigError

ROOT = Path(__file__).resolve().parents[1]
WALSH63 = ROOT / "configs" / "robust" / "walsh63.yaml"
VOTE24 = ROOT / "configs" / "robust" / "vote24.yaml"
VOTE = {"L1": 1, "R2": 1, "L3": 1, "R1": -1, "L2": -1, "R3": -1}


@pytest.fixture(scope="module")
def walsh63() -> GaitMemory:
    return GaitMemory.from_config(load_config(WALSH63))


def _touch_fault_fraction(memory: GaitMemory, k: int) -> float:
    """Every stored cue as sensed, with every k-subset of touch sensors reversed: the fraction
    that still recalls the stored next angles."""
    seg = memory.codec.next_angles.slice
    ok = total = 0
    for i, gait in enumerate(memory.patterns.gait_of):
        state = analysis.pose_state(memory, i, analysis.gait_distance(memory, gait))
        for subset in itertools.combinations(range(6), k):
            touch = state.touch.copy()
            touch[list(subset)] ^= True
            done = memory.complete_batch(state.angles[None], touch[None],
                                         np.array([state.distance_m]))[0]
            ok += np.array_equal(done.state[seg], memory.patterns.matrix[i, seg])
            total += 1
    return ok / total


def test_walsh63_layout_fixed_points_and_completion(walsh63):
    assert walsh63.size == 63 and walsh63.codec.cue_size == 38
    assert [s.size for s in walsh63.codec.segments] == [25, 1, 12, 25]
    r = analysis.ranks(walsh63)
    assert (r.stored_rank, r.cue_rank) == (8, 8)
    assert all(analysis.fixed_points(walsh63))
    assert all(analysis.completes_exactly(walsh63))


def test_walsh63_noise_table(walsh63):
    rows = analysis.noise_table(walsh63, 2, samples=5000)
    assert [r.cues for r in rows] == [8, 304, 5624]  # every 1- and 2-subset of 38 cue elements
    assert rows[1].next_exact == pytest.approx(290 / 304)  # 0.954 >= 0.95
    assert rows[2].next_exact == pytest.approx(0.9018, abs=5e-5)  # >= 0.80
    assert rows[1].next_exact >= 0.95 and rows[2].next_exact >= 0.80


def test_walsh63_touch_faults_never_change_the_recall(walsh63):
    assert [_touch_fault_fraction(walsh63, k) for k in (2, 4, 6)] == [1.0, 1.0, 1.0]


def test_walsh63_switches_like_the_default(walsh63):
    far, near = 0.80, 0.20
    got = [analysis.switch_recalls(walsh63, i, near if g == "forward" else far)
           for i, g in enumerate(walsh63.patterns.gait_of)]
    assert got == [4, 3, 2, 1, 1, 4, 3, 2]


def test_vote24_is_full_rank_but_keeps_small_basins():
    memory = GaitMemory.from_config(load_config(VOTE24))
    assert memory.size == 24 and all(analysis.completes_exactly(memory))
    rows = analysis.noise_table(memory, 2, samples=5000)
    assert rows[1].next_exact == pytest.approx(97 / 128)  # 0.758: far below 0.95
    assert [_touch_fault_fraction(memory, k) for k in (3, 4)] == [1.0, 0.625]


def test_touch_groups_encode_a_signed_majority():
    memory = GaitMemory.from_config(load_config(WALSH63))
    codec = memory.codec
    a_up = np.array([False, True, False, True, False, True])  # L1 L2 L3 R1 R2 R3: A lifted
    assert codec.encode_touch(a_up).tolist() == [-1]
    assert codec.encode_touch(~a_up).tolist() == [1]
    assert codec.encode_touch(np.ones(6, bool)).tolist() == [0]  # a tie: no information
    assert codec.decode_touch(codec.encode_touch(a_up)).tolist() == a_up.tolist()


def test_default_touch_code_is_unchanged():
    memory = GaitMemory.from_config(load_config(None))
    touch = np.array([True, False, True, True, False, False])
    assert memory.codec.encode_touch(touch).tolist() == [1, -1, 1, 1, -1, -1]
    assert memory.codec.touch.size == 6


def test_groups_only_on_touch():
    data = _merge(_default_mapping(), {"layout": {"segments": [
        {"name": "current_angles", "kind": "angles"},
        {"name": "touch", "kind": "touch"},
        {"name": "distance", "kind": "distance", "thresholds_m": [0.3], "groups": [VOTE]},
        {"name": "next_angles", "kind": "angles", "time": "next"}]}})
    with pytest.raises(ConfigError, match="only a touch segment takes groups"):
        config_from_mapping(data, "test")


def _script(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"robust_{name}", ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_robustness_table_memory_target_and_cliff():
    table = _script("robustness_table")
    got = table.memory_targets(GaitMemory.from_config(load_config(WALSH63)), 5000)
    assert got["pass"] and (got["fixed_points"], got["completed"]) == (8, 8)
    default = table.memory_targets(GaitMemory.from_config(load_config(None)), 5000)
    assert not default["pass"] and round(default["noise_1"], 3) == 0.719
    # the default's measured deviation by k (docs/robustness.md): the k = 3 -> 4 step is a cliff
    ok, share = table.no_cliff([0.0, 0.0, 0.58, 0.58, 1.24, 1.28, 1.28])
    assert not ok and share == pytest.approx(0.66 / 1.28)
    assert table.no_cliff([0.0, 0.1, 0.2, 0.3]) == (True, pytest.approx(1 / 3))


def test_robustness_table_end_to_end_on_the_default(tmp_path):
    """The command docs/robustness.md's rows come from, run as a user runs it (one seed, the
    quick pairs), then --render of its JSON: the default misses targets 1, 3 and 4 as the
    doc says (k = 2 makes little progress, 28 % of open-ground recalls turn at k = 2)."""
    import subprocess

    cmd = [sys.executable, str(ROOT / "scripts" / "robustness_table.py"), "--seeds", "1",
           "--quick", "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=ROOT, timeout=300)
    (result,) = json.loads(out.stdout)
    walk = result["keeps_walking"]
    assert result["size"] == 24 and result["seeds"] == 1
    assert walk["progress"]["k0"] == 1.0 and walk["progress"]["k2"] < 0.7
    assert walk["open_turn_fraction"]["k2"] == pytest.approx(0.283, abs=0.01)
    assert not walk["pass"] and not result["memory"]["pass"]
    assert result["memory"]["noise_1"] == pytest.approx(0.719, abs=0.001)
    assert not result["selects"]["pass"]  # some start pose collides
    saved = tmp_path / "r.json"
    saved.write_text(out.stdout)
    shown = subprocess.run([sys.executable, str(ROOT / "scripts" / "robustness_table.py"),
                            "--render", str(saved)], capture_output=True, text=True,
                           check=True, cwd=ROOT, timeout=60).stdout
    assert "default" in shown and "FAIL" in shown


def _with_recall(memory: GaitMemory, **settings) -> GaitMemory:
    """The memory with other recall settings (the learned matrix does not depend on them)."""
    return dataclasses.replace(memory, settings=memory.settings.model_copy(update=settings))


def test_nearest_recall_is_the_ideal_memory():
    """`memory.recall: nearest` returns the stored pattern whose cue is nearest: every stored
    cue recalls itself, and on the default's code it meets target 4 where the Associatron
    does not (the code allows it; the projector's basins do not, docs/robustness.md)."""
    default = GaitMemory.from_config(load_config(None))
    ideal = _with_recall(default, recall="nearest")
    rows = analysis.noise_table(ideal, 2, samples=5000)
    assert rows[1].next_exact >= 0.95 and rows[2].next_exact >= 0.80
    assert all(analysis.completes_exactly(ideal))
    cues = np.array([ideal.cue_of(i) for i in range(8)], dtype=np.int8)
    done = ideal.recall_batch(cues)
    np.testing.assert_array_equal(done.states, ideal.patterns.matrix)
    assert np.all(done.similarity == 1.0) and np.all(done.steps == 0)
    # a cue nearer T1 than anything else recalls T1 even with 3 flipped elements
    cue = ideal.cue_of(4).copy()
    cue[:3] *= -1
    overlaps = ideal.patterns.matrix[:, :ideal.codec.cue_size] @ cue[:ideal.codec.cue_size]
    assert ideal.recall(cue).nearest == int(np.argmax(overlaps))
    assert analysis.noise_table(default, 2, samples=5000)[1].next_exact < 0.95


def test_clamped_recall_holds_the_sensed_elements():
    default = GaitMemory.from_config(load_config(None))
    clamped = _with_recall(default, recall="clamped")
    assert all(analysis.completes_exactly(clamped))
    cue = clamped.cue_of(2).copy()
    cue[[0, 9]] *= -1  # two wrong sensed elements stay wrong in the recall
    state = clamped.recall(cue).state
    known = cue != 0
    np.testing.assert_array_equal(state[known], cue[known])
    free = GaitMemory.from_config(load_config(None)).recall(cue).state
    assert not np.array_equal(free[known], cue[known])  # the free recall changes them


def test_config_overrides_by_dotted_key():
    from hexgait.config import parse_override, with_overrides

    config = load_config(WALSH63)
    changed = with_overrides(config, dict([parse_override("memory.recall=clamped"),
                                           parse_override("world.obstacles.0.center=[-1, 0]")]))
    assert changed.memory.recall == "clamped" and changed.world.obstacles[0].center == (-1, 0)
    assert changed.layout == config.layout and config.memory.recall == "iterated"
    for text, message in [("memory.recal=x", "memory.recal: no such config key"),
                          ("memory.recall=fast", "memory.recall: Input should be"),
                          ("world.obstacles.5.size=[1, 1]", "world.obstacles.5: expected a list "
                                                            "index 0..0"),
                          ("seed.x=1", "seed.x: seed is a value"),
                          ("memory.tolerance=[1", "is not a YAML value"), ("novalue", "KEY=VALUE")]:
        with pytest.raises(ConfigError, match=message):
            with_overrides(config, dict([parse_override(text)]))


def test_robustness_table_start_poses_only_and_bad_options():
    """`--targets 3 --set memory.recall=nearest`: the ideal memory's start-pose row (target
    3 only); a bad --set or --targets is one error line and exit 2."""
    import subprocess

    script = str(ROOT / "scripts" / "robustness_table.py")
    out = subprocess.run([sys.executable, script, "--seeds", "1", "--targets", "3", "--json",
                          "--set", "memory.recall=nearest"], capture_output=True, text=True,
                         check=True, cwd=ROOT, timeout=300)
    (result,) = json.loads(out.stdout)
    assert "keeps_walking" not in result and result["config"] == "default memory.recall=nearest"
    assert set(result["selects"]["starts"]) == {"home", "F1", "F2", "F3", "F4", "T1", "T2",
                                                "T3", "T4"}
    assert result["selects"]["starts"]["F1"] == {"turned": 1, "collided": 0, "fell": 0}
    assert result["memory"]["pass"]  # the ideal memory meets target 4
    for args, message in [(["--set", "memory.recal=1"], "memory.recal: no such config key"),
                          (["--targets", "5"], "--targets: '5'")]:
        bad = subprocess.run([sys.executable, script, "--seeds", "1", *args], capture_output=True,
                             text=True, cwd=ROOT, timeout=120)
        assert bad.returncode == 2 and message in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr


def test_stride35_is_walsh63_with_longer_steps(walsh63):
    """configs/robust/walsh63_stride35.yaml changes only the swing set-points: the same
    memory (so every property pinned above holds for it), longer commanded swings."""
    stride = GaitMemory.from_config(load_config(ROOT / "configs" / "robust"
                                                / "walsh63_stride35.yaml"))
    np.testing.assert_array_equal(stride.matrix, walsh63.matrix)
    np.testing.assert_array_equal(stride.patterns.matrix, walsh63.patterns.matrix)
    state = stride.patterns.matrix[0]
    wide = np.degrees(stride.codec.decode_next(state))
    narrow = np.degrees(walsh63.codec.decode_next(state))
    assert np.abs(wide).max() == pytest.approx(35.0) and np.abs(narrow).max() == pytest.approx(25.0)
    swings = np.isclose(np.abs(narrow), 20.0)  # the swing joints at their set-points
    assert swings.sum() == 6 and np.allclose(np.abs(wide[swings]), 35.0)
