"""--set KEY=VALUE, --seed N and --label TEXT (issue 25): one shared option on every command
that runs episodes, the same one-line errors as a config file, the label and the overrides
in the run's manifest, and compare-runs, sweep and benchmark tables named by the label."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.config import default_config, with_arguments, with_overrides
from hexgait.runs import labelled, read_manifest

#: The commands that run episodes from a config: each takes --set, --seed and --label.
EPISODE_COMMANDS = ("simulate", "recall", "sweep-sensor-errors", "sweep", "benchmark",
                    "robustness", "rough-gaits", "run-robot", "virtual-robot")
#: Commands with --set and --label whose --seed is theirs, not the config's: noise-table
#: runs no episodes (its --seed draws the flipped subsets), learn record seeds each
#: demonstration from --first-seed.
SET_AND_LABEL = ("noise-table", "learn record")
#: Commands that take no config (a suite, a spec, run folders, a search's own seeds) but
#: name their run.
LABEL_ONLY = ("tune-baseline", "learn demo", "learn search")


def _commands() -> dict[str, Any]:
    """Every command of the composed CLI by its full name ("learn search"): the leaves of
    its click command tree (typer's groups have `commands`)."""
    root = typer.main.get_command(app)
    found: dict[str, Any] = {}

    def walk(group: Any, prefix: str) -> None:
        for name, command in group.commands.items():
            full = f"{prefix}{name}"
            if hasattr(command, "commands"):
                walk(command, full + " ")
            else:
                found[full] = command

    walk(root, "")
    return found


def _options(command: Any) -> set[str]:
    return {opt for p in command.params for opt in getattr(p, "opts", [])}


def test_every_command_that_runs_episodes_takes_set_seed_and_label():
    commands = _commands()
    for name in EPISODE_COMMANDS:
        assert {"--set", "--seed", "--label"} <= _options(commands[name]), name
    for name in SET_AND_LABEL:
        assert {"--set", "--label"} <= _options(commands[name]), name
    for name in LABEL_ONLY:
        assert "--label" in _options(commands[name]), name
    # one shared option: the same help everywhere (robustness's own --set is gone)
    helps = {next(p.help for p in commands[n].params if "--set" in getattr(p, "opts", []))
             for n in (*EPISODE_COMMANDS, *SET_AND_LABEL)}
    assert len(helps) == 1


def _run(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def walk_yaml(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "walk.yaml"
    path.write_text("simulation: {recall_steps: 6}\n")
    return path


def _only_run(out: Path) -> Path:
    (run_dir,) = out.iterdir()
    return run_dir


def test_simulate_records_its_overrides_seed_and_label(tmp_path, walk_yaml):
    out = tmp_path / "a"
    result = _run("simulate", walk_yaml, "--set", "simulation.recall_steps=4", "--set",
                  "randomization.in_simulate=true", "--seed", "3", "--label", "four steps",
                  "--out", out, "--quiet")
    assert result.exit_code == 0, result.output
    run_dir = _only_run(out)
    manifest = read_manifest(run_dir)
    assert manifest["label"] == "four steps"
    assert manifest["overrides"] == {"simulation.recall_steps": 4,
                                     "randomization.in_simulate": True, "seed": 3}
    assert manifest["seed"] == 3 and manifest["config"]["seed"] == 3
    assert manifest["config"]["simulation"]["recall_steps"] == 4  # --set wins over the file
    assert manifest["config"]["randomization"]["in_simulate"] is True
    with (run_dir / "trajectory.csv").open(newline="") as handle:
        assert len(list(csv.DictReader(handle))) == 4  # one row a recall
    # the same numbers as a file that sets those keys (--seed is the config's seed: the
    # robot randomized from it), other numbers with another seed
    same = tmp_path / "same.yaml"
    same.write_text("seed: 3\nsimulation: {recall_steps: 4}\n"
                    "randomization: {in_simulate: true}\n")
    result = _run("simulate", same, "--out", tmp_path / "c", "--quiet")
    assert result.exit_code == 0, result.output
    twin = _only_run(tmp_path / "c")
    for name in ("trajectory.csv", "path.csv", "joints.csv"):
        assert (twin / name).read_bytes() == (run_dir / name).read_bytes(), name
    result = _run("simulate", same, "--seed", "0", "--out", tmp_path / "d", "--quiet")
    assert result.exit_code == 0, result.output
    assert (_only_run(tmp_path / "d") / "path.csv").read_bytes() != (
        run_dir / "path.csv").read_bytes()
    # no --label: the config file's stem; no file: "default"; and no overrides recorded
    result = _run("simulate", walk_yaml, "--out", tmp_path / "b", "--quiet")
    assert result.exit_code == 0, result.output
    manifest = read_manifest(_only_run(tmp_path / "b"))
    assert (manifest["label"], manifest["overrides"]) == ("walk", {})
    assert manifest["config"]["simulation"]["recall_steps"] == 6


def test_seed_is_the_config_seed_that_episodes_and_terrain_follow():
    base = default_config()
    by_seed, overrides = with_arguments(base, (), 7)
    assert overrides == {"seed": 7} and by_seed.seed == 7
    assert by_seed == with_arguments(base, ["seed=7"])[0] == with_overrides(base, {"seed": 7})
    # the terrain's and obstacle field's seeds stay null: they follow config.seed
    assert by_seed.world.terrain.seed is None
    # --seed after --set: the option wins over a --set of the same key
    assert with_arguments(base, ["seed=2"], 9)[0].seed == 9


@pytest.mark.parametrize(("args", "wanted"), [
    (["--set", "simulation.recall_steps=-4"],
     "error: --set simulation.recall_steps=-4: simulation.recall_steps: Input should be "
     "greater than or equal to 1 (got -4)"),
    (["--set", "memory.recall=sideways"],
     "error: --set memory.recall=sideways: memory.recall: Input should be 'iterated', "
     "'clamped' or 'nearest' (got 'sideways')"),
    (["--set", "simulation.recal=4"],
     "error: --set simulation.recal=4: simulation.recal: no such config key (allowed: "
     "control_substeps, fall_tilt_deg, obstacle_height_m, path_every_s, phase_s, "
     "recall_steps, servo_speed_deg_s, settle_s, timestep_s)"),
    (["--set", "recall_steps"],
     "error: --set recall_steps: 'recall_steps': expected KEY=VALUE with a dotted config "
     "key, e.g. memory.recall=clamped"),
    (["--seed", "-1"],
     "error: --seed -1: seed: Input should be greater than or equal to 0 (got -1)"),
    (["--seed", str(2**32)],
     f"error: --seed {2**32}: seed: Input should be less than or equal to 4294967295 "
     f"(got {2**32})"),
])
@pytest.mark.parametrize("command", ["simulate", "recall", "sweep-sensor-errors",
                                     "robustness", "rough-gaits"])
def test_a_bad_override_is_one_line_naming_the_argument_key_value_and_what_is_allowed(
        tmp_path, command, args, wanted):
    result = _run(command, *args, "--out", tmp_path / "out")
    assert result.exit_code == 2
    assert result.stderr.strip() == wanted
    assert not (tmp_path / "out").exists()  # refused before any run folder


def test_a_bad_label_and_overrides_with_resume_are_refused(tmp_path):
    result = _run("simulate", "--label", "two\nlines", "--set", "simulation.recall_steps=2",
                  "--out", tmp_path / "out", "--quiet")
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: --label 'two\\nlines': must be one line of "
                                      "printable characters")
    assert not (tmp_path / "out").exists()
    for command in ("recall", "sweep-sensor-errors", "sweep", "benchmark"):
        result = _run(command, "--resume", tmp_path, "--set", "seed=1", "--quiet")
        assert result.exit_code == 2, command
        assert "--resume" in result.stderr and "--set" in result.stderr, command
        assert len(result.stderr.strip().splitlines()) == 1, command


def test_sweep_and_benchmark_overrides_reach_every_point(tmp_path):
    result = _run("benchmark", "--quick", "--set", "simulation.recall_steps=x", "--out",
                  tmp_path / "bad", "--quiet")
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: --set simulation.recall_steps=x: "
                                      "simulation.recall_steps: Input should be a valid "
                                      "integer (got 'x')")
    result = _run("sweep", "--grid", "memory.recall=iterated,nearest", "--seeds", "1",
                  "--set", "simulation.recall_steps=3", "--seed", "5", "--label", "tiny sweep",
                  "--out", tmp_path / "s", "--quiet")
    assert result.exit_code == 0, result.output
    run_dir = _only_run(tmp_path / "s")
    manifest = read_manifest(run_dir)
    assert manifest["label"] == "tiny sweep"
    assert manifest["overrides"] == {"simulation.recall_steps": 3, "seed": 5}
    assert manifest["config"]["simulation"]["recall_steps"] == 3
    with (run_dir / "summary.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["label"], r["memory.recall"], r["n"]) for r in rows] == [
        ("tiny sweep", "iterated", "1"), ("tiny sweep", "nearest", "1")]
    assert manifest["seed"] == 5 and manifest["config"]["seed"] == 5
    assert (run_dir / "summary.md").read_text().startswith("# sweep tiny sweep: 2 points")


def test_labelled_names_library_runs_and_defaults_to_the_command(tmp_path):
    from hexgait.study.experiments.simulate import simulate

    config = with_overrides(default_config(), {"simulation.recall_steps": 2})
    plain = simulate(config, tmp_path / "p", echo=lambda _: None)
    assert read_manifest(plain)["label"] == "simulate"
    with labelled("from a script", {"simulation.recall_steps": 2}):
        named = simulate(config, tmp_path / "n", echo=lambda _: None)
    manifest = read_manifest(named)
    assert (manifest["label"], manifest["overrides"]) == ("from a script",
                                                          {"simulation.recall_steps": 2})
    with pytest.raises(ValueError, match="at most 100"):
        with labelled("x" * 101):
            pass


def test_compare_runs_names_runs_by_label_and_tells_equal_labels_apart(tmp_path, monkeypatch):
    from hexgait.study.experiments.simulate import simulate
    from hexgait.study.views import compare_runs as cr
    from hexgait.study.views import plots

    config = with_overrides(default_config(), {"simulation.recall_steps": 3})
    runs = []
    for label, seed in (("default", 0), ("default", 1), ("walsh63", 2)):
        with labelled(label):
            runs.append(simulate(config.model_copy(update={"seed": seed}), tmp_path / "r",
                                 echo=lambda _: None))
    titles: list[str] = []
    legends: list[list[str]] = []
    top_view = plots.top_view_figure

    def spy(obstacles, paths, **kwargs):
        legends.append(list(paths))
        titles.append(kwargs.get("title", ""))
        return top_view(obstacles, paths, **kwargs)

    monkeypatch.setattr(plots, "top_view_figure", spy)
    lines: list[str] = []
    folder = cr.compare_runs(runs, tmp_path / "c", echo=lines.append)
    with (folder / "runs.csv").open(newline="") as handle:
        table = list(csv.DictReader(handle))
    names = [f"default ({runs[0].name})", f"default ({runs[1].name})", "walsh63"]
    assert [r["label"] for r in table] == names
    assert [r["run"] for r in table] == [r.name for r in runs]
    with (folder / "deviations.csv").open(newline="") as handle:
        assert [r["label"] for r in csv.DictReader(handle)] == names
    assert legends == [names]
    assert titles[0].startswith(" vs ".join(names))
    assert [line.split(":")[0] for line in lines[:3]] == names
    # a run folder of an older hexgait, without a label: its folder's name
    loaded = cr.load_run(runs[2])
    loaded.manifest.pop("label")
    assert cr.run_labels([loaded]) == [runs[2].name]


def test_a_run_without_label_is_named_after_its_config_file():
    from hexgait.cli.common import default_label

    assert default_label(Path("configs/robust/walsh63.yaml")) == "walsh63"
    assert default_label(None) == "default"


def test_the_notebook_tour_changes_a_key_with_with_overrides():
    import hexgait

    text = (Path(__file__).parents[1] / "examples" / "notebook_tour.py").read_text()
    assert "model_copy" not in text
    assert 'hexgait.with_overrides(config, {"simulation.recall_steps": 30})' in text
    short = hexgait.with_overrides(hexgait.default_config(), {"simulation.recall_steps": 30})
    assert short.simulation.recall_steps == 30
    assert short.simulation.phase_s == hexgait.default_config().simulation.phase_s


def test_a_default_label_is_cut_to_a_labels_length(tmp_path):
    from hexgait.cli.common import labelled as cli_labelled
    from hexgait.runs import MAX_LABEL, current_naming

    with cli_labelled(None, None, {}, " vs ".join(["walsh63"] * 30)):
        name = current_naming().label
    assert name == " vs ".join(["walsh63"] * 30)[:MAX_LABEL] and len(name) == MAX_LABEL
    with cli_labelled(None, tmp_path / "walk.yaml", {"seed": 1}):
        assert (current_naming().label, dict(current_naming().overrides)) == ("walk",
                                                                              {"seed": 1})
    assert current_naming().label is None  # outside the block: no label
