"""Commands about configs and the memory itself: `validate`, `config`, `patterns`."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import ConfigArg, fail, load_config, new_app

app = new_app()


@app.command()
def validate(config: Annotated[Path, typer.Argument(help="YAML config file to check.")]) -> None:
    """Check a config file; list every problem at once (exit 2) or say it is valid."""
    load_config(config)
    typer.echo(f"{config}: valid")


@app.command("config")
def show_config(
    example: Annotated[str | None, typer.Option("--example", help="Print a shipped example "
                                                "config instead (e.g. basic_motion, "
                                                "robust/walsh63); `list` lists them.",
                                                show_default=False)] = None,
    reference: Annotated[bool, typer.Option("--reference", help="Print the key reference "
                                            "instead (markdown: every dotted key, its type, "
                                            "range, default and description; "
                                            "docs/config.md).")] = False,
    schema: Annotated[bool, typer.Option("--schema", help="Print the JSON Schema of a config "
                                         "file instead (for editors: docs/config.md).")
                      ] = False,
) -> None:
    """Print the embedded default config as YAML (start a new config from it), one of the
    example configs shipped with hexgait, the key reference or the config's JSON Schema."""
    if sum([example is not None, reference, schema]) > 1:
        raise fail("--example, --reference and --schema: give one of them", 2)
    if reference or schema:
        from hexgait.config_docs import config_schema, reference_markdown

        sys.stdout.write(reference_markdown() if reference
                         else json.dumps(config_schema(), indent=2) + "\n")
        return
    if example is None:
        from hexgait.config import default_config_text

        sys.stdout.write(default_config_text())
        return
    from hexgait.config import example_config_text, example_names

    names = example_names()
    if example == "list":
        typer.echo("\n".join(names))
        return
    if example not in names:
        raise fail(f"--example {example}: no such example; one of: {', '.join(names)}", 2)
    sys.stdout.write(example_config_text(example))


@app.command()
def patterns(
    config: ConfigArg = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object: layout, patterns, "
                                                         "memory matrix, learning rule.")] = False,
) -> None:
    """Show the pattern layout, the stored patterns and a recall demo."""
    cfg = load_config(config)
    from hexgait.gait.memory import GaitMemory
    from hexgait.gait.report import patterns_json, patterns_text

    memory = GaitMemory.from_config(cfg)
    if as_json:
        typer.echo(json.dumps(patterns_json(memory)))
    else:
        typer.echo(patterns_text(memory))
