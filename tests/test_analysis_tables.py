"""The library behind the docs' analysis tables (hexgait.study.experiments: fault_phase,
switch_sequence, memory_recall, gait_speeds, rough_gaits, baseline_tuning, terrain_table)
on tiny sizes, each number checked against a recount or a recomputation that does not go
through the function under test; and the `rough-gaits` command (`tune-baseline`:
tests/test_tuning.py)."""

from __future__ import annotations

import csv
import itertools
import json
import math
from math import comb

import numpy as np
import pytest
from typer.testing import CliRunner

from hexgait.config import examples_dir, load_config, with_overrides
from hexgait.gait.analysis import completes_exactly, gait_distance, pose_state
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import RobotState
from hexgait.names import JOINTS, LEGS, joint_index
from hexgait.study.experiments import (
    baseline_tuning,
    fault_phase,
    gait_speeds,
    memory_recall,
    rough_gaits,
    switch_sequence,
    terrain_table,
)
from hexgait.study.experiments.sensed_cues import OFF_GAIT, cue_pose

# ---------------------------------------------------------------------------------------------
# fault_phase


def test_subset_table_is_a_recount_of_every_subset_one_recall_at_a_time(memory):
    rows = fault_phase.subset_table(memory)
    names = memory.patterns.names
    assert [(r["pattern"], r["k"]) for r in rows] == [(n, k) for n in names for k in range(1, 7)]
    seg = memory.codec.next_angles.slice
    for r in rows:
        i = names.index(r["pattern"])
        sensed = pose_state(memory, i, gait_distance(memory, memory.patterns.gait_of[i]))
        correct, outcomes = 0, set()
        for subset in itertools.combinations(range(6), r["k"]):
            touch = sensed.touch.copy()
            touch[list(subset)] = ~touch[list(subset)]
            state = memory.complete(RobotState(sensed.angles, touch, sensed.distance_m)).state
            correct += bool(np.array_equal(state[seg], memory.patterns.matrix[i, seg]))
            outcomes.add(state.tobytes())
        assert r["subsets"] == comb(6, r["k"])
        assert r["correct"] == correct
        assert r["fraction_correct"] == correct / r["subsets"]
        assert r["distinct_outcomes"] == len(outcomes)
        wrong = sum(n for _, n in r["wrong_recalls"])
        assert wrong <= r["subsets"] - correct and (wrong > 0) == (correct < r["subsets"])
    claim = fault_phase.claim_two_reversed(rows)
    at2 = {r["pattern"]: r for r in rows if r["k"] == 2}
    assert claim["holds"] == (at2["F2"]["correct"] == at2["F2"]["subsets"]
                              and at2["F4"]["correct"] == at2["F4"]["subsets"]
                              and at2["F3"]["correct"] == 0)


def test_describe_recall_names_a_stored_pattern_only_when_it_is_one(memory):
    stored = memory.patterns.matrix
    for i, name in enumerate(memory.patterns.names):
        assert fault_phase.describe_recall(memory, stored[i]) == name
        mixed = stored[i].copy()
        mixed[memory.codec.next_angles.slice] = 0
        assert fault_phase.describe_recall(memory, mixed).startswith("~")
        assert "incomplete next" in fault_phase.describe_recall(memory, mixed)


@pytest.fixture(scope="module")
def short_config(config):
    """The default config with 20 recalls an episode (the closed loops below)."""
    return with_overrides(config, {"simulation.recall_steps": 20})


@pytest.fixture(scope="module")
def fault_loop(short_config):
    return fault_phase.closed_loop(short_config, [1, 3], 2, ["periodic", "random"])


def test_closed_loop_conditions_are_the_sums_of_their_episodes(fault_loop, short_config):
    steps = short_config.simulation.recall_steps
    conditions = fault_loop["conditions"]
    assert [(c["model"], c["interval"]) for c in conditions] == [
        ("periodic", 1), ("periodic", 3), ("random", 1), ("random", 3)]
    for c in conditions:
        eps = [e for e in fault_loop["episodes"]
               if (e["model"], e["interval"]) == (c["model"], c["interval"])]
        assert [e["seed"] for e in eps] == [0, 1]
        assert c["faults"] == sum(e["faults"] for e in eps) == sum(c["phases"].values())
        assert c["changed"] == sum(e["changed"] for e in eps) == sum(c["changed_at"].values())
        assert c["changed"] <= c["faults"]
        assert set(c["phases"]) <= set(fault_phase.PHASE_COLUMNS)
        assert c["changed_fraction"] == pytest.approx(c["changed"] / c["faults"])
        devs = [e["mean_deviation_m"] for e in eps]
        assert c["mean_deviation_m"] == pytest.approx(np.mean(devs))
        assert c["sd_deviation_m"] == pytest.approx(np.std(devs, ddof=1))
        for e in eps:
            # periodic: every n-th recall from the drawn offset; n = 1: every recall
            if c["model"] == "periodic" or c["interval"] == 1:
                assert e["faults"] == len(range(e["first_fault_step"], steps, c["interval"]))
            assert sum(e["phases"].values()) == e["faults"]


def test_closed_loop_episodes_in_one_batch_are_what_run_episode_gives(short_config):
    """closed_loop runs every condition's episodes in one batch; each is the episode
    `hexgait simulate` runs for the condition's config with `seed` s (docs/analysis.md)."""
    from hexgait.gait.sensors import SensorFaults
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.experiments.simulate import run_episode

    memory = GaitMemory.from_config(short_config)
    faulty = fault_phase.fault_config(short_config, 2, 3, "periodic")
    randomize = short_config.randomization.in_simulate
    specs = [EpisodeSpec(seed=0, faults=SensorFaults.from_config(short_config.sensors),
                         randomize=randomize),
             EpisodeSpec(seed=1, faults=SensorFaults.from_config(faulty.sensors),
                         randomize=randomize)]
    batch = run_episodes(short_config, specs, memory)
    for b, cfg in enumerate((short_config, faulty)):
        alone = run_episode(cfg.model_copy(update={"seed": b}), memory)
        assert np.array_equal(batch.world.path(b), alone.path)


def test_fault_phase_markdown_has_a_row_per_cue_and_condition(memory, fault_loop):
    rows = fault_phase.subset_table(memory)
    data = {"subsets": rows, "claim_two_reversed": fault_phase.claim_two_reversed(rows),
            "closed_loop": fault_loop}
    text = fault_phase.markdown(data)
    for c in fault_loop["conditions"]:
        assert f"| {c['model']} | {c['interval']} | {c['faults']} | " in text
    for name in memory.patterns.names:
        assert sum(line.startswith(f"| {name} | ") for line in text.splitlines()) == 1
    assert fault_phase.markdown({**data, "closed_loop": None}).count("\n## ") == 0


# ---------------------------------------------------------------------------------------------
# switch_sequence


def test_switch_window_agrees_with_the_episode_records(config, memory):
    from hexgait.study.experiments.simulate import run_episode

    config = with_overrides(config, {"simulation.recall_steps": 24})  # seed 0 turns at 19
    e = switch_sequence.episode_window(config, memory, 0, 3, 2)
    records = run_episode(config.model_copy(update={"seed": 0}), memory).records
    turning = {g.name for g in config.gaits} - {"forward"}
    first = next(t for t in range(1, len(records)) if records[t].gait in turning
                 and records[t - 1].gait not in turning)
    assert e["first_switch"] == first
    assert [r["step"] for r in e["window"]] == list(range(first - 3, first + 3))
    assert [r["offset"] for r in e["window"]] == list(range(-3, 3))
    for r in e["window"]:
        rec = records[r["step"]]
        assert (r["pattern"], r["similarity"], r["distance_m"]) == (
            rec.pattern, rec.similarity, rec.distance_m)
        assert (r["recall"] == rec.pattern) == (rec.similarity == 1.0)
        assert (r["cue_vs_stored"] == "–") == (r["sensed_pose"] == OFF_GAIT)
    assert e["not_stored_steps"] == [t for t, r in enumerate(records) if r.similarity < 1.0]
    assert set(e["f3_pose_not_stored"]) <= set(e["not_stored_steps"])


def test_memory_alone_recalls_each_stored_cue_at_its_gait_distance(config, memory):
    rows = switch_sequence.memory_alone(memory)
    labels = [label for label, _ in switch_sequence.DISTANCES]
    assert [(r["pose"], r["distance"]) for r in rows] == [
        (n, label) for n in memory.patterns.names for label in labels]
    exact = completes_exactly(memory)
    for i, name in enumerate(memory.patterns.names):
        d = gait_distance(memory, memory.patterns.gait_of[i])
        label = next(lb for lb, v in switch_sequence.DISTANCES if v == d)
        (row,) = [r for r in rows if (r["pose"], r["distance"]) == (name, label)]
        assert (row["recall"] == name) == exact[i]
    for r in rows:
        assert ("'" in r["recall"]) == (r["similarity"] < 1.0)
        d = dict(switch_sequence.DISTANCES)[r["distance"]]
        assert r["distance_code"] == memory.codec.encode_distance(d).tolist()
    report_codes = [r["distance_code"] for r in rows if r["pose"] == "F3"
                    and r["similarity"] < 1.0]
    assert switch_sequence.switch_report(config, 0)["f3_prime_codes"] == report_codes


def test_cue_pose_tells_the_shared_pose_apart_by_distance(memory):
    for i, name in enumerate(memory.patterns.names):
        assert cue_pose(memory, memory.cue_of(i)) == name
    off = memory.cue_of(0)
    off[memory.codec.current_angles.slice] *= -1
    assert cue_pose(memory, off) == OFF_GAIT


# ---------------------------------------------------------------------------------------------
# memory_recall


def test_summaries_recount_stored_patterns_and_statuses(memory, config):
    data = memory_recall.memory_recall_report(config, cues=200, loop_steps=6,
                                              closed_loop_poses=0)
    stored = memory.patterns.matrix
    rng = np.random.default_rng([0, 0])
    cues = memory_recall.random_cues(memory, 200, rng, whole=False)
    assert (cues[:, memory.codec.next_angles.slice] == 0).all()
    done = memory.recall_batch(cues)
    hits = [next((j for j in range(len(stored)) if np.array_equal(s, stored[j])), None)
            for s in done.states]
    a = data["a_random_ternary_cue"]
    assert a["stored_pattern"] == sum(h is not None for h in hits) / 200
    assert a["stored_by_pattern"] == {n: sum(h == j for h in hits)
                                      for j, n in enumerate(memory.patterns.names)}
    for key, _ in memory_recall.ROWS:
        s = data[key]
        assert s["cues"] == 200
        assert s["fixed_point"] + s["two_cycle"] + s["step_cap"] == pytest.approx(1.0)
        assert sum(s["stored_by_pattern"].values()) == round(s["stored_pattern"] * 200)
    loop = data["b_ideal_kinematics_loop"]
    assert loop["cues"] == 200 and loop["steps"] == 6
    assert 0 <= loop["reach_within"] <= loop["reach_and_stay"] <= 1


def test_first_full_and_loop_summary_against_a_plain_loop():
    rng = np.random.default_rng(3)
    sim = np.where(rng.random((40, 7)) < 0.7, 1.0, 0.5)
    first = memory_recall.first_full(sim)
    for row, f in zip(sim, first, strict=True):
        stays = [t for t in range(7) if all(row[t:] == 1.0)]
        assert f == (stays[0] if stays else -1)
    s = memory_recall.loop_summary(sim, 3)
    reached = [f for f in first if f >= 0]
    assert s["reach_and_stay"] == len(reached) / 40
    assert s["reach_within"] == sum(f <= 3 for f in reached) / 40
    assert s["worst_first_step"] == max(reached)
    assert s["final_stored"] == float(np.mean(sim[:, -1] == 1.0))


def test_consistent_touch_is_lift_below_the_midpoint(memory):
    rng = np.random.default_rng(4)
    angles = rng.uniform(-0.6, 0.7, size=(20, len(JOINTS)))
    touch = memory_recall.consistent_touch(memory, angles)
    a = memory.codec.layout.angles
    mid = math.radians((a.lift_up_deg + a.lift_down_deg) / 2)
    for b in range(20):
        for i, leg in enumerate(LEGS):
            assert touch[b, i] == (angles[b, joint_index(leg, "lift")] < mid)


def test_batched_kinematic_loop_is_the_library_walk(memory):
    from hexgait.gait.analysis import kinematic_walk

    rng = np.random.default_rng(5)
    angles = rng.uniform(-0.6, 0.7, size=(6, 12))
    touch = memory_recall.consistent_touch(memory, angles)
    batched = memory_recall.kinematic_loop(memory, angles, touch, 0.8, 8)
    for i in range(len(angles)):
        walk = kinematic_walk(memory, RobotState(angles[i], touch[i], 0.8), [0.8] * 8)
        assert batched[i].tolist() == [c.similarity for c in walk]


# ---------------------------------------------------------------------------------------------
# gait_speeds


def test_gait_replays_are_the_replays_formulas(config):
    from hexgait.sim.replay import replay_gait

    rows = gait_speeds.gait_replays(config, seconds=1.5)
    assert [r["gait"] for r in rows] == [g.name for g in config.gaits]
    for r in rows:
        path = replay_gait(config, r["gait"], 1.5).path
        dx, dy = path[-1, 1:3] - path[0, 1:3]
        h = path[0, 3]
        forward = dx * math.cos(h) + dy * math.sin(h)
        assert r["forward_m"] == pytest.approx(forward, abs=1e-12)
        assert r["speed_m_s"] == pytest.approx(forward / 1.5)
        assert r["turned_deg"] == pytest.approx(math.degrees(path[-1, 3] - path[0, 3]))
        assert r["displacement_m"] == pytest.approx(math.hypot(dx, dy))
        if forward > gait_speeds.MIN_FORWARD_FOR_DRIFT_M:
            assert r["drift_deg_per_m"] == pytest.approx(abs(r["turned_deg"]) / forward)
        else:
            assert math.isnan(r["drift_deg_per_m"])
    table = gait_speeds.replay_markdown(rows)
    assert len([ln for ln in table.splitlines() if ln.startswith("| ")]) == 1 + len(rows)


def test_basic_motion_rows_are_the_simulate_summaries(short_config):
    from hexgait.study.experiments.simulate import run_episode

    rows = gait_speeds.basic_motion(short_config, seeds=2)
    assert [r["seed"] for r in rows] == [0, 1]
    for r in rows:
        s = run_episode(short_config.model_copy(update={"seed": r["seed"]})).summary
        assert (r["first_turn_step"], r["turn_selections"], r["collided"], r["fell"]) == (
            s.first_turn_step, s.turn_selections, s.collided, s.fell)
        assert (r["final_x_m"], r["final_y_m"]) == (s.final_x_m, s.final_y_m)
        assert r["wall_s"] > 0
    assert gait_speeds.basic_motion_markdown(rows).count("\n| ") == 1 + len(rows)


# ---------------------------------------------------------------------------------------------
# rough_gaits


def test_terrain_row_recounts_from_an_independent_batch():
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    base = load_config(examples_dir() / "rough" / "walsh_high.yaml")
    memory = GaitMemory.from_config(base)
    terrain = rough_gaits.TERRAINS["blocks 1.0"]
    row = rough_gaits.terrain_row(base, memory, "blocks 1.0", terrain, seeds=2, steps=6,
                                  threads=1)
    assert sum(row["gaits"].values()) == pytest.approx(1.0)
    recalls, counts, progress = 0, dict.fromkeys(row["gaits"], 0), []
    heading = math.radians(base.start.heading_deg)
    for s in range(2):
        config = rough_gaits.terrain_config(base, terrain, s)
        assert config.world.terrain.seed == rough_gaits.TERRAIN_SEED_BASE + s
        assert config.world.obstacles == ()
        run = run_episodes(config, [EpisodeSpec(seed=(config.seed, s), randomize=True)],
                           memory, steps=6, nthread=1)
        for step in run.steps:
            if step.active[0]:
                recalls += 1
                counts[memory.gait_name(int(step.patterns[0]))] += 1
        d = run.world.path(0)[-1, 1:3] - run.world.path(0)[0, 1:3]
        progress.append(d[0] * math.cos(heading) + d[1] * math.sin(heading))
    assert row["recalls"] == recalls
    assert row["gaits"] == {g: n / recalls for g, n in counts.items()}
    assert row["progress_m"] == pytest.approx(np.mean(progress))
    assert row["progress_sd_m"] == pytest.approx(np.std(progress))
    assert 0 <= row["lifted_touching"] <= 6 and 0 <= row["lowered_free"] <= 6


def test_mismatches_count_feet_against_their_lift_sign(memory):
    rng = np.random.default_rng(6)
    for _ in range(20):
        angles = rng.uniform(-0.6, 0.7, size=12)
        touch = rng.random(6) < 0.5
        signs = memory.codec.joint_signs(angles)
        up = sum(1 for i, leg in enumerate(LEGS)
                 if signs[joint_index(leg, "lift")] > 0 and touch[i])
        down = sum(1 for i, leg in enumerate(LEGS)
                   if signs[joint_index(leg, "lift")] < 0 and not touch[i])
        assert rough_gaits.mismatches(memory, angles, touch) == (up, down)


# ---------------------------------------------------------------------------------------------
# baseline_tuning


def test_tuning_best_is_in_the_grid_and_scores_best():
    base = with_overrides(load_config(baseline_tuning.config_path("tripod")),
                          {"simulation.recall_steps": 12})
    grid = {"turn_below_m": (0.25, 0.35)}
    data = baseline_tuning.tune("tripod", [100, 101], base, grid)
    assert [r["params"] for r in data["rows"]] == [{"turn_below_m": v} for v in grid[
        "turn_below_m"]]
    best = data["best"]
    assert best["params"]["turn_below_m"] in grid["turn_below_m"]
    scores = [r["score_m"] for r in data["rows"]]
    assert best["score_m"] == max(scores)
    assert best is data["rows"][scores.index(max(scores))]  # the first of equals
    for r in data["rows"]:
        assert len(r["net_m"]) == 2
        assert r["score_m"] == round(float(np.mean(r["net_m"])), 3)
        assert all(n >= 0 for n in r["net_m"])
    flat = baseline_tuning.csv_rows(data)
    assert sum(r["best"] for r in flat) == 1
    assert [r["score_m"] for r in flat if r["best"]] == [best["score_m"]]


def test_grid_points_are_the_product_in_order():
    grid = baseline_tuning.GRIDS["cpg"]
    points = baseline_tuning.grid_points(grid)
    assert len(points) == math.prod(len(v) for v in grid.values())
    assert len({tuple(p.values()) for p in points}) == len(points)
    assert points[0] == {k: v[0] for k, v in grid.items()}
    assert points[1]["turn_below_m"] == grid["turn_below_m"][1]  # the last key fastest


def test_with_params_changes_only_the_section(config):
    tuned = baseline_tuning.with_params(config, "cpg", {"period_s": 0.9})
    assert tuned.controller.cpg.period_s == 0.9
    assert tuned.controller.cpg.duty == config.controller.cpg.duty
    assert tuned.controller.tripod == config.controller.tripod


# ---------------------------------------------------------------------------------------------
# terrain_table


def test_difficulty_rows_are_the_scales_times_the_leg():
    from hexgait.config import TERRAIN_KINDS
    from hexgait.sim.model import robot_scale
    from hexgait.sim.terrain import SCALES, UNSCALED

    data = terrain_table.difficulty_rows()
    leg = robot_scale().leg_m
    assert data["leg_m"] == leg
    expected = [(k, key) for k in TERRAIN_KINDS for key in SCALES.get(k, {})]
    assert [(r["kind"], r["key"]) for r in data["rows"]] == expected
    for r in data["rows"]:
        lo, hi = SCALES[r["kind"]][r["key"]]
        unit = 1.0 if r["key"] in UNSCALED else leg
        assert r["values"] == pytest.approx([(lo + (hi - lo) * d) * unit
                                             for d in terrain_table.LEVELS])
        if r["unit"] == "m":
            assert r["legs"] == pytest.approx([lo + (hi - lo) * d for d in terrain_table.LEVELS])
    text = terrain_table.markdown(data)
    assert text.count("\n| ") == 1 + len(data["rows"])


# ---------------------------------------------------------------------------------------------
# the commands


def _run_folder(parent):
    (run,) = [p for p in parent.iterdir() if p.is_dir()]
    return run, json.loads((run / "manifest.json").read_text())


def _table(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_rough_gaits_writes_shares_that_sum_to_one(tmp_path):
    from hexgait.cli import app

    walsh = examples_dir() / "robust" / "walsh63.yaml"
    out = CliRunner().invoke(app, ["rough-gaits", str(walsh), "--terrain", "flat", "--seeds",
                                   "1", "--steps", "5", "--out", str(tmp_path)])
    assert out.exit_code == 0, out.output
    run, manifest = _run_folder(tmp_path)
    assert manifest["command"] == "rough-gaits" and manifest["status"] == "COMPLETED"
    assert manifest["rough_gaits"]["terrains"] == {"flat": {"kind": "flat"}}
    (row,) = _table(run / "rough_gaits.csv")
    shares = {k: float(v) for k, v in row.items() if k.startswith("share_")}
    assert set(shares) == {f"share_{g.name}" for g in load_config(walsh).gaits}
    assert sum(shares.values()) == pytest.approx(1.0)
    assert int(row["recalls"]) == 5 and row["terrain"] == "flat"
    assert "| flat |" in (run / "rough_gaits.md").read_text()


@pytest.mark.parametrize(("argv", "names"), [
    (["tune-baseline", "--spec", "no/such.yaml"], "no/such.yaml"),
    (["rough-gaits", "--terrain", "lava"], "--terrain"),
    (["rough-gaits", "no/such.yaml"], "no/such.yaml"),
])
def test_bad_input_is_one_line_naming_it_exit_2(tmp_path, argv, names):
    from hexgait.cli import app

    out = CliRunner().invoke(app, [*argv, "--out", str(tmp_path)])
    assert out.exit_code == 2, out.output
    assert names in out.output
    assert "Traceback" not in out.output
    assert not any(tmp_path.iterdir())  # no run folder for bad input
