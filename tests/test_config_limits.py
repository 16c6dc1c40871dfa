"""Config reading within bounds: whatever a file (or a manifest's mapping) holds, loading ends
quickly with a config or with ConfigError lines that each name the source, fit on one short
line and never print a whole huge value."""

import copy
import os
import textwrap
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexgait import config as cfgmod
from hexgait import reading
from hexgait.config import (
    ExperimentConfig,
    _default_mapping,
    config_from_mapping,
    load_config,
)
from hexgait.reading import MAX_FILE_BYTES, ConfigError, read_yaml_mapping

DOCS = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def write(tmp_path, text, name="c.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def problems_of(call, *args, seconds=2.0):
    start = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        call(*args)
    elapsed = time.perf_counter() - start
    assert elapsed < seconds, f"took {elapsed:.2f} s"
    return info.value.problems


def one_line(path, call=load_config):
    (line,) = problems_of(call, path)
    assert line.startswith(f"{path}: ") and "\n" not in line and len(line) < 400, line
    return line


def billion_laughs():
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 9):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        lines.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 10) + "]")
    lines.append("seed: *i")
    return "\n".join(lines) + "\n"


# -- 1. nested aliases, file size ---------------------------------------------------------------


def test_billion_laughs_is_refused_quickly(tmp_path):
    path = write(tmp_path, billion_laughs())
    assert path.stat().st_size < 500
    start = time.perf_counter()
    line = one_line(path)
    assert time.perf_counter() - start < 1.0
    assert "more than 20000 values" in line and "aliases" in line


def test_small_aliases_and_merge_keys_still_work(tmp_path):
    cfg = load_config(write(tmp_path, """
        world:
          obstacles:
            - &box {center: [1.0, 2.0], size: [0.5, 0.5]}
            - *box
            - {<<: *box, yaw_deg: 30}
        """))
    assert len(cfg.world.obstacles) == 3 and cfg.world.obstacles[2].yaw_deg == 30
    assert cfg.world.obstacles[2].center == (1.0, 2.0)


def test_recursive_alias_is_refused(tmp_path):
    line = one_line(write(tmp_path, "seed: &a [*a]\n"))
    assert "seed" in line and "contains it" in line


def test_file_over_one_mib_is_refused(tmp_path):
    path = write(tmp_path, "# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    line = one_line(path)
    assert "1 MiB" in line


def _counting_nodes(monkeypatch) -> list[int]:
    """Counts the YAML nodes the bounded loader composes: the work the limits bound."""
    composed = [0]
    original = reading._BoundedLoader.compose_node

    def compose_node(self, parent, index):
        composed[0] += 1
        return original(self, parent, index)

    monkeypatch.setattr(reading._BoundedLoader, "compose_node", compose_node)
    return composed


# These two read thousands of values through PyYAML's pure-Python scanner (about 1.5 s on the
# 2-core machine): the bound is the number of nodes composed, counted; the clock (10 s) only
# guards against a blowup.


def test_a_flat_file_with_too_many_values_is_refused(tmp_path, monkeypatch):
    composed = _counting_nodes(monkeypatch)
    path = write(tmp_path, "seed: [" + "0," * 30_000 + "0]\n")
    (line,) = problems_of(load_config, path, seconds=10.0)
    assert line.startswith(f"{path}: ") and "\n" not in line and len(line) < 400, line
    assert "seed" in line and "more than 20000 values" in line
    # composing stops at the limit, not after the 30001 values of the file
    assert reading.MAX_VALUES < composed[0] <= reading.MAX_VALUES + 3


def test_a_huge_value_is_shown_shortly(tmp_path, monkeypatch):
    # A value that expands to many elements reaches validation: only a short summary is shown.
    composed = _counting_nodes(monkeypatch)
    small = write(tmp_path, "seed: [1]\n", name="small.yaml")
    problems_of(load_config, small)
    composed[0] = 0
    problems_of(load_config, small)  # the nodes of the file and of the embedded default
    baseline = composed[0]
    composed[0] = 0
    path = write(tmp_path, "seed: [" + ", ".join(["[1, 2, 3, 4, 5, 6]"] * 2000) + "]\n")
    (line,) = problems_of(load_config, path, seconds=10.0)
    assert line.startswith(f"{path}: ") and "\n" not in line and len(line) < 400, line
    assert ("seed: Input should be a valid integer (got a list of 2000 items: "
            "[[...6 items...]") in line
    # each value composed once: 2000 lists of 6 in place of one 1
    assert composed[0] - baseline == 2000 * 7 - 1


def test_format_error_never_reprs_a_giant_value():
    big: list = ["lol"] * 10
    for _ in range(7):  # 10**8 elements when expanded, shared lists in memory
        big = [big] * 10
    start = time.perf_counter()
    shown = reading._shown(big)
    line = reading._format_error(ExperimentConfig, "src",
                                {"loc": ("seed",), "type": "int_type", "input": big,
                                 "msg": "Input should be a valid integer"})
    assert time.perf_counter() - start < 0.1
    assert len(shown) <= 60 and line.startswith("src: seed: ") and len(line) < 200


def test_huge_shared_structure_in_a_mapping_is_bounded():
    big: list = [0] * 10
    for _ in range(7):
        big = [big] * 10
    lines = problems_of(config_from_mapping, {**_default_mapping(), "seed": big}, "m.json",
                        seconds=1.0)
    assert lines and all(line.startswith("m.json: ") and len(line) < 400 for line in lines)


# -- 2. devices, FIFOs, symlinks ----------------------------------------------------------------


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_devices_are_refused(device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    assert "character device" in one_line(Path(device))


def test_symlink_to_a_device_is_refused(tmp_path):
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    link = tmp_path / "c.yaml"
    link.symlink_to("/dev/zero")
    assert "character device" in one_line(link)


def test_symlink_to_a_regular_file_is_read(tmp_path):
    target = write(tmp_path, "seed: 4\n", name="real.yaml")
    link = tmp_path / "link.yaml"
    link.symlink_to(target)
    assert load_config(link).seed == 4


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize("call", [load_config, read_yaml_mapping])
def test_fifo_is_refused_without_blocking(tmp_path, call):
    fifo = tmp_path / "c.yaml"
    os.mkfifo(fifo)
    result: list = []

    def attempt():
        try:
            call(fifo)
            result.append("loaded")
        except ConfigError as exc:
            result.append(exc.problems)

    worker = threading.Thread(target=attempt, daemon=True)
    worker.start()
    worker.join(timeout=1.0)
    if worker.is_alive():  # unblock the reader so the thread can end
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        pytest.fail("reading a FIFO blocked")
    (line,) = result[0]
    assert line.startswith(f"{fifo}: ") and "FIFO" in line


def test_folder_and_missing_file_keep_their_messages(tmp_path):
    assert "is a folder" in one_line(tmp_path)
    assert "no such file" in one_line(tmp_path / "nope.yaml")


# -- 3. deep nesting, huge integers, unreadable scalars -----------------------------------------


def test_deep_nesting_is_one_line(tmp_path):
    line = one_line(write(tmp_path, "foo: " + "[" * 20_000 + "]" * 20_000 + "\n"))
    assert line.startswith(f"{tmp_path / 'c.yaml'}: foo[0][0]") and "nested deeper than 32" in line
    line = one_line(write(tmp_path, "foo:\n" + "[" * 20_000 + "]" * 20_000 + "\n"))
    assert "not valid YAML" in line


def test_deep_nesting_in_a_mapping_is_one_line():
    deep: list = []
    for _ in range(20_000):
        deep = [deep]
    (line,) = problems_of(config_from_mapping, {**_default_mapping(), "foo": deep}, "m")
    assert line.startswith("m: foo") and "nested deeper" in line


def test_huge_integer_names_the_key(tmp_path):
    line = one_line(write(tmp_path, "seed: " + "7" * 5000 + "\n"))
    assert "seed: an integer of 5000 digits" in line and "30" in line


def test_huge_integer_in_a_mapping_names_the_key():
    (line,) = problems_of(config_from_mapping,
                          {**_default_mapping(), "simulation": {"recall_steps": 10**5000}}, "m")
    assert line.startswith("m: simulation.recall_steps: an integer of about 5001 digits")


@pytest.mark.parametrize("body, needle", [
    ("seed: !!int abc\n", "'abc' cannot be read as int"),
    ("seed: 2001-13-45\n", "'2001-13-45' cannot be read as timestamp"),
    ("seed: !!bool maybe\n", "cannot be read as bool"),
    ("seed: !!float x\n", "cannot be read as float"),
])
def test_unreadable_scalars_are_yaml_errors(tmp_path, body, needle):
    line = one_line(write(tmp_path, body))
    assert needle in line and "line 1" in line


# -- 4. numbers: finite, in range, strict; duplicate keys ---------------------------------------


@pytest.mark.parametrize("body, needle", [
    ("start: {position: [.nan, 0]}\n", "start.position[0]: Input should be a finite number"),
    ("start: {position: [0, -.inf]}\n", "start.position[1]: Input should be a finite number"),
    ("world: {obstacles: [{center: [.inf, 0], size: [1, 1]}]}\n",
     "world.obstacles[0].center[0]: Input should be a finite number"),
    ("world: {obstacles: [{center: [0, 1000], size: [1, 1]}]}\n",
     "world.obstacles[0].center[1]: Input should be less than or equal to 100"),
    ("memory: {tolerance: .nan}\n", "memory.tolerance: Input should be a finite number"),
    ("simulation: {timestep_s: 1.0e-12}\n",
     "simulation.timestep_s: Input should be greater than or equal to 0.0001 (got 1e-12)"),
    ("simulation: {phase_s: 1.0e-9}\n", "simulation.phase_s: Input should be greater than"),
    ("seed: true\n", "seed: Input should be a valid integer (got True)"),
    ("simulation: {recall_steps: 12.0}\n", "simulation.recall_steps: Input should be a valid "
                                           "integer"),
    ("memory: {zero_diagonal: 1}\n", "memory.zero_diagonal: Input should be a valid boolean"),
    ("start: {heading_deg: '90'}\n", "start.heading_deg: Input should be a valid number"),
    ("layout: {variables: {tripod_lift: {joint: lift, legs: {L1: true}}}}\n",
     "layout.variables.tripod_lift.legs.L1"),
    ("world: {obstacles: [" + ", ".join(["{center: [0, 0], size: [1, 1]}"] * 101) + "]}\n",
     "world.obstacles: Tuple should have at most 100 items"),
    ("experiments: {sweep: {batch_episodes: 5000}}\n",
     "experiments.sweep.batch_episodes: Input should be less than or equal to 1000"),
    ("gaits: [{name: " + "g" * 100 + ", patterns: [A, B], distance_m: 1, legs: {}}]\n",
     "gaits[0].name: String should have at most 64 characters"),
])
def test_bad_numbers_name_their_key(tmp_path, body, needle):
    lines = problems_of(load_config, write(tmp_path, body))
    assert needle in "\n".join(lines)


def test_ints_where_floats_are_expected_and_floats_still_work(tmp_path):
    cfg = load_config(write(tmp_path, """
        memory: {tolerance: 0}
        start: {position: [1, 2], heading_deg: 90}
        simulation: {phase_s: 0.5, settle_s: 1}
        world: {obstacles: [{center: [-1, 0], size: [1, 2], yaw_deg: 45}]}
        """))
    assert cfg.start.position == (1.0, 2.0) and isinstance(cfg.start.position[0], float)
    assert cfg.simulation.phase_s == 0.5 and cfg.memory.tolerance == 0.0


@pytest.mark.parametrize("body, key, lines", [
    ("seed: 1\nmemory:\n  tolerance: 0.1\nseed: 2\n", "seed", (4, 1)),
    ("memory:\n  tolerance: 0.1\n  learning: orthogonal\n  tolerance: 0.2\n", "memory.tolerance",
     (4, 2)),
    ("world:\n  obstacles:\n    - {center: [0, 0], size: [1, 1], center: [1, 1]}\n",
     "world.obstacles[0].center", (3, 3)),
])
def test_duplicate_keys_are_refused(tmp_path, body, key, lines):
    line = one_line(write(tmp_path, body))
    assert line == (f"{tmp_path / 'c.yaml'}: {key}: duplicate key at line {lines[0]} "
                    f"(first at line {lines[1]}); each key may appear once"), line


def test_total_physics_work_is_bounded(tmp_path):
    lines = problems_of(load_config, write(tmp_path, """
        simulation: {recall_steps: 100000, phase_s: 10.0, timestep_s: 0.0001}
        """))
    text = "\n".join(lines)
    assert "simulation.recall_steps: a simulation run would take 1e+10 physics steps" in text
    assert "experiments.sweep.seeds: the sensor-error sweep would take" in text
    (line,) = problems_of(load_config, write(tmp_path, "experiments: {sweep: {seeds: 10000}}\n"))
    # (1 reference + 4 models x 12 faulty conditions) x 10000 seeds x 36.5 s / 0.002 s
    assert "experiments.sweep.seeds: the sensor-error sweep would take 8.94e+09" in line
    (line,) = problems_of(load_config, write(tmp_path, "experiments: {recall: {poses: 100000,"
                                                      " steps: 10000}}\n"))
    assert line.startswith(f"{tmp_path / 'c.yaml'}: experiments.recall.poses: the recall "
                           "experiment would take")


def test_path_samples_are_bounded(tmp_path):
    lines = problems_of(load_config, write(tmp_path, """
        simulation: {recall_steps: 100000, phase_s: 10.0, timestep_s: 0.01, control_substeps: 1,
                     path_every_s: 0.01}
        experiments: {sweep: {seeds: 1, counts: [0], intervals: []}}
        """))
    assert lines[0].startswith(f"{tmp_path / 'c.yaml'}: simulation.recall_steps: a simulation "
                               "run would record 1e+08 path samples"), lines


def test_default_is_well_inside_the_work_bound(config):
    for _what, episodes, seconds in cfgmod.run_sizes(config).values():
        assert episodes * seconds / config.simulation.timestep_s < cfgmod.MAX_PHYSICS_STEPS / 30


def test_problem_lines_are_capped(tmp_path):
    body = "gaits: [" + ", ".join(["{name: 1, patterns: 2, distance_m: x, legs: 3}"] * 16) + "]\n"
    lines = problems_of(load_config, write(tmp_path, body))
    assert len(lines) == reading.MAX_PROBLEMS + 1
    assert lines[-1].endswith("more problems")


def test_a_key_with_line_breaks_stays_one_line(tmp_path):
    line = one_line(write(tmp_path, '"bad\\nkey\\u2028x": 1\n'))
    assert "bad\\nkey\\u2028x: unknown key" in line


def test_a_long_unknown_key_is_cut(tmp_path):
    line = one_line(write(tmp_path, "k" * 1000 + ": 1\n"))
    assert "unknown key" in line and "k" * 37 + "..." in line


def test_hardware_loaders_share_the_limits(tmp_path):
    path = write(tmp_path, billion_laughs())
    assert "more than 20000 values" in one_line(path, read_yaml_mapping)
    assert "duplicate key" in one_line(write(tmp_path, "a: 1\na: 2\n"), read_yaml_mapping)


# -- the ranges: every number bounded, every list and name capped, all documented ---------------


def _walk_schema(schema, defs, path, out):
    if "$ref" in schema:
        _walk_schema(defs[schema["$ref"].split("/")[-1]], defs, path, out)
        return
    for option in schema.get("anyOf", []):
        _walk_schema(option, defs, path, out)
    kind = schema.get("type")
    if "enum" in schema or "const" in schema:
        return
    if kind in ("number", "integer"):
        out.append((path, ("minimum" in schema or "exclusiveMinimum" in schema)
                    and ("maximum" in schema or "exclusiveMaximum" in schema)))
    elif kind == "string":
        out.append((path, "maxLength" in schema))
    elif kind == "array":
        fixed = "prefixItems" in schema and schema.get("maxItems") == len(schema["prefixItems"])
        out.append((path + "[]", fixed or "maxItems" in schema))
        for i, item in enumerate(schema.get("prefixItems", [])):
            _walk_schema(item, defs, f"{path}[{i}]", out)
        if "items" in schema:
            _walk_schema(schema["items"], defs, path + "[]", out)
    elif kind == "object":
        for name, sub in schema.get("properties", {}).items():
            _walk_schema(sub, defs, f"{path}.{name}" if path else name, out)
        extra = schema.get("additionalProperties")
        if isinstance(extra, dict):
            keyed = "enum" in schema.get("propertyNames", {})
            out.append((path + ".*", keyed or "maxProperties" in schema))
            _walk_schema(extra, defs, path + ".*", out)


def _leaves():
    schema = ExperimentConfig.model_json_schema()
    out: list[tuple[str, bool]] = []
    _walk_schema(schema, schema.get("$defs", {}), "", out)
    return out


def test_every_number_list_and_name_is_bounded():
    leaves = _leaves()
    assert len(leaves) > 60
    unbounded = [path for path, bounded in leaves if not bounded]
    assert not unbounded


def test_docs_list_every_numeric_key():
    text = DOCS.read_text(encoding="utf-8")
    schema = ExperimentConfig.model_json_schema()
    numeric: list[tuple[str, bool]] = []
    _walk_schema(schema, schema["$defs"], "", numeric)
    keys = {path.split("[")[0].split(".*")[0] for path, _ in numeric}
    keys = {k for k in keys if k}
    missing = sorted(k for k in keys if f"`{k}`" not in text)
    assert not missing


# -- the whole class: random inputs never escape as anything but short ConfigError lines --------

SOURCE = "prop.yaml"
_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.integers(min_value=-(10**40), max_value=10**40),
    st.builds(pow, st.just(10), st.sampled_from([31, 4400, 5000])),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e-300, 1e300, -0.0]),
    st.text(max_size=30), st.text(alphabet="\n\r\x85\u2028 ab", max_size=5),
    st.just("x" * 10_000), st.binary(max_size=10),
)
_keys = st.one_of(st.text(max_size=12), st.integers(), st.sampled_from(
    ["seed", "memory", "layout", "gaits", "world", "start", "sensors", "simulation",
     "experiments", "center", "size", "position", "timestep_s", "legs", "patterns"]))
_values = st.recursive(
    _scalars,
    lambda children: st.one_of(st.lists(children, max_size=5),
                               st.dictionaries(_keys, children, max_size=5)),
    max_leaves=20,
)


def _paths(data, prefix=()):
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from _paths(value, (*prefix, i))


_DEFAULT = _default_mapping()
_DEFAULT_PATHS = list(_paths(_DEFAULT))[1:]


def _deep(depth):
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


@st.composite
def _mutated_default(draw):
    data = copy.deepcopy(_DEFAULT)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(_DEFAULT_PATHS))
        parent = data
        try:  # an earlier mutation may have replaced part of the path
            for part in path[:-1]:
                parent = parent[part]
            parent[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue
        if not isinstance(parent, dict | list):  # a string read by index: nothing to set
            continue
        choice = draw(st.integers(0, 4))
        if choice == 0:
            value = draw(_values)
        elif choice == 1:
            value = _deep(draw(st.integers(30, 3000)))
        elif choice == 2 and isinstance(parent, dict):
            parent[draw(_keys)] = draw(_values)
            continue
        elif choice == 3 and isinstance(parent, dict):
            del parent[path[-1]]
            continue
        else:
            value = draw(_scalars)
        parent[path[-1]] = value
    return data


def _check(call, *args):
    start = time.perf_counter()
    try:
        call(*args)
    except ConfigError as exc:
        assert exc.problems
        for line in exc.problems:
            assert isinstance(line, str) and line.startswith(f"{SOURCE}: "), line[:200]
            assert len(line) < 400 and len(line.splitlines()) == 1, line[:200]
            assert "\n" not in line and "\r" not in line
    assert time.perf_counter() - start < 2.0


_FAST = settings(max_examples=200, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@_FAST
@given(_mutated_default())
def test_property_mutated_default_mapping(data):
    _check(config_from_mapping, data, SOURCE)


@_FAST
@given(st.dictionaries(_keys, _values, max_size=6))
def test_property_random_mapping(data):
    _check(config_from_mapping, data, SOURCE)


_yaml_atoms = st.sampled_from([
    "seed", "memory", "start", "position", "world", "obstacles", "center", ":", ": ", "- ",
    "\n", "  ", "[", "]", "{", "}", ",", "&a ", "*a", "<<: ", ".nan", ".inf", "-.inf", "true",
    "1e-12", "9" * 40, "0x" + "f" * 40, "!!int ", "!!float ", "!!binary ", "!!timestamp ",
    "!!python/object:os.system ", "2001-13-45", "'", '"', "\\u2028", "#", "? ", "|", ">",
    "---\n", "...\n", "%YAML 1.1\n", "\t", "\x00", "\ufeff", "é", "1", "0.5", "-1", "null",
])


@settings(max_examples=200, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(_yaml_atoms, max_size=40).map("".join))
def test_property_random_yaml_text(tmp_path, text):
    path = tmp_path / SOURCE
    path.write_text(text, encoding="utf-8")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        _check(load_config, SOURCE)
        _check(read_yaml_mapping, SOURCE)
    finally:
        os.chdir(cwd)



def test_a_path_no_system_call_takes_is_one_line():
    (line,) = problems_of(load_config, "bad\x00name.yaml")
    assert "cannot be read" in line and "\x00" not in line
