"""The `hexgait` command line: a thin layer over the library, one file per family of
commands, composed here with `add_typer`. Heavy modules (numba, mujoco, matplotlib, serial)
are imported inside the commands so that `hexgait --help` stays fast."""

from __future__ import annotations

import typer

from hexgait.cli import experiments, memory, robot

app = typer.Typer(
    name="hexgait",
    help="Associatron gait control of a six-legged robot (Sakai et al.).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(memory.app)  # validate, config, patterns
app.add_typer(experiments.app)  # simulate, recall, sweep-sensor-errors, check
app.add_typer(robot.app)  # run-robot, virtual-robot, compare, firmware-header


def main() -> None:
    app()
