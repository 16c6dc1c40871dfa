"""`hexgait learn search`: a gait for a terrain learned by trial and error in simulation
(docs/learning_search.md). Thin: the search is hexgait.study.experiments.learn_search; this
file defines the plain function `search`, registered by the `learn` family of commands.

Every option is read here and checked by the library before anything runs, so bad input is
one line naming the option, the value and what is allowed (exit 2), never a traceback."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import (
    ExecutorOpt,
    LabelOpt,
    OutOpt,
    QuietOpt,
    SchedulerOpt,
    fail,
    labelled,
    run_or_fail,
)

_N = "N"


def _number(option: str, text: str | None, kind: type, default: float | int | None):
    """The option's value as `kind`, or exit 2 with one line; None text: the default."""
    if text is None:
        return default
    try:
        value = kind(text)
    except ValueError:
        allowed = "an integer" if kind is int else "a number"
        raise fail(f"{option} {text!r}: {allowed}", 2) from None
    if not math.isfinite(value):
        raise fail(f"{option} {text!r}: a finite number", 2)
    return value


def search(
    terrain: Annotated[str | None, typer.Option(
        "--terrain", metavar="NAME", help="The terrain to learn a gait for: a terrain of the "
        "suite (its ladder levels too, e.g. steps_up_1.5x).", show_default=False)] = None,
    budget: Annotated[str | None, typer.Option(
        "--budget", metavar=_N, help="Episodes the search may walk (the cue's calibration, "
        "2 x --seeds, comes on top).", show_default=False)] = None,
    base: Annotated[Path | None, typer.Option(
        "--base", metavar="FILE", help="The base memory's config (its gaits stay; the new one "
        "is stored beside them); default: the embedded default.", show_default=False)] = None,
    suite: Annotated[Path | None, typer.Option(
        "--suite", metavar="FILE", help="The benchmark suite the terrain, its duration and "
        "goal come from; default: configs/benchmark/default.yaml.", show_default=False)] = None,
    seed: Annotated[str | None, typer.Option(
        "--seed", metavar=_N, help="CMA-ES's seed (its cma seed is N + 1) [default: 0].",
        show_default=False)] = None,
    start: Annotated[str, typer.Option(
        "--start", help="The first point: walking (the base's walking gait lifted high), "
        "random (the first storable of uniform points seeded by --seed) or center (the "
        "middle of the parameters).")] = "walking",
    seeds: Annotated[str | None, typer.Option(
        "--seeds", metavar=_N, help="Training episodes per candidate [default: 10].",
        show_default=False)] = None,
    first_seed: Annotated[str | None, typer.Option(
        "--first-seed", metavar=_N, help="The first training seed [default: 100; the "
        "held-out benchmark uses 500..].", show_default=False)] = None,
    terrain_seed: Annotated[str | None, typer.Option(
        "--terrain-seed", metavar=_N, help="world.terrain.seed while training [default: 1].",
        show_default=False)] = None,
    confirm_top: Annotated[str | None, typer.Option(
        "--confirm-top", metavar=_N, help="Best tables walked again on the confirmation "
        "seeds [default: 3].", show_default=False)] = None,
    confirm_seeds: Annotated[str | None, typer.Option(
        "--confirm-seeds", metavar=_N, help="Confirmation seeds, after the training ones "
        "[default: 20].", show_default=False)] = None,
    popsize: Annotated[str | None, typer.Option(
        "--popsize", metavar=_N, help="Candidates a generation [default: 0, cma's "
        "4 + 3 ln(dimension)].", show_default=False)] = None,
    patience: Annotated[str | None, typer.Option(
        "--patience", metavar=_N, help="Generations without a better best before a restart "
        "from a new random point with twice the population (IPOP; 0: never) [default: 6].",
        show_default=False)] = None,
    sigma: Annotated[str | None, typer.Option(
        "--sigma", metavar="X", help="CMA-ES's first step in the unit box of the parameters "
        "[default: 0.25].", show_default=False)] = None,
    save: Annotated[Path | None, typer.Option(
        "--save", metavar="FILE", help="Also write the learned config here (e.g. "
        "configs/learned/steps_up_1.5x_search.yaml).", show_default=False)] = None,
    out: OutOpt = Path("results"),
    executor: ExecutorOpt = "local",
    scheduler: SchedulerOpt = None,
    workers: Annotated[str | None, typer.Option(
        "--workers", metavar=_N, help="LocalCluster worker processes (--executor dask "
        "without a scheduler).", show_default=False)] = None,
    timeout: Annotated[str | None, typer.Option(
        "--timeout", metavar="S", help="Seconds to reach the Dask scheduler and get a worker "
        "(default 30).", show_default=False)] = None,
    threads: Annotated[str | None, typer.Option(
        "--threads", metavar=_N, help="Batch-physics threads of a local chunk (0: all "
        "cores) [default: 1].", show_default=False)] = None,
    quiet: QuietOpt = False,
    label: LabelOpt = None,
) -> None:
    """Learn a gait for a terrain by trial and error in simulation (CMA-ES over a phase
    table, the high lift and the cue's weight), stored beside the base memory's gaits and
    selected by a cue learned from what the sensors report there: learned.yaml, the
    search's history and its tables in a run folder (docs/learning_search.md)."""
    from hexgait.study.engine.executors import ExecutorError
    from hexgait.study.experiments import learn_search as ls
    from hexgait.study.experiments.learn_record import OPTIONS

    if terrain is None:
        raise fail("--terrain: required, the name of a terrain of the suite (e.g. "
                   "steps_up_1.5x)", 2)
    if budget is None:
        raise fail("--budget: required, the episodes the search may walk (e.g. 2000)", 2)
    defaults = ls.SearchSettings(terrain=terrain, budget=0)
    numbers = {"budget": (budget, int), "seed": (seed, int), "seeds": (seeds, int),
               "first_seed": (first_seed, int), "terrain_seed": (terrain_seed, int),
               "confirm_top": (confirm_top, int), "confirm_seeds": (confirm_seeds, int),
               "popsize": (popsize, int), "patience": (patience, int),
               "sigma0": (sigma, float)}
    values = {name: _number(OPTIONS[name], text, kind,
                            getattr(defaults, name)) for name, (text, kind) in numbers.items()}
    n_workers = _number("--workers", workers, int, None)
    if n_workers is not None and not 1 <= n_workers <= 1024:
        raise fail(f"--workers {workers!r}: an integer 1..1024", 2)
    timeout_s = _number("--timeout", timeout, float, None)
    if timeout_s is not None and not 0.1 <= timeout_s <= 86400:
        raise fail(f"--timeout {timeout!r}: a number of seconds 0.1..86400", 2)
    n_threads = _number("--threads", threads, int, 1)
    if not 0 <= n_threads <= 1024:
        raise fail(f"--threads {threads!r}: an integer 0..1024 (0: all cores)", 2)
    settings = ls.SearchSettings(terrain=terrain, start=start,
                                 base=None if base is None else str(base),
                                 suite=None if suite is None else str(suite), **values)
    echo = (lambda _: None) if quiet else typer.echo
    found: list[Path] = []
    # the search's own options (--seed: CMA-ES's) make it reproducible from its manifest
    with labelled(label, None, {}, terrain):
        run_or_fail(lambda: found.append(ls.run_search(
            settings, out, save=save, executor=executor, scheduler=scheduler,
            workers=n_workers, timeout_s=timeout_s, threads=n_threads or None, echo=echo)[0]),
            (ExecutorError,))
    path = found[0]
    if quiet:
        typer.echo(str(path / "learned.yaml"))
