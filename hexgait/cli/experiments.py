"""The simulated experiments: `simulate`, `recall` (E1), `sweep-sensor-errors` (E3, E4) and
`check` (the claims of a run, for CI batch runs)."""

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
    new_app,
)
from hexgait.cli.common import progress as _progress

app = new_app()


@app.command()
def simulate(
    config: ConfigArg = None,
    out: Annotated[Path, typer.Option("--out", help="Parent folder of the new run folder.")
                   ] = Path("results"),
    render: Annotated[bool, typer.Option("--render", help="Also write snapshots.png and "
                                                          "video.mp4 (headless MuJoCo "
                                                          "renderer, EGL or OSMesa).")] = False,
    quiet: QuietOpt = False,
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """Walk the robot through the config in MuJoCo (default: the paper's basic motion)."""
    cfg, overrides = load_run_config(config, set_, seed)
    if render:
        from hexgait.study.views.video import (
            RenderUnavailable,
            VideoUnavailable,
            gl_backend,
            video_writer,
        )

        try:  # before a run folder is made: a missing writer or GL is found in a second
            video_writer()
            gl_backend()  # before mujoco is imported
        except (RenderUnavailable, VideoUnavailable) as exc:
            raise fail(f"--render: {exc}") from None
    from hexgait.study.experiments.simulate import simulate as run_simulation

    with _progress(cfg.simulation.recall_steps, quiet, "simulate",
                   compile_kernels=True) as advance, labelled(label, config, overrides):
        try:
            run_simulation(cfg, out, render=render, echo=typer.echo, progress=advance,
                           )
        except KeyboardInterrupt:
            typer.echo("interrupted: the run folder keeps the finished steps (status "
                       "INCOMPLETE)", err=True)
            raise typer.Exit(130) from None
        except Exception as exc:
            from hexgait.sim.model import ModelNotFoundError

            if isinstance(exc, ModelNotFoundError | RuntimeError | OSError | ValueError):
                typer.echo(f"error: {_one_line(exc)}", err=True)
                raise typer.Exit(1) from None
            raise


def _one_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


ResumeOpt = Annotated[Path | None, typer.Option(
    "--resume", help="Finish an interrupted run in this run folder (its config, unless a "
                     "CONFIG is given: then it must be the same).")]


def _config_or_resumed(config: Path | None, resume: Path | None, set_: list[str] | None,
                       seed: int | None, label: str | None):
    """(the config, the overrides): the CONFIG with --set and --seed, or without one the
    config of the run folder given to --resume (which keeps its config and label)."""
    if resume is not None and (set_ or seed is not None or label is not None):
        given = "--set" if set_ else "--seed" if seed is not None else "--label"
        raise fail(f"{given}: not with --resume (the run it finishes keeps its config and "
                   "label)", 2)
    if resume is not None and config is None:
        from hexgait.runs import MANIFEST, RunFolderError, read_manifest
        from hexgait.study.engine.records import manifest_config

        try:
            return manifest_config(read_manifest(resume), str(resume / MANIFEST)), {}
        except RunFolderError as exc:
            raise fail(f"--resume {resume}: {exc}", 2) from None
    return load_run_config(config, set_, seed)


def _resume_message(resume: Path | None):
    def message(exc: Exception) -> str:
        text = str(exc)
        return text if resume is None or text.startswith("--resume") else \
            f"--resume {resume}: {text}"

    return message


@app.command()
def recall(config: ConfigArg = None, out: OutOpt = Path("results"), threads: ThreadsOpt = 0,
           quiet: QuietOpt = False, executor: ExecutorOpt = "local",
           scheduler: SchedulerOpt = None, workers: WorkersOpt = None,
           timeout: TimeoutOpt = None, resume: ResumeOpt = None, set_: SetOpt = None,
           seed: SeedOpt = None, label: LabelOpt = None) -> None:
    """Paper E1 (Fig. 5): closed-loop recall from random initial poses."""
    cfg, overrides = _config_or_resumed(config, resume, set_, seed, label)
    from hexgait.study.engine.executors import bind
    from hexgait.study.experiments.recall import run_recall, total_episodes

    with grid_run_errors("similarity.csv", _resume_message(resume)):
        run_on = bind(executor, scheduler=scheduler, workers=workers, timeout_s=timeout,
                      echo=None if quiet else typer.echo)
        with _progress(total_episodes(cfg), quiet, "recall", unit="poses",
                       compile_kernels=True) as advance, labelled(label, config, overrides):
            run_recall(cfg, out, threads=threads or None, progress=advance, echo=typer.echo,
                       resume=resume, executor=run_on)


@app.command("sweep-sensor-errors")
def sweep_sensor_errors(
    config: ConfigArg = None, out: OutOpt = Path("results"), threads: ThreadsOpt = 0,
    quiet: QuietOpt = False, executor: ExecutorOpt = "local", scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None, timeout: TimeoutOpt = None, resume: ResumeOpt = None,
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """Paper E3 and E4 (Figs. 7, 8): touch-sensor faults by count and by interval, under
    each fault model (periodic, random, burst, stuck)."""
    cfg, overrides = _config_or_resumed(config, resume, set_, seed, label)
    from hexgait.study.engine.executors import bind
    from hexgait.study.experiments.sensor_sweep import run_sweep, total_episodes

    # the batches of conditions run here or on a Dask cluster, same files either way
    with grid_run_errors("episodes/", _resume_message(resume)):
        run_on = bind(executor, scheduler=scheduler, workers=workers, timeout_s=timeout,
                      echo=None if quiet else typer.echo)
        with _progress(total_episodes(cfg), quiet, "sweep", unit="episodes",
                       compile_kernels=True) as advance, labelled(label, config, overrides):
            run_sweep(cfg, out, resume=resume, threads=threads or None, progress=advance,
                      echo=typer.echo, executor=run_on)


@app.command()
def check(run_dir: Annotated[Path, typer.Argument(help="A run folder.")]) -> None:
    """Verify a run folder: every file against the SHA-256 its manifest recorded, and every
    claim of the command recomputed from its data file.

    Exit 0 when everything is verified, 1 (one line per failure) when a file or claim fails
    or the run did not complete, 2 (one line) when the folder is not a hexgait run or its
    manifest is malformed."""
    from hexgait.study.experiments.registry import check_run

    code, lines = check_run(run_dir)
    for line in lines:
        typer.echo(line, err=code != 0)
    if code == 0:
        missed = f"; {len(lines)} research target(s) not met, as recorded" if lines else ""
        typer.echo(f"{run_dir}: every file and every claim verified{missed}")
    raise typer.Exit(code)
