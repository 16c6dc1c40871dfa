"""What every command family of the CLI shares: the argument and option types, one-line
errors with an exit code, loading a config, the progress bar. Imports only typer."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

ConfigArg = Annotated[
    Path | None,
    typer.Argument(help="YAML experiment config, laid over the embedded default; "
                        "none: the default.", show_default=False),
]
OutOpt = Annotated[Path, typer.Option("--out", help="Parent folder of the new run folder.")]
MAX_THREADS = 1024
ThreadsOpt = Annotated[int, typer.Option("--threads", min=0, max=MAX_THREADS,
                                         help="Threads for the batch physics (0: the config's, "
                                              "else all cores; at most 1024).")]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress bar (for CI).")]
ExecutorOpt = Annotated[str, typer.Option("--executor", help="local (this machine's threads) "
                                                             "or dask (docs/cluster.md).")]
SchedulerOpt = Annotated[str | None, typer.Option(
    "--scheduler", help="Dask scheduler address (default: DASK_SCHEDULER_ADDRESS; none: a "
                        "LocalCluster).", show_default=False)]
WorkersOpt = Annotated[int | None, typer.Option(
    "--workers", min=1, max=1024, help="LocalCluster worker processes (--executor dask without "
                                       "a scheduler).", show_default=False)]
TimeoutOpt = Annotated[float | None, typer.Option(
    "--timeout", min=0.1, max=86400.0, help="Seconds to reach the Dask scheduler and get a "
                                            "worker (default 30).", show_default=False)]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", metavar="KEY=VALUE",
    help="Set a dotted config key over the config (repeatable; the value read as YAML: a "
         "number, a word, a flow list), e.g. --set simulation.recall_steps=40; checked as a "
         "config file is. Recorded in the manifest (overrides).", show_default=False)]
SeedOpt = Annotated[int | None, typer.Option(
    "--seed", metavar="N",
    help="The config's seed (key `seed`, 0..4294967295): the root of every episode's seed "
         "(episode s: (seed, s)) and of world.terrain.seed and world.obstacle_field.seed "
         "while those are null. Same as --set seed=N.", show_default=False)]
LabelOpt = Annotated[str | None, typer.Option(
    "--label", metavar="TEXT",
    help="The run's name, in its manifest, compare-runs, tables and figure titles "
         "(default: the config file's stem; `default` for the embedded default).",
    show_default=False)]
CalibrationOpt = Annotated[
    Path | None,
    typer.Option("--calibration", help="Folder with servos.yaml, distance.yaml, board.yaml "
                                       "(default: configs/calibration).", show_default=False),
]
HardwareOpt = Annotated[
    Path | None,
    typer.Option("--hardware", help="YAML link settings (configs/calibration/hardware.yaml "
                                    "lists them); default: built-in defaults.",
                 show_default=False),
]


def new_app(help_text: str | None = None) -> typer.Typer:
    """A Typer app as every family of commands makes it."""
    return typer.Typer(help=help_text, no_args_is_help=True, add_completion=False,
                       pretty_exceptions_enable=False)


def fail(message: str, code: int = 1) -> typer.Exit:
    """Print `error: message` on stderr; raise the returned Exit."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


def problems(exc: Any, code: int = 2) -> typer.Exit:
    """Print each of a ConfigError's problem lines; raise the returned Exit."""
    for line in exc.problems:
        typer.echo(f"error: {line}", err=True)
    return typer.Exit(code)


@contextmanager
def grid_run_errors(data_file: str, run_folder_message: Callable[[Exception], str] = str):
    """The one-line errors of a run on the grid engine (sweep, benchmark): bad input exit 2,
    the disk exit 1, Ctrl-C exit 130 with where the finished chunks are."""
    from hexgait.reading import ConfigError
    from hexgait.runs import RunFolderError
    from hexgait.study.engine.executors import ExecutorError

    try:
        yield
    except KeyboardInterrupt:
        typer.echo(f"interrupted: finished chunks are in {data_file}; resume with --resume "
                   "RUN_DIR (the manifest says INCOMPLETE)", err=True)
        raise typer.Exit(130) from None
    except ExecutorError as exc:
        raise fail(str(exc), 2) from None
    except ConfigError as exc:
        raise fail(exc.problems[0] if exc.problems else str(exc), 2) from None
    except RunFolderError as exc:
        raise fail(run_folder_message(exc), 2) from None
    except OSError as exc:
        raise fail(str(exc), 1) from None


def load_config(path: Path | None):
    """The config at `path` (None: the embedded default), or exit 2 with its problems."""
    from hexgait.config import load_config as load
    from hexgait.reading import ConfigError

    try:
        config = load(path)
    except ConfigError as exc:
        raise problems(exc) from None
    if config.world.terrain.kind != "flat" or config.world.obstacle_field is not None:
        # what only building the terrain or the obstacle field shows (an unreadable height
        # map, too many samples or boxes, boxes that do not fit) is reported here, as a
        # config problem of this file
        from hexgait.sim.model import robot_scale
        from hexgait.sim.terrain import generate
        from hexgait.sim.worlds import world_obstacles

        try:
            generate(config.world.terrain, config.start, config.seed, robot_scale())
            world_obstacles(config.world, config.start, config.seed, config.experiments.grid)
        except ConfigError as exc:
            source = str(path) if path is not None else "<embedded default>"
            raise problems(ConfigError([f"{source}: {line}" for line in exc.problems])) from None
    return config


def with_run_options(config, set_texts: list[str] | None, seed: int | None):
    """The loaded config with --set and --seed laid over it (`config.with_arguments`) and the
    overrides {dotted key: value}, or exit 2 with one line per problem, each naming the
    argument, the key, the bad value and what is allowed. Every command that runs episodes
    applies its options here, so all do it the same way."""
    from hexgait.config import with_arguments
    from hexgait.reading import ConfigError

    try:
        return with_arguments(config, set_texts or (), seed)
    except ConfigError as exc:
        raise problems(exc) from None


def load_run_config(path: Path | None, set_texts: list[str] | None, seed: int | None):
    """`load_config(path)` with --set and --seed applied (`with_run_options`): (the config,
    the overrides)."""
    return with_run_options(load_config(path), set_texts, seed)


def default_label(path: Path | None) -> str:
    """A run's label when --label is not given: the config (or suite) file's stem, or
    `default` for the embedded default."""
    return Path(path).stem if path is not None else "default"


def labelled(label: str | None, path: Path | None, overrides=None, default: str | None = None):
    """The block in which the command's runs are opened: each manifest records the label
    (--label, else `default`, else `default_label(path)`, cut to a label's length) and the
    overrides (`runs.labelled`); a bad --label exits 2 with one line."""
    from hexgait.runs import MAX_LABEL, label_problem
    from hexgait.runs import labelled as naming

    if label is not None and (problem := label_problem(label)):
        raise fail(f"--label {label!r}: {problem}", 2)
    if label is None:
        label = (default or default_label(path)).strip()[:MAX_LABEL] or "default"
        label = label if label.isprintable() else "default"
    return naming(label, overrides)


def progress_columns(unit: str) -> list:
    """The bar's columns: what it is, the bar, the finished count in `unit` (never a share of
    the work in flight), the time left."""
    from rich.progress import BarColumn, ProgressColumn, TextColumn
    from rich.text import Text

    class Count(ProgressColumn):
        def render(self, task):
            if task.total is None:
                return Text("")
            done = task.fields.get("finished", task.completed)  # shares in flight: not yet
            return Text(f"{int(done + 1e-6)}/{int(task.total)} {unit}")

    class TimeLeft(ProgressColumn):
        # rich's own estimate needs two updates within its window; a run whose work comes in
        # a few large pieces (chunks on a cluster) falls back to the whole run's rate so far
        def render(self, task):
            if task.total is None:
                return Text("")
            left = task.time_remaining
            if left is None and task.completed > 0 and task.elapsed:
                left = task.elapsed * max(task.total - task.completed, 0) / task.completed
            if left is None:
                return Text("eta -:--:--")
            minutes, seconds = divmod(int(left + 0.5), 60)
            hours, minutes = divmod(minutes, 60)
            return Text(f"eta {hours}:{minutes:02d}:{seconds:02d}")

    return [TextColumn("{task.description}"), BarColumn(), Count(), TimeLeft()]


def progress(total: int, quiet: bool, label: str, unit: str = "recall steps", *,
             compile_kernels: bool = False):
    """A rich progress bar (on stderr) over `total` `unit`, or nothing with --quiet. The sink
    it gives is called with what finished and, through `partial`, told shares of the work in
    flight (the engine's chunks: `study.engine.runner._InsideChunk`); the count shows only
    what finished, the time left is the rate so far. `compile_kernels`: first a status line
    "compiling numba kernels..." while they compile (or load from numba's cache), so that
    the bar starts when the episodes do."""
    from contextlib import nullcontext

    if quiet:
        return nullcontext(None)
    from rich.console import Console
    from rich.progress import Progress

    bar = Progress(*progress_columns(unit), transient=True, console=Console(stderr=True))

    class Sink:
        def __init__(self, task):
            self.task = task
            self.finished = 0.0

        def __call__(self, n: float) -> None:
            self.finished += n
            bar.update(self.task, advance=n, finished=self.finished)

        def partial(self, n: float) -> None:
            bar.advance(self.task, n)

    class _Bar:
        def __enter__(self):
            bar.__enter__()
            try:
                if compile_kernels:
                    from hexgait.gait.associatron import compile_kernels as compile_now

                    status = bar.add_task("compiling numba kernels...", total=None)
                    compile_now()
                    bar.remove_task(status)
                return Sink(bar.add_task(label, total=total))
            except BaseException:  # Ctrl-C while compiling: leave the terminal as it was
                bar.__exit__(None, None, None)
                raise

        def __exit__(self, *exc):
            return bar.__exit__(*exc)

    return _Bar()


def run_or_fail(work: Callable[[], Any], bad_input: tuple[type[Exception], ...] = ()) -> None:
    """A command's run with its one-line errors: bad input (`bad_input`, a ConfigError's first
    problem, an --out that cannot hold a run folder) exit 2, the disk exit 1, Ctrl-C exit 130
    (the run folder says INCOMPLETE)."""
    from hexgait.reading import ConfigError
    from hexgait.runs import RunFolderError

    try:
        work()
    except ConfigError as exc:
        raise fail(exc.problems[0] if exc.problems else str(exc), 2) from None
    except (RunFolderError, *bad_input) as exc:
        raise fail(str(exc), 2) from None
    except KeyboardInterrupt:
        typer.echo("interrupted: the run folder's manifest says INCOMPLETE", err=True)
        raise typer.Exit(130) from None
    except OSError as exc:
        raise fail(str(exc), 1) from None
