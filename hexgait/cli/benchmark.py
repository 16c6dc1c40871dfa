"""`hexgait benchmark`: the controllers x terrains x sensor faults suite (docs/benchmark.md).
Thin: the suite, the grid and the tables live in hexgait.study.experiments.benchmark."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import (
    ExecutorOpt,
    LabelOpt,
    OutOpt,
    QuietOpt,
    SchedulerOpt,
    SeedOpt,
    SetOpt,
    ThreadsOpt,
    TimeoutOpt,
    WorkersOpt,
    fail,
    grid_run_errors,
    labelled,
)
from hexgait.cli.common import progress as _progress

app = typer.Typer(no_args_is_help=False, add_completion=False, pretty_exceptions_enable=False)


@app.command()
def benchmark(
    suite_file: Annotated[Path | None, typer.Argument(
        metavar="FILE", help="YAML benchmark suite; none: configs/benchmark/default.yaml.",
        show_default=False)] = None,
    seeds: Annotated[int | None, typer.Option("--seeds", min=1, max=10000,
                                              help="Seeds (episodes) per cell; default: the "
                                                   "suite's.", show_default=False)] = None,
    quick: Annotated[bool, typer.Option("--quick", help="The suite's tiny `quick` version "
                                                        "(for CI).")] = False,
    goal: Annotated[float | None, typer.Option("--goal", min=0.001, max=100.0,
                                               help="Success distance (m) along the start "
                                                    "heading; default: the suite's "
                                                    "experiments.grid.goal_m.",
                                               show_default=False)] = None,
    terrain: Annotated[list[str] | None, typer.Option(
        "--terrain", help="Run only this terrain of the suite (repeat for more); default: "
                          "all.", show_default=False)] = None,
    controller: Annotated[list[str] | None, typer.Option(
        "--controller", help="Run only this controller of the suite (repeat for more); "
                             "default: all.", show_default=False)] = None,
    fault: Annotated[list[str] | None, typer.Option(
        "--fault", help="Run only this fault condition of the suite (repeat for more); "
                        "default: all.", show_default=False)] = None,
    executor: ExecutorOpt = "local", scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None, timeout: TimeoutOpt = None,
    out: OutOpt = Path("results"), threads: ThreadsOpt = 0, quiet: QuietOpt = False,
    resume: Annotated[Path | None, typer.Option("--resume", help="Finish an interrupted "
                                                                 "benchmark in this run "
                                                                 "folder.")] = None,
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """Controllers x terrain ladders and worlds x sensor faults x seeds: success rates and
    progress with 95 % intervals per cell, and each cell against the reference controller
    seed by seed (benchmark.csv, cells.csv, benchmark.md, bar, paired and Pareto figures).
    --set and --seed lay keys over the suite's base config; a key a cell sets itself, and the
    suite's duration (simulation.recall_steps), stay the cell's."""
    from dataclasses import replace

    from hexgait.reading import ConfigError
    from hexgait.runs import RunFolderError
    from hexgait.study.engine.executors import ExecutorError, bind
    from hexgait.study.experiments import benchmark as bench

    overrides: dict = {}
    try:
        if resume is not None and (set_ or seed is not None or label is not None):
            raise fail("--set, --seed, --label: not with --resume (the run it finishes keeps "
                       "its suite and label)", 2)
        if resume is not None and suite_file is None and not (
                quick or seeds or goal or terrain or controller or fault):
            suite = bench.resume_suite(resume)
        else:
            suite = bench.load_suite(suite_file)
            if quick:
                suite = bench.quick_suite(suite)
            if terrain:
                suite = bench.only_terrains(suite, terrain)
            if controller:
                suite = bench.only_controllers(suite, controller)
            if fault:
                suite = bench.only_faults(suite, fault)
            if seeds is not None:
                suite = replace(suite, seeds=seeds)
            if goal is not None:
                suite = replace(suite, base={**suite.base,
                                                   "experiments.grid.goal_m": goal})
            if set_ or seed is not None:
                suite, overrides = _with_run_options(suite, set_, seed)
    except ConfigError as exc:
        raise fail(exc.problems[0] if exc.problems else str(exc), 2) from None
    except RunFolderError as exc:
        raise fail(_resume_error(resume, exc), 2) from None
    try:
        run_on = bind(executor, scheduler=scheduler, workers=workers, timeout_s=timeout,
                      echo=None if quiet else typer.echo)
    except ExecutorError as exc:
        raise fail(str(exc), 2) from None
    with _progress(bench.total_episodes(suite), quiet, "benchmark", unit="episodes",
                   compile_kernels=True) as advance, \
            grid_run_errors("benchmark.csv", lambda exc: _resume_error(resume, exc)), \
            labelled(label, suite_file, overrides):
        bench.run_benchmark(suite, out, resume=resume, threads=threads or None,
                            progress=advance, echo=typer.echo, executor=run_on,
                            print_report=not quiet)


def _with_run_options(suite, set_: list[str] | None, seed: int | None):
    """The suite with --set and --seed laid over its base (every cell's config), checked on
    the base as every command checks them (`with_run_options`); a key a cell sets too stays
    the cell's (the run checks every cell before it starts): (the suite, the overrides)."""
    from dataclasses import replace

    from hexgait.cli.common import with_run_options
    from hexgait.config import default_config, with_overrides

    base = with_overrides(default_config(), suite.base, f"{suite.source}: base")
    _, overrides = with_run_options(base, set_, seed)
    return replace(suite, base={**suite.base, **overrides}), overrides


def _resume_error(resume: Path | None, exc: Exception) -> str:
    """The message, naming --resume when it is about the run folder given there."""
    text = str(exc)
    return text if resume is None or text.startswith("--resume") else f"--resume {resume}: {text}"
