"""The analysis scripts of docs/analysis.md run, on reduced sizes, and give the numbers the doc
states where they are exact."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.gait.analysis import kinematic_walk
from hexgait.gait.patterns import RobotState

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"analysis_{name}", SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _run(module, argv, capsys) -> dict:
    assert module.main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def fault_table():
    return _load("fault_phase_table")


def test_subset_table_two_reversed_touches_f2_f4_never_f3_always(fault_table, capsys):
    data = _run(fault_table, ["--seeds", "0"], capsys)
    rows = {(r["pattern"], r["k"]): r for r in data["subsets"]}
    assert len(rows) == 8 * 6
    claim = data["claim_two_reversed"]
    assert claim["holds"]
    assert claim["F2_F4_fraction_correct"] == {"F2": 1.0, "F4": 1.0}
    assert claim["F3_fraction_correct"] == 0.0
    # F3 is the only stored cue that two (or three) reversed touches break
    for k in (2, 3):
        assert [p for p in ("F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4")
                if rows[(p, k)]["fraction_correct"] < 1.0] == ["F3"]
    # one reversed touch never changes a recall; six always do
    assert all(rows[(p, 1)]["fraction_correct"] == 1.0 for p, _ in rows)
    assert all(rows[(p, 6)]["fraction_correct"] == 0.0 for p, _ in rows)
    # which legs are reversed does not matter: one outcome per (cue, k)
    assert all(r["distinct_outcomes"] == 1 for r in data["subsets"])
    assert all(r["fraction_correct"] in (0.0, 1.0) for r in data["subsets"])
    # k = 4, 5: the cues that survive
    assert {p for p, k in rows if k == 4 and rows[(p, k)]["fraction_correct"] == 1.0} == {
        "F2", "T1", "T4"}
    assert {p for p, k in rows if k == 5 and rows[(p, k)]["fraction_correct"] == 1.0} == {
        "F2", "T1"}


def test_periodic_even_interval_faults_land_on_f2_f4_and_change_nothing(fault_table, capsys):
    data = _run(fault_table, ["--seeds", "1", "--intervals", "2", "--models", "periodic"],
                capsys)
    (cond,) = data["closed_loop"]["conditions"]
    assert cond["faults"] == 60
    assert set(cond["phases"]) <= {"F2", "F4", "T1", "T3"}
    assert cond["phases"]["F2"] + cond["phases"]["F4"] == 56
    assert cond["changed"] == 0
    assert cond["mean_deviation_m"] == 0.0


def test_switch_sequence_no_f3_prime_and_the_codes_it_needs(capsys):
    module = _load("switch_sequence")
    data = _run(module, ["--seeds", "1"], capsys)
    (episode,) = data["episodes"]
    assert episode["first_switch"] == 19
    assert [r["recall"] for r in episode["window"]] == [
        "F4", "F1", "F2", "F3", "T1", "T2", "T3", "T4", "T1"]
    assert episode["window"][4]["sensed_pose"] == "T1"  # the shared pose, near reading
    assert episode["f3_pose_not_stored"] == []
    assert episode["incomplete_recalls"] == 0
    assert data["f3_prime_in_closed_loop"] == 0
    # the memory alone: at the F3 pose a near reading is corrected to the stored F3; only a
    # reading below the second threshold or no reading gives a non-stored recall
    assert data["f3_prime_codes"] == [[1, 1], [0, 0]]
    alone = {(r["pose"], r["distance_code"][0], r["distance_code"][1]): r
             for r in data["memory_alone"]}
    assert alone[("F3", 1, -1)]["recall"] == "F3"
    assert alone[("F4", 1, -1)]["recall"] == "T1"
    assert alone[("F1", 1, -1)]["recall"] == "F1'"
    assert alone[("F1", 1, -1)]["next_similarity"] == 1.0


def test_memory_alone_rarely_reaches_a_stored_pattern_the_loop_always(capsys):
    module = _load("memory_alone_recall")
    data = _run(module, ["--cues", "300", "--closed-loop-poses", "0"], capsys)
    for key in ("a_random_ternary_cue", "a_star_random_ternary_pattern", "b_random_angles"):
        s = data[key]
        assert s["cues"] == 300
        assert s["fixed_point"] + s["two_cycle"] + s["step_cap"] == pytest.approx(1.0)
        assert s["fixed_point"] == 1.0  # the projector's recall always settles
    assert data["a_random_ternary_cue"]["stored_pattern"] < 0.05
    assert 0.05 < data["b_random_angles"]["stored_pattern"] < 0.3
    loop = data["b_ideal_kinematics_loop"]
    assert loop["reach_and_stay"] == 1.0
    assert loop["reach_within"] == 1.0
    assert loop["worst_first_step"] <= 2


def test_batched_kinematic_loop_is_the_library_walk(memory):
    module = _load("memory_alone_recall")
    rng = np.random.default_rng(5)
    angles = rng.uniform(-0.6, 0.7, size=(6, 12))
    touch = module.consistent_touch(memory, angles)
    batched = module.kinematic_loop(memory, angles, touch, 0.8, 8)
    for i in range(len(angles)):
        walk = kinematic_walk(memory, RobotState(angles[i], touch[i], 0.8), [0.8] * 8)
        assert batched[i].tolist() == [c.similarity for c in walk]
