"""docs/config.md's key reference is generated from the config models and the committed file
is as generated; `hexgait config --reference` and `--schema` print the reference and a JSON
Schema that the shipped configs satisfy and a typo or an out-of-range value does not
(issue 25)."""

from __future__ import annotations

import json
import typing
from pathlib import Path

import pytest
import yaml
from pydantic import BaseModel
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.config import (
    ExperimentConfig,
    SimulationConfig,
    default_config_text,
    example_config_text,
    example_names,
)
from hexgait.config_docs import (
    BEGIN,
    END,
    config_schema,
    key_rows,
    reference_markdown,
    source_comments,
    splice,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def model_keys(model: type[BaseModel], prefix: str = "") -> set[str]:
    """Every dotted key of the models, found from their annotations (not from the schema the
    reference is made of): a list of models as `key[]`, a mapping of them as `key.<name>`."""
    keys: set[str] = set()
    for name, info in model.model_fields.items():
        key = f"{prefix}.{name}" if prefix else name
        keys.add(key)
        for inner, shape in _models_in(info.annotation):
            below = {"tuple": f"{key}[]", "dict": f"{key}.<name>"}.get(shape, key)
            keys |= model_keys(inner, below)
    return keys


def _models_in(annotation, shape: str = ""):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation, shape
        return
    origin = typing.get_origin(annotation)
    inner_shape = {tuple: "tuple", dict: "dict"}.get(origin, shape)
    for arg in typing.get_args(annotation):
        yield from _models_in(arg, inner_shape)


def test_the_committed_reference_is_the_generated_one():
    text = DOC.read_text(encoding="utf-8")
    assert text.count(BEGIN) == 1 and text.count(END) == 1
    assert splice(text, reference_markdown()) == text, (
        "docs/config.md differs from the config models: run python scripts/config_docs.py")
    # the prose around the generated part is kept
    assert "## Reading rules" in text and "## The size of a run" in text
    assert "yaml-language-server: $schema=" in text


def test_a_stale_reference_is_caught():
    text = DOC.read_text(encoding="utf-8")
    stale = text.replace("| `simulation.recall_steps` | integer 1..100000 |",
                         "| `simulation.recall_steps` | integer 1..1000 |")
    assert stale != text
    assert splice(stale, reference_markdown()) == text != stale
    with pytest.raises(ValueError, match="markers"):
        splice("# no markers", reference_markdown())


def test_every_key_of_the_models_has_a_row_with_its_range_default_and_description():
    rows = {key: (allowed, default, text) for _, _, _, section in key_rows()
            for key, allowed, default, text in section}
    sections = {prefix for prefix, _, _, _ in key_rows()}
    keys = model_keys(ExperimentConfig)
    assert len(keys) > 180
    assert sorted(k for k in keys if k not in rows and k not in sections) == []
    assert sorted(k for k in rows if k not in keys) == []
    # every plain key says what it does
    assert sorted(k for k, (_, _, text) in rows.items() if not text) == []
    assert rows["simulation.recall_steps"] == ("integer 1..100000", "`120`",
                                               "Recalls (control steps) of one episode.")
    assert rows["memory.recall"][0] == "`iterated` or `clamped` or `nearest`"
    assert rows["world.terrain.size_m"][:2] == ("[(0..40], (0..40]]", "`[4.0, 4.0]`")
    assert rows["world.terrain.seed"][0] == "null or integer 0..4294967295"
    assert rows["gaits[].side"][:2] == ("integer -1..1", "`0`")  # a list item: the model's
    line = ("| `simulation.recall_steps` | integer 1..100000 | `120` | Recalls (control "
            "steps) of one episode. |")
    assert line in reference_markdown()


def test_descriptions_come_from_the_models_source_comments():
    comments = source_comments(SimulationConfig)
    assert comments["recall_steps"] == "Recalls (control steps) of one episode."
    schema = config_schema()
    sim = schema["$defs"]["SimulationConfig"]["properties"]["recall_steps"]
    assert (sim["description"], sim["minimum"], sim["maximum"]) == (
        comments["recall_steps"], 1, 100000)


def _run(*args: str):
    return CliRunner().invoke(app, list(args))


def test_the_cli_prints_the_reference_and_the_schema():
    result = _run("config", "--reference")
    assert result.exit_code == 0 and result.stdout == reference_markdown()
    result = _run("config", "--schema")
    assert result.exit_code == 0
    assert json.loads(result.stdout) == config_schema()
    result = _run("config", "--schema", "--reference")
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: --example, --reference and --schema: give one of "
                                      "them")


def _resolve(schema, node):
    ref = node.get("$ref")
    return schema["$defs"][ref.rsplit("/", 1)[-1]] if ref else node


def _structure_problems(schema, node, value, where="") -> list[str]:
    """Without jsonschema: every key of `value` is a property of its section in the schema."""
    node = _resolve(schema, node)
    if "anyOf" in node:
        options = [_resolve(schema, o) for o in node["anyOf"] if o.get("type") != "null"]
        node = next((o for o in options if "properties" in o), options[0] if options else {})
    if isinstance(value, dict) and "properties" in node:
        problems = [f"{where}.{k}" for k in value if k not in node["properties"]]
        for k, v in value.items():
            if k in node["properties"]:
                problems += _structure_problems(schema, node["properties"][k], v, f"{where}.{k}")
        return problems
    return []


def _errors(schema, data) -> list[str]:
    try:
        import jsonschema
    except ImportError:
        return _structure_problems(schema, schema, data)
    validator = jsonschema.Draft202012Validator(schema)
    return [f"{'.'.join(map(str, e.absolute_path))}: {e.message}"
            for e in validator.iter_errors(data)]


def test_the_schema_accepts_the_default_and_every_example_and_refuses_mistakes():
    schema = config_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert all("required" not in d for d in schema["$defs"].values())
    assert _errors(schema, yaml.safe_load(default_config_text())) == []
    names = example_names()
    assert len(names) > 10
    for name in names:
        assert _errors(schema, yaml.safe_load(example_config_text(name))) == [], name
    typo = {"simulation": {"recall_stepz": 4}}
    assert _errors(schema, typo) != []
    # the check without jsonschema: unknown keys, through lists' and mappings' sections
    assert _structure_problems(schema, schema, typo) == [".simulation.recall_stepz"]
    assert _structure_problems(schema, schema, yaml.safe_load(default_config_text())) == []
    try:
        import jsonschema
    except ImportError:
        return
    jsonschema.Draft202012Validator.check_schema(schema)  # a valid schema for editors
    assert _errors(schema, {"simulation": {"recall_steps": 0}}) == [
        "simulation.recall_steps: 0 is less than the minimum of 1"]
    assert _errors(schema, {"memory": {"recall": "sideways"}}) == [
        "memory.recall: 'sideways' is not one of ['iterated', 'clamped', 'nearest']"]
