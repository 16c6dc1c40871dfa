"""Issue 22's benchmark targets (hexgait.study.experiments.targets): a suite run in parts
pairs up by seed; the touch-blind tripod's fault-free episodes stand for its touch-fault
ones, and are the same episodes where both were run; the verdicts on synthetic rows."""

from __future__ import annotations

import json
import math

import pytest

from hexgait.config import with_overrides
from hexgait.study.engine.table import DataError
from hexgait.study.experiments import benchmark as bench
from hexgait.study.experiments import targets as tg

SUITE = {
    "name": "t", "seeds": 4, "first_seed": 500, "chunk_size": 4, "duration_s": 1.5,
    "reference": "tripod", "base": {"world.obstacles": []},
    "controllers": {"walsh_high": {"config_file": "../rough/walsh_high.yaml"},
                    "tripod": {"controller.kind": "tripod", "simulation.phase_s": 0.25}},
    "terrains": {"flat": {"world.terrain.kind": "flat"}},
    "faults": {"none": {}, "touch2_every": {"sensors.touch_faults.reversed": 2,
                                            "sensors.touch_faults.model": "periodic",
                                            "sensors.touch_faults.interval_steps": 1}},
}


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    """The tiny suite in two runs: the tripod, then walsh_high (its mismatch reads touch)."""
    from hexgait.study.experiments.benchmark_suite import default_suite_path

    out = tmp_path_factory.mktemp("runs")
    suite = bench.parse_suite(SUITE, "suite", folder=default_suite_path().parent)
    runs = [bench.run_benchmark(bench.only_controllers(suite, [c]), out, echo=lambda _: None)
            for c in ("tripod", "walsh_high")]
    return suite, runs


def test_a_suite_run_in_parts_reads_back_whole_and_the_tripod_is_touch_blind(parts):
    _, runs = parts
    whole, rows = tg.read_runs(runs)
    assert set(whole.controllers) == {"tripod", "walsh_high"}
    assert sorted({r["seed"] for r in rows}) == [500, 501, 502, 503]  # held out: first_seed
    assert len(rows) == 2 * 2 * 4
    # the tripod reads no touch: its faulty episodes are its fault-free ones, value for value
    assert tg.check_touch_blind(rows, "tripod") == (4, 0)
    # ... while a memory that believes its switches walks otherwise: the check can fail
    compared, differ = tg.check_touch_blind(rows, "walsh_high")
    assert compared == 4 and differ > 0
    with pytest.raises(DataError, match="is in two of the runs"):
        tg.read_runs([runs[0], runs[0]])


def _row(c, t, f, seed, success, cot=4.0, fell=0, **recalls):
    return {"controller": c, "terrain": t, "fault": f, "seed": seed, "success": success,
            "fell": fell, "collided": 0, "cost_of_transport": cot, "progress_m": 0.4,
            "work_j": 1.0, **{f"recalls_{g}": v for g, v in recalls.items()}}


def _ladder_suite():
    data = {**{k: v for k, v in SUITE.items() if k != "terrains"},
            "controllers": {"mem": {}, "a": {}, "b": {}}, "reference": "a",
            "ladders": {"steps_up": {"terrain": {"world.terrain.kind": "steps"},
                                     "key": "world.terrain.rise_m", "anchor": "clearance_m",
                                     "levels": [1, 2, 3]}}}
    return bench.parse_suite(data, "suite")


def test_the_ladder_verdict_compares_with_the_best_blind_controller():
    suite = _ladder_suite()
    names = list(suite.terrains)
    rate = {"mem": [1, 1, 0.5], "a": [1, 0.5, 0], "b": [1, 0.75, 0.75]}
    rows = [_row(c, t, "none", s, int(s < 4 * rate[c][i]))
            for c in rate for i, t in enumerate(names) for s in range(4)]
    (verdict,) = tg.ladder_target(suite, rows, "mem", ["a", "b"])
    assert (verdict["memory"], verdict["best_blind"], verdict["verdict"]) == (
        names[1], names[0], "above")
    rate["b"] = [1, 1, 1]
    rows = [_row(c, t, "none", s, int(s < 4 * rate[c][i]))
            for c in rate for i, t in enumerate(names) for s in range(4)]
    (verdict,) = tg.ladder_target(suite, rows, "mem", ["a", "b"])
    assert verdict["verdict"] == "below" and verdict["best_blind_by"] == ["b"]


def test_the_mixed_course_cost_ratio_is_paired_and_bounded():
    seeds = range(30)
    rows = ([_row("mem", "mixed", "none", s, 1, cot=3.0 + 0.01 * s) for s in seeds]
            + [_row("blind", "mixed", "none", s, 1, cot=4.0 + 0.01 * s) for s in seeds])
    v = tg.mixed_target(rows, "mem", ["blind"])["against"]["blind"]
    assert v["pairs"] == 30 and v["success_diff"] == 0
    assert 0.74 < v["cot_ratio_paired"] < 0.76 and v["cot_separated"] and v["cot_target_met"]
    rows = ([_row("mem", "mixed", "none", s, 1, cot=3.6 + 0.2 * (s % 3)) for s in seeds]
            + [_row("blind", "mixed", "none", s, 1, cot=4.0) for s in seeds])
    v = tg.mixed_target(rows, "mem", ["blind"])["against"]["blind"]
    assert v["cot_ratio_paired"] > 0.85 and not v["cot_target_met"]


def test_fault_cells_below_the_tripod_and_the_open_ground_turning_share():
    suite = bench.parse_suite({**SUITE, "terrains": {"flat": {}, "steps": {}},
                               "controllers": {"mem": {}, "tripod": {}}}, "suite")
    rows = [_row("tripod", t, "none", s, 1) for t in ("flat", "steps") for s in range(10)]
    rows += [_row("mem", "flat", "touch2_every", s, 1, turn_left=0.02, forward=0.98)
             for s in range(10)]
    rows += [_row("mem", "steps", "touch2_every", s, int(s < 7), fell=int(s == 9))
             for s in range(10)]
    rows = tg.fill_touch_blind(rows, ["tripod"], list(suite.faults))
    assert {r.get("from_fault") for r in rows if r["fault"] == "touch2_every"
            and r["controller"] == "tripod"} == {"none"}
    f = tg.fault_target(suite, rows, "mem", "tripod", frozenset({"turn_left"}))
    assert [(r["terrain"], r["memory"], r["tripod"]) for r in f["below"]] == [
        ("steps", 0.7, 1.0)]
    assert math.isclose(f["turning_share"]["touch2_every"], 0.02) and f["falls"] == 1


def test_a_fault_free_point_stays_fault_free_after_a_faulty_one_wrote_into_its_section():
    """A controller from a config file carries whole sections (configs/irregular.yaml has
    `sensors`); a fault's dotted keys (sensors.touch_faults.*) laid over it must not write
    into the suite's copy, or every later fault-free point inherits the faults (measured:
    irregular's fault-free slope cell walked with a random third of reversals)."""
    from hexgait.study.experiments.benchmark_suite import default_suite_path

    suite = bench.parse_suite({**SUITE, "controllers": {"irregular": {
        "config_file": "../irregular.yaml"}}, "reference": "irregular"}, "suite",
        folder=default_suite_path().parent)
    assert "sensors" in suite.controllers["irregular"]
    before = json.dumps(suite.controllers, sort_keys=True)
    plan = bench.plan_suite(suite)
    assert json.dumps(suite.controllers, sort_keys=True) == before
    faults = [with_overrides(plan.base, p).sensors.touch_faults.reversed for p in plan.points]
    assert faults == [0, 2]


def test_the_flat_ground_bound_is_the_paired_cost_ratio():
    rows = ([_row("g", "flat", "none", s, 1, cot=3.0) for s in range(5)]
            + [_row("g", "mixed", "none", s, 1, cot=3.0 / (0.9 + 0.01 * (s - 2)))
               for s in range(5)])
    b = tg.flat_bound(rows, "g")
    assert b["pairs"] == 5 and 0.89 < b["ratio"] < 0.91 and b["ci_low"] < 0.9 < b["ci_high"]


def test_the_targets_script_prints_its_tables_from_runs_in_parts(parts, capsys):
    import runpy
    from pathlib import Path

    _, runs = parts
    script = Path(__file__).resolve().parents[1] / "scripts" / "irregular_targets.py"
    main = runpy.run_path(str(script))["main"]
    code = main([str(r) for r in runs] + ["--memory", "walsh_high", "--blind", "tripod",
                                          "--touch-blind", "tripod"])
    out = capsys.readouterr().out
    assert code == 0
    assert "tripod 0 of 4" in out  # the tripod's 4 faulty episodes, compared
    assert "| flat | touch2_every |" in out and "cells below the tripod:" in out
    assert main([str(runs[0]), str(runs[0])]) == 2  # a cell and seed in two runs: one line
    assert "is in two of the runs" in capsys.readouterr().err
