"""The README lists every command of the composed CLI (the leaves of its click command tree,
`learn search` included) with the shared options it takes (--set, --seed, --label), its
feature list names the commands that show runs, and its Documentation section links every
docs/*.md (issue 25)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import typer

from hexgait.cli import app

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SHARED = ("--set", "--seed", "--label")
SHOWN_IN_FEATURES = ("render", "replay", "export-world", "compare-runs", "sweep", "benchmark")


def cli_commands() -> dict[str, set[str]]:
    """{full command name ("learn search"): its option names} for every leaf command."""
    found: dict[str, set[str]] = {}

    def walk(group: Any, prefix: str) -> None:
        for name, command in group.commands.items():
            if getattr(command, "hidden", False):
                continue
            if hasattr(command, "commands"):  # a group (typer's own click)
                walk(command, f"{prefix}{name} ")
            else:
                found[f"{prefix}{name}"] = {o for p in command.params
                                            for o in getattr(p, "opts", [])}

    walk(typer.main.get_command(app), "")
    return found


def table_rows(text: str) -> dict[str, str]:
    """{command name: its synopsis} of the Commands table's rows (`hexgait NAME [ARGS]`)."""
    rows: dict[str, str] = {}
    for synopsis in re.findall(r"^\| `hexgait ([^`]*)` \|", text, flags=re.M):
        words = []
        for word in synopsis.split():
            if not re.fullmatch(r"[a-z][a-z-]*", word):
                break
            words.append(word)
        rows[" ".join(words)] = synopsis
    return rows


def readme_gaps(text: str) -> list[str]:
    """What the README text leaves out, one line each; [] when it is complete."""
    gaps = []
    rows = table_rows(text)
    for name, options in sorted(cli_commands().items()):
        if name not in rows:
            gaps.append(f"command {name!r}: no row in the Commands table")
            continue
        gaps += [f"command {name!r}: its row does not show {option}"
                 for option in SHARED if option in options and option not in rows[name]]
    gaps += [f"row {name!r}: no such command" for name in rows if name not in cli_commands()]
    features = text.split("## Quick start", 1)[0]
    gaps += [f"feature list: no `hexgait {name}`" for name in SHOWN_IN_FEATURES
             if f"`hexgait {name}`" not in features and f"hexgait\n  {name}" not in features]
    docs = text.split("## Documentation", 1)[1] if "## Documentation" in text else ""
    gaps += [f"Documentation: no docs/{path.name}" for path in sorted((ROOT / "docs")
                                                                          .glob("*.md"))
             if f"docs/{path.name}" not in docs]
    return gaps


def test_the_readme_lists_every_command_its_options_and_every_doc():
    commands = cli_commands()
    assert {"simulate", "sweep", "benchmark", "learn search", "learn demo",
            "compare-runs"} <= set(commands)
    assert readme_gaps(README.read_text(encoding="utf-8")) == []


def test_the_readme_check_catches_a_missing_command_option_and_doc():
    text = README.read_text(encoding="utf-8")
    without_sweep = "\n".join(line for line in text.splitlines()
                              if not line.startswith("| `hexgait sweep ["))
    assert readme_gaps(without_sweep) == ["command 'sweep': no row in the Commands table"]
    no_seed = text.replace("| `hexgait simulate [FILE] [--out DIR] [--render] [--quiet] "
                           "[--set KEY=VALUE ...] [--seed N]",
                           "| `hexgait simulate [FILE] [--out DIR] [--render] [--quiet] "
                           "[--set KEY=VALUE ...]")
    assert readme_gaps(no_seed) == ["command 'simulate': its row does not show --seed"]
    no_doc = text.replace("`docs/config.md`", "`the config reference`")
    assert readme_gaps(no_doc) == ["Documentation: no docs/config.md"]
    assert table_rows("| `hexgait learn search --terrain NAME` | x |") == {
        "learn search": "learn search --terrain NAME"}


def test_the_quick_start_commands_are_unchanged():
    text = README.read_text(encoding="utf-8")
    assert ("python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/hexgait "
            "simulate") in text
    assert ("<!-- test-command -->\n```sh\npython3 -m venv .venv && .venv/bin/pip install -e "
            "'.[test]' && .venv/bin/ruff check . && .venv/bin/python -m pytest -q -n auto "
            "--dist loadgroup --durations=15\n```") in text
