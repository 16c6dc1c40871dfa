"""`hexgait sweep`: any dotted config keys x seeds, here or on a Dask cluster (docs/cluster.md).
Thin: the grid, the summaries and the figures live in hexgait.study.experiments.grid_sweep."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import (
    ConfigArg,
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
    load_run_config,
)
from hexgait.cli.common import progress as _progress

app = typer.Typer(no_args_is_help=False, add_completion=False, pretty_exceptions_enable=False)


@app.command()
def sweep(
    config_path: ConfigArg = None,
    grid: Annotated[list[str] | None, typer.Option(
        "--grid", metavar="KEY=V1,V2,...",
        help="A dotted config key and its values (YAML, comma-separated); repeat for more "
             "keys: the sweep is their Cartesian product.", show_default=False)] = None,
    seeds: Annotated[int, typer.Option("--seeds", min=1, max=10000,
                                       help="Episodes (seeds 0..N-1) per grid point.")] = 5,
    metric: Annotated[list[str] | None, typer.Option(
        "--metric", help="Metric(s) for the table and the figures (default progress_m); "
                         "every metric is in sweep.csv and summary.csv.",
        show_default=False)] = None,
    chunk_size: Annotated[int, typer.Option("--chunk-size", min=1, max=10000,
                                            help="Seeds per chunk (one batch, one task).")] = 10,
    executor: ExecutorOpt = "local", scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None, timeout: TimeoutOpt = None,
    out: OutOpt = Path("results"), threads: ThreadsOpt = 0, quiet: QuietOpt = False,
    resume: Annotated[Path | None, typer.Option("--resume", help="Finish an interrupted "
                                                                 "sweep in this run folder "
                                                                 "(its grid and seeds).")] = None,
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """Sweep any config keys: every combination of the --grid values x --seeds episodes, with
    the standard metrics per episode (sweep.csv), per point with 95 % intervals (summary.csv,
    summary.md) and a figure per key."""
    from hexgait.study.experiments import grid_sweep as gridsweep

    if resume is not None and (grid or config_path is not None or set_ or seed is not None
                               or label is not None):
        raise fail("--resume takes the grid, seeds, config and label of the run it finishes; "
                   "give no FILE, --grid, --set, --seed or --label with it", 2)
    overrides: dict = {}
    with grid_run_errors("sweep.csv"):
        if resume is not None:
            plan = gridsweep.resume_plan(resume)
        else:
            base, overrides = load_run_config(config_path, set_, seed)
            plan = gridsweep.SweepPlan(base, gridsweep.parse_grid(grid or []), seeds,
                                       chunk_size, gridsweep.check_metrics(metric or [], base))
    total = int(len(plan.grid.points()) * plan.seeds)
    with _progress(total, quiet, "sweep", unit="episodes", compile_kernels=True) as advance, \
            grid_run_errors("sweep.csv"), labelled(label, config_path, overrides):
        gridsweep.run_sweep(plan, out, resume=resume, threads=threads or None,
                            executor=executor, scheduler=scheduler, workers=workers,
                            timeout_s=timeout, progress=advance, echo=typer.echo,
                            announce=not quiet)
