"""The grid engine (hexgait.study.engine) and `hexgait benchmark`: rows that do not depend on
the chunking, the cost of transport, resuming an interrupted run, the quick suite end to end
through the CLI, and one-line errors for bad suites."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.config import default_config
from hexgait.reading import ConfigError
from hexgait.runs import COMPLETED, INCOMPLETE, read_manifest
from hexgait.study.engine.plan import plan_chunks
from hexgait.study.experiments import benchmark as bench
from hexgait.study.experiments.metrics import METRIC_FIELDS, run_chunk
from hexgait.study.experiments.registry import check_run

OPEN = {"world.obstacles": [], "simulation.recall_steps": 6}
FAULTS = {"sensors.touch_faults.reversed": 2, "sensors.touch_faults.model": "periodic",
          "sensors.touch_faults.interval_steps": 1}
POINTS = [OPEN, {**OPEN, **FAULTS}, {**OPEN, "controller.kind": "tripod"}]


@pytest.fixture(scope="module")
def chunked():
    """The same 3 points x 3 seeds run one episode a chunk and one point a chunk."""
    base = default_config()
    single = plan_chunks(base, POINTS, 3, 1)
    whole = plan_chunks(base, POINTS, 3, 3)
    return ([r for c in single for r in run_chunk(c).rows],
            [r for c in whole for r in run_chunk(c).rows],
            single, whole)


def test_rows_do_not_depend_on_the_chunking(chunked):
    single, whole, single_chunks, whole_chunks = chunked
    assert len(single_chunks) == 9 and len(whole_chunks) == 3
    assert len(single) == len(whole) == 9
    assert single == whole  # every metric, to the last digit
    assert [(r["point"], r["seed"]) for r in whole] == [(p, s) for p in range(3)
                                                        for s in range(3)]
    assert list(whole[0]) == [*METRIC_FIELDS, "recalls_forward", "recalls_turn_left"]
    # a point with touch faults is measured against its own seeds' fault-free runs
    assert all(r["deviation_m"] is None for r in whole if r["point"] != 1)
    faulty = [r["deviation_m"] for r in whole if r["point"] == 1]
    assert all(d is not None and d >= 0 for d in faulty)
    # the memory reports its similarity, a baseline none
    assert all(r["mean_similarity"] is not None for r in whole if r["point"] == 0)
    assert all(r["mean_similarity"] is None for r in whole if r["point"] == 2)
    for r in whole:
        assert math.isclose(r["recalls_forward"] + r["recalls_turn_left"], 1.0, abs_tol=1e-5)
        assert r["episode_s"] == pytest.approx(6 * 0.3)


def test_the_cost_of_transport_of_a_walk_is_positive_and_finite(chunked):
    from hexgait.sim.model import build_model

    model = build_model(default_config())
    weight = model.body_subtreemass[model.body("torso").id] * 9.81  # N, the robot's weight
    _single, whole, _s, _w = chunked
    for r in whole:
        assert r["progress_m"] > 0.05 and r["fell"] == 0  # they walked
        cot = r["cost_of_transport"]
        assert cot is not None and math.isfinite(cot) and 0.1 < cot < 100, r
        assert r["work_j"] > 0
        # CoT = work / (m g progress), from the row's own columns and the model's mass
        assert r["work_j"] / (cot * r["progress_m"]) == pytest.approx(weight, rel=1e-3)


def test_a_bad_grid_point_is_one_line_before_anything_runs():
    with pytest.raises(ConfigError) as info:
        plan_chunks(default_config(), [OPEN, {"world.terrain.kindd": "flat"}], 2, 1)
    (line,) = info.value.problems
    assert line.startswith("grid: point 1: world.terrain.kindd: no such config key")


# -- the benchmark ------------------------------------------------------------------------------

TINY = {"name": "tiny", "seeds": 3, "chunk_size": 1, "duration_s": 0.6,
        "base": {"world.obstacles": [], "experiments.grid.goal_m": 0.02},
        "controllers": {"associatron": {}}, "terrains": {"flat": {}},
        "faults": {"none": {}, "touch2": FAULTS}}


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_an_interrupted_benchmark_resumes_from_its_finished_chunks(tmp_path):
    suite = bench.parse_suite(TINY, "tiny.yaml")
    straight = bench.run_benchmark(suite, tmp_path / "straight", echo=lambda _s: None)

    def stop_after(k):
        def executor(chunks, fn):
            for i, chunk in enumerate(chunks):
                if i == k:
                    raise KeyboardInterrupt
                yield chunk, fn(chunk)
        return executor

    with pytest.raises(KeyboardInterrupt):
        bench.run_benchmark(suite, tmp_path / "cut", executor=stop_after(2), echo=lambda _s: None)
    (run_dir,) = (tmp_path / "cut").iterdir()
    manifest = read_manifest(run_dir)
    assert manifest["status"] == INCOMPLETE
    assert sorted(c["id"] for c in manifest["engine"]["chunks"]) == [0, 1]
    assert len(_csv(run_dir / bench.DATA_FILE)) == 2
    # interrupted between the two writes: a row of chunk 2 on disk, the chunk never recorded
    # as finished; then a torn line
    lines = (straight / bench.DATA_FILE).read_text().splitlines()
    (row,) = [line for line in lines[1:] if line.split(",")[3] == "2"]
    with open(run_dir / bench.DATA_FILE, "a") as handle:
        handle.write(row + "\n" + row[:20])
    ran: list[int] = []

    def counting(chunks, fn):
        for chunk in chunks:
            ran.append(chunk.id)
            yield chunk, fn(chunk)

    notes: list[str] = []
    bench.run_benchmark(suite, resume=run_dir, executor=counting, echo=notes.append)
    assert ran == [2, 3, 4, 5]  # the finished chunks are not run again
    assert any("after the last finished chunk (an unfinished chunk) dropped" in n
               for n in notes), notes
    assert read_manifest(run_dir)["status"] == COMPLETED
    key = lambda r: (r["point"], r["seed"])  # noqa: E731
    assert sorted(_csv(run_dir / bench.DATA_FILE), key=key) == sorted(
        _csv(straight / bench.DATA_FILE), key=key)
    assert _csv(run_dir / bench.CELLS_FILE) == _csv(straight / bench.CELLS_FILE)
    assert check_run(run_dir)[0] == 0
    # another suite cannot finish this run
    with pytest.raises(ValueError, match="the suite differs"):
        bench.run_benchmark(bench.parse_suite({**TINY, "seeds": 4}, "tiny.yaml"),
                            resume=run_dir, echo=lambda _s: None)


def test_the_quick_benchmark_end_to_end_through_the_cli(tmp_path):
    result = CliRunner().invoke(app, ["benchmark", "--quick", "--out", str(tmp_path),
                                      "--quiet"])
    assert result.exit_code == 0, result.output
    (run_dir,) = tmp_path.iterdir()
    suite = bench.quick_suite(bench.load_suite())
    cells = len(suite.controllers) * len(suite.terrains) * len(suite.faults)
    episodes = _csv(run_dir / bench.DATA_FILE)
    assert len(episodes) == cells * suite.seeds
    assert list(episodes[0]) == ["controller", "terrain", "fault", "chunk", *METRIC_FIELDS,
                                 "recalls_forward", "recalls_turn_left"]
    goal = float(episodes[0]["goal_m"])
    assert goal == suite.base["experiments.grid.goal_m"]
    for r in episodes:
        success = r["success"] == "1"
        if float(r["progress_m"]) >= goal and r["fell"] == "0":
            assert success  # ended past the goal, standing: a success
        if success:
            assert 0 <= float(r["time_to_goal_s"]) <= float(r["episode_s"])
    table = _csv(run_dir / bench.CELLS_FILE)
    assert len(table) == cells and all(int(c["n"]) == suite.seeds for c in table)
    for c in table:
        sel = [r for r in episodes if (r["controller"], r["terrain"], r["fault"])
               == (c["controller"], c["terrain"], c["fault"])]
        assert int(c["successes"]) == sum(r["success"] == "1" for r in sel)
        mean = sum(float(r["progress_m"]) for r in sel) / len(sel)
        assert float(c["progress_mean_m"]) == pytest.approx(mean, abs=1e-4)
        assert float(c["progress_ci_low_m"]) <= mean <= float(c["progress_ci_high_m"])
        assert 0 <= float(c["success_ci_low"]) <= float(c["success_rate"]) \
            <= float(c["success_ci_high"]) <= 1
    report = (run_dir / bench.REPORT_FILE).read_text()
    # written; --quiet prints where, not the report itself (tests/test_progress.py)
    assert f"report: {run_dir / bench.REPORT_FILE}" in result.output
    assert report not in result.output
    for c in table:
        assert (f"| {c['controller']} | {c['terrain']} | {c['fault']} | {suite.seeds} | "
                f"{100 * float(c['success_rate']):.0f} [") in report
    assert "## Highest level passed" in report
    assert "| steps_up | associatron | none |" in report
    # whether the ladder spans the controllers is said per fault condition, as the table is
    verdicts = read_manifest(run_dir)["ladders"]
    for fault in suite.faults:
        names = [v["levels"] for v in verdicts if v["fault"] == fault and v["spans"]]
        assert f"{fault}: {', '.join(names) or 'none'}" in report
    assert "## Which gait the Associatron recalled where" in report
    for stem in ("benchmark_success", "benchmark_progress", "benchmark_paired_success",
                 "benchmark_paired_progress", *(f"pareto/{t}" for t in suite.terrains)):
        assert (run_dir / f"{stem}.png").stat().st_size > 1000
    # the paired columns, recomputed seed by seed from the episodes
    ref = {(r["terrain"], r["fault"], r["seed"]): r for r in episodes
           if r["controller"] == suite.reference}
    separated = 0
    for c in table:
        if c["controller"] == suite.reference:
            assert c["pairs"] == "" and c["separated"] == ""
            continue
        sel = [r for r in episodes if (r["controller"], r["terrain"], r["fault"])
               == (c["controller"], c["terrain"], c["fault"])]
        pairs = [(r, ref[(r["terrain"], r["fault"], r["seed"])]) for r in sel]
        assert int(c["pairs"]) == len(pairs) == suite.seeds
        diff = sum(int(a["success"]) - int(b["success"]) for a, b in pairs) / len(pairs)
        assert float(c["success_diff"]) == pytest.approx(diff, abs=1e-4)
        moved = sum(float(a["progress_m"]) - float(b["progress_m"]) for a, b in pairs)
        assert float(c["progress_diff_m"]) == pytest.approx(moved / len(pairs), abs=1e-4)
        assert float(c["progress_diff_ci_low_m"]) <= float(c["progress_diff_m"]) \
            <= float(c["progress_diff_ci_high_m"])
        excludes = (float(c["progress_diff_ci_low_m"]) > 0 or float(c["progress_diff_ci_high_m"])
                    < 0 or float(c["success_diff_ci_low"]) > 0
                    or float(c["success_diff_ci_high"]) < 0)
        assert int(c["separated"]) == excludes
        separated += excludes
    # --quick keeps a cell where two controllers differ beyond their paired intervals, so a
    # change of ranking shows in CI
    assert separated >= 1
    assert f"{separated} of " in report
    manifest = read_manifest(run_dir)
    assert manifest["command"] == "benchmark" and manifest["status"] == COMPLETED
    assert manifest["suite"]["name"] == "default-quick"
    assert check_run(run_dir)[0] == 0
    again = CliRunner().invoke(app, ["benchmark", "--resume", str(run_dir), "--quiet"])
    assert again.exit_code == 0 and "already complete" in again.output
    other = CliRunner().invoke(app, ["benchmark", "--quick", "--seeds", "3", "--resume",
                                     str(run_dir), "--quiet"])
    assert other.exit_code == 2 and other.output.count("\n") == 1
    assert other.output.startswith(f"error: --resume {run_dir}: the suite differs")


def test_the_default_suite_is_the_documented_grid():
    from hexgait.sim.anchors import anchors

    suite = bench.load_suite()
    plan = bench.plan_suite(suite)
    assert list(suite.controllers) == ["associatron", "walsh63", "walsh_high", "tripod",
                                       "tripod_high", "cpg"]
    assert suite.reference == "tripod"
    assert set(suite.levels) == {"steps_up", "blocks", "gapped", "heightfield", "slope"}
    worlds = ["flat", "mixed", "obstacle_field", "corridor"]
    assert list(suite.terrains)[:4] == worlds
    assert len(suite.terrains) == len(worlds) + sum(len(v) for v in suite.levels.values())
    assert len(plan.points) == 6 * len(suite.terrains) * 2
    # every ladder level is its multiple of the anchor measured on the model
    measured = anchors().as_dict()
    for ladder, info in suite.ladder_levels.items():
        for name, level in info["levels"].items():
            assert suite.terrains[name][info["key"]] == pytest.approx(
                level["level"] * measured[info["anchor"]], abs=1e-5)
        assert list(info["levels"]) == suite.levels[ladder]
    # the stair's top rise is past what the lift joint can clear at all
    top = suite.levels["steps_up"][-1]
    assert suite.ladder_levels["steps_up"]["levels"][top]["value"] > measured["max_clearance_m"]
    # one time limit for every controller, whatever its control period
    from hexgait.config import with_overrides

    phases = {}
    for lab, point in zip(plan.labels, plan.points, strict=True):
        if lab["terrain"] == "flat" and lab["fault"] == "none":
            sim = with_overrides(plan.base, point).simulation
            phases[lab["controller"]] = sim.phase_s
            assert sim.recall_steps * sim.phase_s == pytest.approx(suite.duration_s, abs=1e-9)
    assert phases["associatron"] == 0.3 and phases["cpg"] == 0.05


@pytest.mark.parametrize(("change", "names"), [
    ({"seedz": 3}, ["seedz", "not a suite key"]),
    ({"terrains": {}}, ["terrains", "non-empty mapping"]),
    ({"terrains": {"flat": {"world.terrain.kindd": "flat"}}},
     ["terrains.flat", "world.terrain.kindd", "no such config key"]),
    ({"terrains": {"rough": {"world.terrain.difficulty": 2}}},
     ["terrains.rough", "world.terrain.difficulty", "less than or equal to 1"]),
    ({"seeds": -1}, ["seeds", "1..10000", "-1"]),
    ({"levels": {"heightfield": ["nowhere"]}}, ["levels.heightfield", "nowhere"]),
    ({"faults": {"f": {"sensors.touch_faults.reversed": 9}}},
     ["faults.f", "sensors.touch_faults.reversed"]),
    (["a list"], ["mapping"]),
])
def test_a_bad_suite_file_is_one_line(tmp_path, change, names):
    import yaml

    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump({**TINY, **change} if isinstance(change, dict) else change))
    result = CliRunner().invoke(app, ["benchmark", str(path), "--out", str(tmp_path / "r")])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}"), result.output
    for name in names:
        assert name in lines[0], lines[0]
    assert not (tmp_path / "r").exists()


LADDER = {"terrain": {"world.terrain.kind": "steps"}, "key": "world.terrain.rise_m",
          "anchor": "clearance_m", "levels": [0.5, 2]}


def test_a_ladder_expands_to_anchored_levels_and_a_controller_file_to_its_sections():
    from hexgait.config import load_config
    from hexgait.sim.anchors import anchors

    walsh = Path(__file__).parents[1] / "configs" / "robust" / "walsh63.yaml"
    suite = bench.parse_suite({**TINY, "ladders": {"stair": LADDER}, "reference": "memory63",
                               "controllers": {"associatron": {},
                                               "memory63": {"config_file": str(walsh)}}},
                              "tiny.yaml")
    clearance = anchors().clearance_m
    assert list(suite.terrains) == ["flat", "stair_0.5x", "stair_2x"]
    assert suite.terrains["stair_2x"] == {"world.terrain.kind": "steps",
                                          "world.terrain.rise_m": round(2 * clearance, 5)}
    assert suite.levels == {"stair": ["stair_0.5x", "stair_2x"]}
    assert suite.ladder_levels["stair"]["anchor_value"] == round(clearance, 5)
    assert suite.reference == "memory63"
    assert suite.controller_files == {"memory63": str(walsh)}
    assert suite.controllers["memory63"] == {
        "layout": load_config(walsh).model_dump(mode="json")["layout"]}
    # the manifest's copy is plain overrides: it parses to the same suite without the files
    again = bench.parse_suite(json.loads(json.dumps(suite.as_json())), "manifest")
    assert again.as_json() == suite.as_json()


@pytest.mark.parametrize(("change", "names"), [
    ({"ladders": {"stair": {**LADDER, "anchor": "knee"}}}, ["ladders.stair.anchor", "knee",
                                                             "clearance_m"]),
    ({"ladders": {"stair": {**LADDER, "levels": [2, 1]}}}, ["ladders.stair.levels",
                                                            "increasing"]),
    ({"ladders": {"stair": {**LADDER, "key": "world.seed"}}}, ["ladders.stair.key",
                                                               "world.terrain"]),
    ({"ladders": {"stair": {**LADDER, "step": 1}}}, ["ladders.stair.step", "not a ladder key"]),
    ({"ladders": {"flat": {**LADDER, "levels": [1]}}, "terrains": {"flat_1x": {}}},
     ["terrains.flat_1x", "ladder level"]),
    ({"controllers": {"a": {"config_file": "nowhere.yaml"}}},
     ["controllers.a.config_file", "nowhere.yaml"]),
    ({"reference": "nobody"}, ["reference", "nobody", "associatron"]),
    ({"quick": {"controllers": ["associatron"]}, "reference": "other",
      "controllers": {"associatron": {}, "other": {}}}, ["quick.controllers", "reference"]),
])
def test_a_bad_ladder_file_or_reference_is_one_line(change, names):
    with pytest.raises(ConfigError) as info:
        bench.parse_suite({**TINY, **change}, "tiny.yaml", folder=Path("/nonexistent"))
    (line,) = info.value.problems
    assert line.startswith("tiny.yaml: ")
    for name in names:
        assert name in line, line


def test_the_anchors_are_measured_on_the_model():
    import mujoco
    import numpy as np

    from hexgait.sim.anchors import anchors
    from hexgait.sim.model import model_dir

    a = anchors()
    angles = default_config().layout.angles
    # naive: turn the home foot about the lift joint's axis (Rodrigues) and see how far its
    # centre rises, without the model's kinematics
    m = mujoco.MjModel.from_xml_path(str(model_dir() / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.keyframe("home").id)
    mujoco.mj_kinematics(m, d)
    joint = m.joint("L1_lift").id
    anchor, axis = d.xanchor[joint], d.xaxis[joint]
    foot = d.geom_xpos[m.geom("L1_foot").id] - anchor

    def turned(v, axis, q: float):
        return (v * math.cos(q) + np.cross(axis, v) * math.sin(q)
                + axis * axis.dot(v) * (1 - math.cos(q)))

    def rise(q: float) -> float:
        return float(turned(foot, axis, q)[2] - foot[2])

    swing = m.joint("L1_swing").id
    arm = d.geom_xpos[m.geom("L1_foot").id] - d.xanchor[swing]
    front = turned(arm, d.xaxis[swing], math.radians(angles.swing_front_deg))
    back = turned(arm, d.xaxis[swing], math.radians(angles.swing_back_deg))
    assert a.stride_m == pytest.approx(float(np.hypot(*(front - back)[:2])), abs=1e-6)

    assert a.clearance_m == pytest.approx(rise(math.radians(angles.lift_up_deg)), abs=1e-6)
    assert a.max_clearance_m == pytest.approx(rise(m.jnt_range[joint][1]), abs=1e-6)
    assert a.leg_m == pytest.approx(-foot[2] + m.geom("L1_foot").size[0], abs=1e-6)
    assert a.foot_spacing_m == pytest.approx(0.13, abs=1e-6)
    assert a.friction_cone_deg == pytest.approx(math.degrees(math.atan(1.0)))


def test_the_manifest_records_the_suite_as_run(tmp_path):
    suite = bench.parse_suite({**TINY, "seeds": 1,
                               "faults": {"none": {}}}, "tiny.yaml")
    run_dir = bench.run_benchmark(suite, tmp_path, echo=lambda _s: None)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert bench.parse_suite(manifest["suite"], "m").as_json() == suite.as_json()
    assert bench.resume_suite(run_dir).as_json() == suite.as_json()


def test_levels_and_verdicts_say_where_each_controller_fails_and_whether_a_ladder_spans():
    suite = bench.parse_suite({**TINY, "controllers": {"a": {}, "b": {}},
                               "terrains": {"l1": {}, "l2": {}, "l3": {}},
                               "faults": {"none": {}},
                               "levels": {"ladder": ["l1", "l2", "l3"]}}, "tiny.yaml")
    rates = {("a", "l1"): 1.0, ("a", "l2"): 0.75, ("a", "l3"): 0.0,
             ("b", "l1"): 0.8, ("b", "l2"): 0.9, ("b", "l3"): 0.79}
    cells = [{"controller": c, "terrain": t, "fault": "none", "success_rate": r}
             for (c, t), r in rates.items()]
    levels = bench.level_rows(cells, suite)
    by = {r["controller"]: r for r in levels}
    assert (by["a"]["highest_passed"], by["a"]["first_failed"]) == ("l1", "l2")
    assert (by["b"]["highest_passed"], by["b"]["first_failed"]) == ("l2", "l3")
    assert by["b"]["rates"] == [0.8, 0.9, 0.79] and by["b"]["all_easier_passed"]
    (verdict,) = bench.ladder_verdicts(levels, suite)
    # 0.8 passes (pass_rate is inclusive), 0.79 does not: every controller passes the bottom
    # and none the top
    assert verdict["bottom_passed_by_all"] and verdict["top_defeats_all"] and verdict["spans"]
    cells[2]["success_rate"] = 0.8  # a passes the top: the ladder no longer defeats everyone
    (verdict,) = bench.ladder_verdicts(bench.level_rows(cells, suite), suite)
    assert not verdict["top_defeats_all"] and not verdict["spans"]


def test_without_fault_references_a_faulty_point_costs_one_episode_a_seed():
    from hexgait.config import with_overrides
    from hexgait.study.engine.plan import episodes_per_seed

    faulty = with_overrides(default_config(), {**OPEN, **FAULTS})
    assert episodes_per_seed(faulty) == 2
    alone = with_overrides(faulty, {"experiments.grid.fault_reference": False})
    assert episodes_per_seed(alone) == 1
    (with_twin,) = plan_chunks(default_config(), [{**OPEN, **FAULTS}], 2, 2)
    (without,) = plan_chunks(default_config(), [{**OPEN, **FAULTS,
                                                  "experiments.grid.fault_reference": False}],
                             2, 2)
    twin_rows, rows = run_chunk(with_twin).rows, run_chunk(without).rows
    assert all(r["deviation_m"] is not None for r in twin_rows)
    assert all(r["deviation_m"] is None for r in rows)
    # the faulty episodes themselves do not depend on whether their twins ran beside them
    for a, b in zip(twin_rows, rows, strict=True):
        assert {k: v for k, v in a.items() if k != "deviation_m"} == \
            {k: v for k, v in b.items() if k != "deviation_m"}


def test_terrain_keeps_only_the_named_terrains_and_a_wrong_name_is_one_line(tmp_path):
    suite = bench.only_terrains(bench.load_suite(), ["steps_up_1x", "flat"])
    assert list(suite.terrains) == ["flat", "steps_up_1x"]  # the suite's order
    assert suite.levels == {"steps_up": ["steps_up_1x"]}
    assert list(suite.ladder_levels["steps_up"]["levels"]) == ["steps_up_1x"]
    result = CliRunner().invoke(app, ["benchmark", "--terrain", "moon", "--out",
                                      str(tmp_path / "r")])
    assert result.exit_code == 2
    (line,) = [x for x in result.output.splitlines() if x.strip()]
    assert line.startswith("error: --terrain: 'moon' is not a terrain of ") and "flat" in line
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("option, name, axis", [("--controller", "hal", "controller"),
                                                 ("--fault", "gremlin", "fault")])
def test_controller_and_fault_cut_the_suite_and_a_wrong_name_is_one_line(tmp_path, option,
                                                                         name, axis):
    suite = bench.only_controllers(bench.load_suite(), ["cpg", "walsh63"])
    assert list(suite.controllers) == ["walsh63", "cpg"]  # the suite's order
    assert suite.reference == "walsh63"  # the reference was cut: the first kept one
    assert list(bench.only_faults(bench.load_suite(), ["none"]).faults) == ["none"]
    result = CliRunner().invoke(app, ["benchmark", option, name, "--out", str(tmp_path / "r")])
    assert result.exit_code == 2
    (line,) = [x for x in result.output.splitlines() if x.strip()]
    assert line.startswith(f"error: {option}: {name!r} is not a {axis} of ")
    assert not (tmp_path / "r").exists()
