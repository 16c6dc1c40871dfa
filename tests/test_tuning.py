"""The tuning of the baselines for the benchmark (hexgait.study.experiments.benchmark_tuning,
`hexgait tune-baseline`): every baseline gets the same budget of episodes; the committed
record (configs/benchmark/tuned.yaml) matches the committed spec; a tiny spec runs end to end
and picks each baseline's best by its score; a bad spec is one line naming file and key."""

from __future__ import annotations

import csv
import json

import pytest
import yaml
from typer.testing import CliRunner

from hexgait.reading import ConfigError
from hexgait.study.experiments import benchmark_tuning as bt


def test_every_baseline_gets_the_same_budget_and_the_record_agrees():
    spec = bt.load_spec()
    _, chunks, evaluations = bt.plan_tuning(spec)
    runs = sum(1 if spec.terrains[t].get("world.terrain.kind") == "flat"
               else len(spec.terrain_seeds) for t in spec.terrains)
    per_baseline = spec.sets * runs * len(spec.seeds)
    assert bt.budget(spec, evaluations) == dict.fromkeys(spec.baselines, per_baseline)
    assert sum(c.episodes for c in chunks) == len(spec.baselines) * per_baseline
    # training seeds only: the benchmark's episodes are seeds 0..29
    assert min(spec.seeds) >= 30 and 0 not in spec.terrain_seeds
    record = yaml.safe_load(bt.tuned_path().read_text())
    assert record["spec_sha256"] == bt.spec_sha256(bt.default_spec_path())
    assert (record["sets"], record["seeds"], record["terrain_seeds"]) == (
        spec.sets, spec.seeds, spec.terrain_seeds)
    assert set(record["baselines"]) == set(spec.baselines)
    for name, entry in record["baselines"].items():
        assert entry["budget_episodes"] == per_baseline
        b = spec.baselines[name]
        frozen = entry["overrides"]
        # the baseline's own overrides and one set of its grid
        assert {k: frozen[k] for k in b.overrides} == b.overrides
        assert {k: frozen[k] for k in b.grid} in b.sets()


def test_the_benchmark_runs_the_baselines_as_frozen_and_on_held_out_seeds():
    from hexgait.study.experiments.benchmark_suite import load_suite

    record = yaml.safe_load(bt.tuned_path().read_text())
    suite = load_suite()
    for name, entry in record["baselines"].items():
        assert suite.controllers[name] == entry["overrides"]
    spec = bt.load_spec()
    # held out: other episode seeds and another terrain seed than the tuning's
    assert not set(range(suite.seeds)) & set(spec.seeds)
    assert suite.base["world.terrain.seed"] not in spec.terrain_seeds


TINY = """\
name: tiny
tuner: grid
sets: 2
duration_s: 0.5
progress_weight: 1.0
base: {world.obstacles: [], experiments.grid.goal_m: 0.05}
terrain_seeds: [1]
seeds: [100]
terrains:
  flat: {world.terrain.kind: flat}
baselines:
  slow_fast:
    overrides: {controller.kind: tripod}
    grid: {simulation.phase_s: [0.4, 0.2]}
  rule:
    overrides: {controller.kind: tripod}
    grid: {controller.tripod.turn_below_m: [0.3, 0.35]}
"""


def test_a_tiny_spec_runs_end_to_end_and_picks_the_best_by_its_score(tmp_path):
    from hexgait.cli import app
    from hexgait.study.experiments.registry import check_run

    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(TINY)
    out = CliRunner().invoke(app, ["tune-baseline", "--spec", str(spec_path),
                                   "--out", str(tmp_path / "r")])
    assert out.exit_code == 0, out.output
    (run,) = (tmp_path / "r").iterdir()
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["command"] == "tune-baseline" and manifest["status"] == "COMPLETED"
    assert manifest["tuning"]["spec_sha256"] == bt.spec_sha256(spec_path)
    assert manifest["tuning"]["budget"] == {"slow_fast": 2, "rule": 2}
    with (run / "tuning.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    # a column per tuned config key, empty where the baseline tunes another
    assert [(r["baseline"], r["simulation.phase_s"], r["controller.tripod.turn_below_m"])
            for r in rows] == [("slow_fast", "0.4", ""), ("slow_fast", "0.2", ""),
                               ("rule", "", "0.3"), ("rule", "", "0.35")]
    for name in ("slow_fast", "rule"):
        mine = [r for r in rows if r["baseline"] == name]
        scores = [float(r["score"]) for r in mine]
        # the best: the highest score, the first of equals in grid order
        assert [r["best"] for r in mine] == ["1" if i == scores.index(max(scores)) else "0"
                                            for i in range(len(mine))]
        # one episode: its score is its success plus its progress (weight 1 per m)
        for r in mine:
            assert float(r["score"]) == pytest.approx(
                float(r["success_rate"]) + max(0.0, float(r["progress_m"])), abs=2e-4)
    # the same time for each set: 0.5 s at 0.2 s a pose walks further than at 0.4 s
    fast = [r for r in rows if r["baseline"] == "slow_fast"]
    assert float(fast[1]["progress_m"]) > float(fast[0]["progress_m"])
    record = yaml.safe_load((run / "tuned.yaml").read_text())
    best_rule = next(r for r in rows if r["baseline"] == "rule" and r["best"] == "1")
    assert record["baselines"]["rule"]["overrides"] == {
        "controller.kind": "tripod",
        "controller.tripod.turn_below_m": float(best_rule["controller.tripod.turn_below_m"])}
    assert record["baselines"]["rule"]["budget_episodes"] == 2
    assert "best slow_fast: simulation.phase_s =" in out.output
    assert "| simulation.phase_s |" in (run / "tuning.md").read_text()
    assert check_run(run) == (0, [])


@pytest.mark.parametrize(("edit", "key"), [
    (("seeds: [100]", "seeds: [100]\nseed: 3"), "seed: not a tuning spec key"),
    (("grid: {simulation.phase_s: [0.4, 0.2]}", "grid: {simulation.phase_s: [0.4]}"),
     "baselines.slow_fast.grid: has 1 combinations; every baseline needs sets = 2"),
    (("controller.tripod.turn_below_m: [", "controller.tripod.turn_below: ["),
     "controller.tripod.turn_below: no such config key"),
    (("world.terrain.kind: flat", "world.terrain.kind: lava"), "world.terrain.kind"),
])
def test_a_bad_spec_is_one_line_naming_file_and_key(tmp_path, edit, key):
    from hexgait.cli import app

    path = tmp_path / "spec.yaml"
    path.write_text(TINY.replace(*edit))
    with pytest.raises(ConfigError) as info:
        bt.plan_tuning(bt.load_spec(path))
    (line,) = info.value.problems
    assert line.startswith(f"{path}: ") and key in line and "\n" not in line
    out = CliRunner().invoke(app, ["tune-baseline", "--spec", str(path), "--out",
                                   str(tmp_path / "r")])
    assert out.exit_code == 2 and key in out.output and "Traceback" not in out.output
    assert not (tmp_path / "r").exists()  # refused before any run folder
