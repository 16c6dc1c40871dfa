"""The `hexgait` command line: a thin layer over the library, one file per family of
commands, composed here with `add_typer`. Heavy modules (numba, mujoco, matplotlib, serial)
are imported inside the commands so that `hexgait --help` stays fast."""

from __future__ import annotations

import os
import sys
from typing import Annotated

import typer

from hexgait.cli import (
    analysis,
    benchmark,
    experiments,
    grid,
    learn,
    memory,
    research,
    robot,
    seeing,
)

app = typer.Typer(
    name="hexgait",
    help="Associatron gait control of a six-legged robot (Sakai et al.).",
    no_args_is_help=True,
    add_completion=True,  # --install-completion / --show-completion for bash, zsh, fish
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        from hexgait import __version__

        typer.echo(f"hexgait {__version__}")
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Associatron gait control of a six-legged robot (Sakai et al.)."""

app.add_typer(memory.app)  # validate, config, patterns
app.add_typer(experiments.app)  # simulate, recall, sweep-sensor-errors, check
app.add_typer(robot.app)  # run-robot, virtual-robot, compare, firmware-header
app.add_typer(seeing.app)  # render, replay, export-world, compare-runs
app.add_typer(benchmark.app)  # benchmark
app.add_typer(grid.app)  # sweep (any config keys; local or Dask)
app.add_typer(research.app)  # robustness, noise-table (the docs' tables, with claims)
app.add_typer(analysis.app)  # tune-baseline, rough-gaits
app.add_typer(learn.app, name="learn")  # learn demo, learn search


#: Set to 1 to let an unexpected exception end the program with its traceback.
DEBUG_VARIABLE = "HEXGAIT_DEBUG"


def _terminate_as_interrupt() -> None:
    """SIGTERM (what `timeout`, SLURM and container stops send) ends a run as Ctrl-C does:
    the run folder is marked INCOMPLETE and sealed, and can be resumed; the robot is disarmed.
    SIGINT does so too even when hexgait was started with it ignored (a background job of a
    script inherits SIGINT ignored), so that `kill -INT` always reaches the safe stance."""
    import signal

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, interrupt)
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _check_environment() -> None:
    """The environment variables hexgait reads, checked before any command runs."""
    from hexgait.reading import ConfigError, thread_limit

    try:
        thread_limit()
    except ConfigError as exc:
        typer.echo(f"error: {exc.problems[0]}", err=True)
        sys.exit(2)


def main() -> None:
    """The `hexgait` program. Bad input is each command's one-line error (exit 2); an
    exception no command expected is a bug: one line naming it and the file that keeps its
    traceback, exit 3 (or the traceback itself with HEXGAIT_DEBUG=1)."""
    _terminate_as_interrupt()
    _check_environment()
    try:
        app()
    except Exception as exc:
        if os.environ.get(DEBUG_VARIABLE) == "1":
            raise
        typer.echo(f"error: internal error, {type(exc).__name__}: {_first_line(exc)} "
                   f"(traceback in {_save_traceback()}; {DEBUG_VARIABLE}=1 shows it; "
                   "please report it)", err=True)
        sys.exit(3)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    line = text[0] if text else ""
    return line if len(line) <= 200 else line[:197] + "..."


def _save_traceback() -> str:
    import tempfile
    import traceback

    fd, path = tempfile.mkstemp(prefix="hexgait-traceback-", suffix=".txt")
    with os.fdopen(fd, "w") as handle:
        traceback.print_exc(file=handle)
    return path
