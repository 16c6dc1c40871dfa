"""`hexgait learn search` (hexgait.study.experiments.learn_search, docs/learning_search.md):
the gait space and the memory it is stored in, the cue learned from the sensed counts, a tiny
search end to end (its files, its numbers, the same YAML twice and on Dask), the learned
config loadable by the commands with its new patterns fixed points, bad input in one line,
and the committed learned config."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import typer
import yaml
from typer.testing import CliRunner

from hexgait.cli import app as hexgait_app
from hexgait.cli.learn_search import search as search_command
from hexgait.config import load_config
from hexgait.gait.analysis import completes_exactly, fixed_points, ranks
from hexgait.gait.memory import GaitMemory
from hexgait.reading import ConfigError
from hexgait.study.experiments import learn_cue, learn_search
from hexgait.study.experiments import learn_gait as lg

REPO = Path(__file__).resolve().parents[1]
WALSH63 = REPO / "configs" / "robust" / "walsh63.yaml"
LEARNED = REPO / "configs" / "learned" / "steps_up_1.5x_search.yaml"

# a throwaway app: the `learn` family registers the command as `hexgait learn search`
app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command("search")(search_command)


@app.callback()
def _group() -> None:
    """A group, so that `search` is a subcommand as it is under `learn`."""


#: A cheap suite: 3 s episodes (10 recalls) towards a 0.1 m goal, on stairs of 1.5 foot
#: clearances (40.7 mm: the 25-degree step stumbles on them) and flat ground.
SUITE = """\
name: tiny
seeds: 2
duration_s: 3.0
base: {world.obstacles: [], experiments.grid.goal_m: 0.1, world.terrain.seed: 1000}
controllers: {memory: {}}
terrains:
  flat: {world.terrain.kind: flat}
  stairs: {world.terrain.kind: steps, world.terrain.direction: up, world.terrain.rise_m: 0.0407,
           world.terrain.start_m: 0.1}
faults: {none: {}}
"""
#: walsh63 with a short E1 (3 poses, 12 recalls) and basic motion (25 recalls: it turns
#: before the box at recall 19): the checks of the chosen table stay cheap
BASE = WALSH63.read_text() + """
experiments: {recall: {poses: 3, steps: 12}}
simulation: {recall_steps: 25}
"""
TINY = ["--terrain", "stairs", "--budget", "15", "--seeds", "2", "--popsize", "4",
        "--confirm-top", "2", "--confirm-seeds", "2", "--seed", "3", "--start", "random"]


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    folder = tmp_path_factory.mktemp("suite")
    (folder / "tiny.yaml").write_text(SUITE)
    (folder / "base.yaml").write_text(BASE)
    return folder / "tiny.yaml"


def _args(suite):
    return [*TINY, "--base", str(suite.parent / "base.yaml"), "--suite", str(suite)]


def _search(tmp_path, suite, *extra):
    out = tmp_path / "results"
    result = CliRunner().invoke(app, ["search", *_args(suite), "--out", str(out), "--quiet",
                                      *extra])
    assert result.exit_code == 0, result.output
    (run,) = out.iterdir()
    return run


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, suite):
    return _search(tmp_path_factory.mktemp("a"), suite)


# ---------------------------------------------------------------------------------------------
# The gait space and the memory


def test_the_walking_start_is_the_walking_gait_lifted_high_and_stores_exactly():
    base = load_config(WALSH63)
    space = lg.space(base)
    assert space.dim == 16 and [g[1] for g in space.groups] == [("L1", "L3", "R2"),
                                                                  ("L2", "R1", "R3")]
    cand = space.decode(space.start_point(lg.walking_gait(base)))
    # the forward table of walsh63 with every U made H: walsh_high's rough gait
    rough = next(g for g in load_config(REPO / "configs/rough/walsh_high.yaml").gaits
                 if g.name == "rough")
    assert cand.legs == dict(rough.legs)
    config, sections = lg.candidate_config(base, space, cand, lg.Cue("lifted", 1))
    memory = GaitMemory.from_config(config)
    assert len(memory.patterns.names) == 12 and ranks(memory).full
    assert all(fixed_points(memory)) and all(completes_exactly(memory))
    # the base's gaits are kept as they were, the new one is stored with the cue's count
    assert [g["name"] for g in sections["gaits"]] == ["forward", "turn_left", "learned"]
    assert sections["gaits"][:2] == [g.model_dump(mode="json") for g in base.gaits]
    assert sections["gaits"][2]["mismatch_feet"] == 1


def test_the_papers_memory_takes_a_searched_gait_too():
    base = load_config(None)  # the 24-element memory: 5 variables, 3 products
    space = lg.space(base)
    assert space.dim == 16
    config, sections = lg.candidate_config(
        base, space, space.decode(space.start_point(lg.walking_gait(base))), lg.Cue("lifted", 2))
    memory = GaitMemory.from_config(config)
    assert all(fixed_points(memory)) and all(completes_exactly(memory))
    # products were added after the paper's 8 elements and the 2 high singles
    assert len(sections["layout"]["angle_code"]) > 10
    assert sections["gaits"][2]["mismatch_feet"] == 2


def test_a_gait_sharing_two_poses_with_the_base_cannot_be_stored():
    base = load_config(WALSH63)
    space = lg.space(base)
    x = space.start_point(lg.walking_gait(base))
    x[10:14] = [0.5, 0.5, 0.5, 0.5]  # only the second lifted slot high: S1 = F1, S3 = F3
    cand = space.decode(x)
    assert cand.legs["L1"] == ("UB", "HF", "DF", "DB")
    with pytest.raises(lg.Infeasible, match="linearly dependent"):
        lg.candidate_config(base, space, cand, lg.Cue("lifted", 1))


def test_merged_slots_and_repeated_poses():
    space = lg.space(load_config(None))
    x = np.full(space.dim, 0.5)
    x[0] = 0.99  # 8 slots; every arc is half the cycle, so the slots pair up: 4 phases
    cand = space.decode(x)
    assert cand.phases == 4
    # tripod A up for the first half, every swing front for the second, each run of up
    # slots lifted high in its second half
    assert cand.legs["L1"] == ("UB", "HB", "DF", "DF")
    assert cand.legs["R1"] == ("DB", "DB", "UF", "HF")
    assert (cand.lift_high_deg, cand.copies) == (40.0, 9)
    reasons = {"ok": 0}
    rng = np.random.default_rng(0)
    for _ in range(300):  # a feasible table: no pose twice, and each differs from the next
        try:
            cand = space.decode(rng.uniform(size=space.dim))
        except lg.Infeasible as exc:
            reasons[str(exc)] = reasons.get(str(exc), 0) + 1
            continue
        reasons["ok"] += 1
        poses = list(zip(*cand.legs.values(), strict=True))
        assert len(set(poses)) == len(poses) >= 2
    assert reasons["ok"] > 200 and reasons.get(
        "a pose repeats in the cycle (one cue, two next poses)", 0) > 0


def test_a_base_with_a_high_level_or_a_mismatch_segment_is_refused():
    with pytest.raises(ConfigError, match="high lift level"):
        lg.space(load_config(REPO / "configs/rough/walsh_high.yaml"))


def test_the_cue_is_the_count_flat_ground_never_shows():
    flat = {"lifted": np.array([100, 0, 0, 0, 0, 0, 0]),
            "lowered": np.array([50, 50, 0, 0, 0, 0, 0]), "both": np.array([50, 50, 0, 0, 0, 0, 0])}
    rough = {"lifted": np.array([60, 35, 5, 0, 0, 0, 0]),
             "lowered": np.array([30, 60, 10, 0, 0, 0, 0]),
             "both": np.array([10, 50, 40, 0, 0, 0, 0])}
    rows = learn_cue.cue_table(flat, rough)
    assert rows[0] == {"feet": "lifted", "at_least": 1, "flat_rate": 0.0, "terrain_rate": 0.4,
                       "flat_recalls": 100, "terrain_recalls": 100}
    # lowered >= 1 and both >= 1 are half of the flat recalls; both >= 2 (0.4) ties with
    # lifted >= 1 (0.4) on the margin: the first in the table's order wins
    assert learn_cue.choose_cue(rows, 0.005, 0.02) == lg.Cue("lifted", 1)
    assert learn_cue.choose_cue(rows, 0.6, 0.02) == lg.Cue("lifted", 1)
    with pytest.raises(ConfigError, match="do not tell the terrain from flat ground"):
        learn_cue.choose_cue(rows, 0.005, 0.5)


# ---------------------------------------------------------------------------------------------
# A tiny search end to end


def test_a_tiny_search_records_how_it_was_made(tiny_run, suite):
    files = {p.name for p in tiny_run.iterdir()}
    assert {"learned.yaml", "history.csv", "history.md", "candidates.csv", "cue.csv",
            "confirmation.csv", "manifest.json"} <= files
    history = list(csv.DictReader((tiny_run / "history.csv").open()))
    # the start, then generations of 4 candidates x 2 seeds while the budget (15, less the
    # confirmation's 2 x 2) allows: 2 + 8 = 10, and a second would make 18
    assert [int(r["generation"]) for r in history] == [0, 1]
    assert int(history[-1]["episodes"]) <= 10
    candidates = list(csv.DictReader((tiny_run / "candidates.csv").open()))
    assert len(candidates) == 1 + 4
    confirmation = list(csv.DictReader((tiny_run / "confirmation.csv").open()))
    assert len(confirmation) <= 2 and sum(int(r["chosen"]) for r in confirmation) == 1
    assert all(int(r["confirm_episodes"]) == 2 for r in confirmation)
    # the chosen table is the first (best overall) that passes E1 and the basic motion, or the
    # first when none does; every table up to it was checked
    checked = [r for r in confirmation if r["e1_poses"]]
    chosen = next(r for r in confirmation if r["chosen"] == "1")
    passed = [r for r in checked if r["e1_passed"] == "1" and r["flat_passed"] == "1"]
    assert chosen is (passed[0] if passed else confirmation[0])
    assert checked == confirmation[:len(checked)] and int(checked[0]["e1_poses"]) == 3
    overall = [float(r["overall_score"]) for r in confirmation]
    assert overall == sorted(overall, reverse=True)
    cue = list(csv.DictReader((tiny_run / "cue.csv").open()))
    chosen = [r for r in cue if r["chosen"] == "1"]
    assert [(r["feet"], r["at_least"]) for r in chosen] == [("lifted", "1")]
    assert float(chosen[0]["flat_rate"]) == 0.0 and float(chosen[0]["terrain_rate"]) > 0.1
    text = (tiny_run / "learned.yaml").read_text()
    assert ("# Rebuild (the same command and seed give this file):\n#   hexgait learn search "
            "--terrain stairs --budget 15") in text
    assert "--seed 3" in text and "SeedSequence([3, r])" in text


def test_the_learned_config_loads_everywhere_and_stores_fixed_points(tiny_run):
    path = tiny_run / "learned.yaml"
    assert CliRunner().invoke(hexgait_app, ["validate", str(path)]).exit_code == 0
    config = load_config(path)
    memory = GaitMemory.from_config(config)
    names = memory.patterns.names
    assert [g.name for g in config.gaits] == ["forward", "turn_left", "learned"]
    assert config.experiments.recall.poses == 3  # the base file's sections are kept
    new = [i for i, g in enumerate(memory.patterns.gait_of) if g == "learned"]
    assert new and all(names[i].startswith("S") for i in new)
    fixed = fixed_points(memory)
    assert all(fixed[i] for i in new) and all(fixed)
    assert all(completes_exactly(memory))
    # only the new gait is stored with the cue: the mismatch bits +1 there, -1 elsewhere
    seg = memory.codec.mismatch.slice
    stored = memory.patterns.matrix[:, seg]
    assert (stored[new] == 1).all() and (np.delete(stored, new, axis=0) == -1).all()
    # a suite's config_file takes it as it takes any memory
    from hexgait.study.experiments.benchmark_suite import parse_suite

    parsed = parse_suite({"name": "x", "seeds": 1, "controllers": {
        "learned": {"config_file": str(path)}}, "terrains": {"flat": {}}, "faults": {"none": {}}},
        "suite")
    assert parsed.controllers["learned"]["gaits"][2]["name"] == "learned"
    header = " ".join(line[1:].strip() for line in path.read_text().splitlines()
                      if line.startswith("#"))
    assert "Checks: E1 3/3 poses at 100 % similarity" in header and "basic motion: " in header


def test_the_same_command_and_seed_give_the_same_yaml(tiny_run, suite, tmp_path):
    again = _search(tmp_path, suite)
    assert (again / "learned.yaml").read_bytes() == (tiny_run / "learned.yaml").read_bytes()
    for name in ("history.csv", "candidates.csv", "cue.csv", "confirmation.csv"):
        assert (again / name).read_bytes() == (tiny_run / name).read_bytes()


@pytest.mark.cluster
def test_dask_gives_the_same_yaml(tiny_run, suite, tmp_path):
    run = _search(tmp_path, suite, "--executor", "dask", "--workers", "1")
    assert (run / "learned.yaml").read_bytes() == (tiny_run / "learned.yaml").read_bytes()


# ---------------------------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize(("args", "message"), [
    (["--terrain", "nowhere"], "--terrain 'nowhere': one of the terrains of"),
    (["--terrain", "flat"], "--terrain 'flat': a terrain that is not flat ground"),
    (["--budget", "5"], "--budget 5: at least 14 episodes"),
    (["--budget", "lots"], "--budget 'lots': an integer"),
    (["--seeds", "0"], "--seeds 0: an integer 1..1000"),
    (["--sigma", "nan"], "--sigma 'nan': a finite number"),
    (["--start", "anywhere"], "--start 'anywhere': one of walking, random, center"),
    (["--base", str(REPO / "configs/rough/walsh_high.yaml")], "already has a high lift level"),
    (["--executor", "ray"], "--executor 'ray': expected one of local, dask"),
])
def test_bad_input_is_one_line_and_exit_2(suite, tmp_path, args, message):
    base = _args(suite)
    for option, value in zip(args[::2], args[1::2], strict=True):
        if option in base:
            base[base.index(option) + 1] = value
        else:
            base += [option, value]
    out = tmp_path / "results"
    result = CliRunner().invoke(app, ["search", *base, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert not out.exists()


def test_missing_terrain_and_budget_say_so():
    for args, option in (([], "--terrain"), (["--terrain", "x"], "--budget")):
        result = CliRunner().invoke(app, ["search", *args])
        assert result.exit_code == 2 and result.output.startswith(f"error: {option}: required")


# ---------------------------------------------------------------------------------------------
# The committed learned config


def test_the_committed_learned_config_is_a_memory_beside_walsh63():
    text = LEARNED.read_text()
    assert "hexgait learn search --terrain steps_up_1.5x" in text
    config = load_config(LEARNED)
    base = load_config(WALSH63)
    assert config.gaits[:2] == base.gaits and config.gaits[2].name == "learned"
    memory = GaitMemory.from_config(config)
    assert all(fixed_points(memory)) and all(completes_exactly(memory))
    seg = next(s for s in config.layout.segments if s.kind == "mismatch")
    assert seg.feet == "lifted" and set(seg.at_least) == {config.gaits[2].mismatch_feet}
    # the base's angle code is kept, elements are only added after it
    assert config.layout.angle_code[:len(base.layout.angle_code)] == base.layout.angle_code
    assert yaml.safe_load(text).keys() == {"layout", "gaits"}
    assert learn_search.COMMAND == "learn-search"
