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
) -> None:
    """Print the embedded default config as YAML (start a new config from it), or one of the
    example configs shipped with hexgait."""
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
