"""Configs: the embedded default, files laid over it, and every kind of bad file."""

import subprocess
import sys
import textwrap

import pytest
from pydantic import ValidationError

from hexgait.config import config_to_yaml, default_config, load_config
from hexgait.reading import ConfigError

HEXGAIT = [sys.executable, "-m", "hexgait.cli"]


def write(tmp_path, text, name="c.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def problems(path):
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return info.value.problems


def test_default_has_the_papers_world(config):
    assert config.world.obstacles[0].center == (-1.1, 0.2)
    assert config.world.obstacles[0].size == (0.22, 0.95)
    assert config.start.position == (0.0, 0.0)
    assert config.start.heading_deg == 180
    assert config.seed == 0


def test_config_is_frozen(config):
    with pytest.raises(ValidationError):
        config.seed = 3


def test_a_file_overrides_only_its_keys(tmp_path):
    cfg = load_config(write(tmp_path, """
        seed: 7
        world:
          obstacles:
            - {center: [1.0, 2.0], size: [0.5, 0.5], yaw_deg: 30}
            - {center: [3.0, 0.0], size: [0.1, 0.2]}
        """))
    assert cfg.seed == 7
    assert len(cfg.world.obstacles) == 2
    assert cfg.world.obstacles[1].yaw_deg == 0
    assert cfg.memory == default_config().memory


def test_resolved_config_round_trips(tmp_path, config):
    path = write(tmp_path, config_to_yaml(config))
    assert load_config(path) == config


def test_missing_file(tmp_path):
    (line,) = problems(tmp_path / "nope.yaml")
    assert "nope.yaml" in line and "no such file" in line


def test_not_yaml(tmp_path):
    (line,) = problems(write(tmp_path, "seed: [1, 2\nworld: {"))
    assert "c.yaml" in line and "not valid YAML" in line and "line" in line


def test_empty_file(tmp_path):
    (line,) = problems(write(tmp_path, "   \n# only a comment\n"))
    assert "empty" in line


def test_top_level_must_be_a_mapping(tmp_path):
    (line,) = problems(write(tmp_path, "- 1\n- 2\n"))
    assert "top level" in line and "list" in line


def test_all_errors_at_once_with_dotted_keys(tmp_path):
    lines = problems(write(tmp_path, """
        seed: -3
        colour: blue
        memory:
          learning: hebbian
          max_recall_steps: many
        world:
          obstacles:
            - {center: [-1.1, 0.2], size: [0.22, -0.95], yaw: 10}
        start:
          heading_deg: 720
        """))
    text = "\n".join(lines)
    assert len(lines) == 7, text
    assert all(line.startswith(str(tmp_path / "c.yaml")) for line in lines)
    assert "seed: Input should be greater than or equal to 0 (got -3)" in text
    assert "colour: unknown key; allowed keys here: seed, memory, layout" in text
    assert "memory.learning:" in text and "'orthogonal' or 'correlation'" in text
    assert "memory.max_recall_steps:" in text and "'many'" in text
    assert "world.obstacles[0].size[1]: Input should be greater than 0 (got -0.95)" in text
    assert "world.obstacles[0].yaw: unknown key; allowed keys here: center, size, yaw_deg" in text
    assert "start.heading_deg: Input should be less than or equal to 360 (got 720)" in text


def test_cross_key_problems_name_their_keys(tmp_path):
    lines = problems(write(tmp_path, """
        layout:
          angle_code: [[tripod_lift], [a_left_swing], [nonsense]]
        gaits:
          - name: hop
            patterns: [H1, H2]
            distance_m: 1.0
            legs: {L1: [UB, UF], L2: [UB, UB, UB], L3: [UB, UF], R1: [UB, UF], R2: [UB, UF],
                   R3: [UB, UF]}
        """))
    text = "\n".join(lines)
    assert "layout.angle_code[2]: unknown variable 'nonsense'" in text
    assert "variable 'a_right_swing' has no element of its own" in text
    assert "gaits[0].legs.L2: has 3 phases, the gait has 2 patterns" in text
    assert "only 0 legs on the ground" in text


@pytest.mark.parametrize("body, needle", [
    ("seed: 1.5\n", "seed: Input should be a valid integer"),
    ("memory: {tolerance: -1}\n", "memory.tolerance: Input should be greater than or equal to 0"),
    ("world: {obstacles: [{center: [0, 0, 0], size: [1, 1]}]}\n", "world.obstacles[0].center"),
    ("gaits: []\n", "gaits: needs at least one gait"),
    ("memory: {learning: 3}\n", "memory.learning"),
])
def test_single_bad_values(tmp_path, body, needle):
    text = "\n".join(problems(write(tmp_path, body)))
    assert needle in text


def test_cli_reports_bad_config_without_traceback(tmp_path):
    path = write(tmp_path, "seed: -1\nbogus: 2\n")
    result = subprocess.run([*HEXGAIT, "validate", str(path)], capture_output=True, text=True)
    assert result.returncode == 2
    err = result.stderr.strip().splitlines()
    assert len(err) == 2
    assert all(line.startswith(f"error: {path}: ") for line in err)
    assert "Traceback" not in result.stderr


def test_cli_missing_file_exit_2(tmp_path):
    result = subprocess.run([*HEXGAIT, "patterns", str(tmp_path / "x.yaml")],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert "no such file" in result.stderr and "Traceback" not in result.stderr


def test_printed_default_validates(tmp_path):
    out = subprocess.run([*HEXGAIT, "config"], capture_output=True, text=True, check=True)
    path = write(tmp_path, out.stdout)
    result = subprocess.run([*HEXGAIT, "validate", str(path)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert load_config(path) == default_config()


def test_shipped_configs_validate():
    from pathlib import Path

    configs = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.yaml"))
    assert len(configs) >= 3
    for path in configs:
        load_config(path)
