"""The scripts behind the docs' tables are thin wrappers: each prints what its library module
(hexgait.study.experiments) gives for the same arguments; and the statements
docs/analysis.md makes about those numbers, checked on reduced sizes. The library itself is
tested in tests/test_analysis_tables.py."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from hexgait.config import examples_dir, load_config
from hexgait.study.experiments import (
    baseline_tuning,
    fault_phase,
    gait_speeds,
    memory_recall,
    rough_gaits,
    switch_sequence,
    terrain_table,
)

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"analysis_{name}", SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _run(module, argv, capsys, as_json=True):
    assert module.main([*argv, "--json"] if as_json else argv) == 0
    out = capsys.readouterr().out
    return json.loads(out) if as_json else out


def _plain(data):
    """What the script's JSON gives back for library data (tuples become lists)."""
    return json.loads(json.dumps(data))


# ---------------------------------------------------------------------------------------------
# Each script prints its library's result


@pytest.fixture(scope="module")
def part_a(config):
    return fault_phase.fault_phase_report(config, seeds=0)


def test_fault_phase_script_is_the_library(part_a, capsys):
    module = _load("fault_phase_table")
    assert _run(module, ["--seeds", "0"], capsys) == _plain(part_a)
    assert _run(module, ["--seeds", "0"], capsys, as_json=False) == fault_phase.markdown(part_a)


def test_switch_sequence_script_is_the_library(config, capsys):
    data = _run(_load("switch_sequence"), ["--seeds", "0"], capsys)
    assert data == _plain(switch_sequence.switch_report(config, seeds=0))


def test_memory_alone_script_is_the_library(config, capsys):
    module = _load("memory_alone_recall")
    argv = ["--cues", "60", "--loop-steps", "4", "--closed-loop-poses", "0", "--seed", "2"]
    expected = memory_recall.memory_recall_report(config, 60, 2, 4, 0)
    assert _run(module, argv, capsys) == _plain(expected)
    assert _run(module, argv, capsys, as_json=False) == memory_recall.markdown(expected)


def test_gait_speeds_script_is_the_library(config, capsys):
    text = _run(_load("gait_speeds"), ["--seconds", "0.6", "--seeds", "0"], capsys,
                as_json=False)
    expected = gait_speeds.markdown({"replays": gait_speeds.gait_replays(config, 0.6),
                                     "basic_motion": []})
    assert text == expected


def test_rough_gait_script_is_the_library(capsys):
    walsh = examples_dir() / "robust" / "walsh63.yaml"
    module = _load("rough_gait_table")
    data = _run(module, [str(walsh), "--terrains", "flat", "--seeds", "1", "--steps", "3"],
                capsys)
    expected = rough_gaits.rough_gait_table(load_config(walsh), "configs/robust/walsh63.yaml",
                                            1, 3, {"flat": rough_gaits.TERRAINS["flat"]})
    assert data == _plain([expected])


def test_tune_script_is_the_library(tmp_path, monkeypatch, capsys):
    base = tmp_path / "tripod.yaml"
    base.write_text("controller:\n  kind: tripod\nsimulation:\n  recall_steps: 8\n")
    monkeypatch.setattr(baseline_tuning, "config_path", lambda kind: base)
    monkeypatch.setitem(baseline_tuning.GRIDS, "tripod", {"turn_below_m": (0.3, 0.35)})
    data = _run(_load("tune_baselines"), ["tripod", "--seeds", "1", "--first-seed", "7"],
                capsys)
    expected = baseline_tuning.tune("tripod", [7], load_config(base))
    assert {k: v for k, v in data.items() if k != "wall_s"} == _plain(
        {k: v for k, v in expected.items() if k != "wall_s"})


def test_render_terrains_table_only_is_the_library(capsys):
    text = _run(_load("render_terrains"), ["--table-only"], capsys, as_json=False)
    assert text == terrain_table.markdown(terrain_table.difficulty_rows())


def test_a_bad_config_is_an_error_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("memory:\n  learning: hebbian-ish\n")
    assert _load("switch_sequence").main([str(bad), "--seeds", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "memory.learning" in err and "Traceback" not in err


# ---------------------------------------------------------------------------------------------
# What docs/analysis.md says about the numbers


def test_two_reversed_touches_f2_f4_never_f3_always(part_a):
    rows = {(r["pattern"], r["k"]): r for r in part_a["subsets"]}
    claim = part_a["claim_two_reversed"]
    assert claim["holds"]
    assert claim["F2_F4_fraction_correct"] == {"F2": 1.0, "F4": 1.0}
    assert claim["F3_fraction_correct"] == 0.0
    names = ("F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4")
    # F3 is the only stored cue that two (or three) reversed touches break
    for k in (2, 3):
        assert [p for p in names if rows[(p, k)]["fraction_correct"] < 1.0] == ["F3"]
    # one reversed touch never changes a recall; six always do
    assert all(rows[(p, 1)]["fraction_correct"] == 1.0 for p in names)
    assert all(rows[(p, 6)]["fraction_correct"] == 0.0 for p in names)
    # which legs are reversed does not matter: one outcome per (cue, k)
    assert all(r["distinct_outcomes"] == 1 for r in part_a["subsets"])
    # "F2 and T1 survive up to 5, T4 up to 4"
    assert {p for p in names if rows[(p, 4)]["fraction_correct"] == 1.0} == {"F2", "T1", "T4"}
    assert {p for p in names if rows[(p, 5)]["fraction_correct"] == 1.0} == {"F2", "T1"}


def test_periodic_even_interval_faults_land_on_f2_f4_and_change_nothing(config):
    loop = fault_phase.closed_loop(config, [2], 1, ["periodic"])
    (cond,) = loop["conditions"]
    assert cond["faults"] == config.simulation.recall_steps // 2  # seed 0: from recall 1
    assert set(cond["phases"]) <= {"F2", "F4", "T1", "T3"}
    assert cond["phases"]["F2"] + cond["phases"]["F4"] == 56  # the doc's F2 28, F4 28
    assert cond["changed"] == 0
    assert cond["mean_deviation_m"] == 0.0


def test_switch_sequence_no_f3_prime_and_the_codes_it_needs(config):
    data = switch_sequence.switch_report(config, seeds=1)
    (episode,) = data["episodes"]
    assert episode["first_switch"] == 19  # docs/simulation.md's seed 0 too
    assert [r["recall"] for r in episode["window"]] == [
        "F4", "F1", "F2", "F3", "T1", "T2", "T3", "T4", "T1"]
    assert episode["window"][4]["sensed_pose"] == "T1"  # the shared pose, near reading
    assert episode["f3_pose_not_stored"] == []
    assert episode["incomplete_recalls"] == 0
    assert data["f3_prime_in_closed_loop"] == 0
    # the memory alone: at the F3 pose a near reading is corrected to the stored F3; only a
    # reading below the second threshold or no reading gives a non-stored recall
    assert data["f3_prime_codes"] == [[1, 1], [0, 0]]
    alone = {(r["pose"], *r["distance_code"]): r for r in data["memory_alone"]}
    assert alone[("F3", 1, -1)]["recall"] == "F3"
    assert alone[("F4", 1, -1)]["recall"] == "T1"
    assert alone[("F1", 1, -1)]["recall"] == "F1'"
    assert alone[("F1", 1, -1)]["next_similarity"] == 1.0


def test_memory_alone_rarely_reaches_a_stored_pattern_the_loop_always(config):
    data = memory_recall.memory_recall_report(config, cues=300, closed_loop_poses=0)
    for key, _ in memory_recall.ROWS:
        assert data[key]["fixed_point"] == 1.0  # the projector's recall always settles
    assert data["a_random_ternary_cue"]["stored_pattern"] < 0.05
    assert 0.05 < data["b_random_angles"]["stored_pattern"] < 0.3
    loop = data["b_ideal_kinematics_loop"]
    assert loop["reach_and_stay"] == 1.0
    assert loop["reach_within"] == 1.0
    assert loop["worst_first_step"] <= 2
