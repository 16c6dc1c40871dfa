"""The tables the docs quote, rerun as run folders with their targets as claims (`hexgait
check` recomputes them): `robustness` (docs/robustness.md) and `noise-table`
(docs/noise_table.md). Thin: the measurements live in hexgait.study.experiments.robustness,
robustness_run and noise."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import (
    ConfigArg,
    LabelOpt,
    OutOpt,
    QuietOpt,
    SeedOpt,
    SetOpt,
    fail,
    labelled,
    load_config,
    new_app,
    with_run_options,
)
from hexgait.cli.common import progress as _progress

app = new_app()

MAX_SEEDS = 10_000


def _whole(option: str, text: str, lo: int, hi: int) -> int:
    """An option's whole number, or exit 2 with one line naming the option and the range."""
    try:
        value = int(text.strip())
    except ValueError:
        value = None
    if value is None or not lo <= value <= hi:
        raise fail(f"{option} {text!r}: expected a whole number from {lo} to {hi}", 2)
    return value


def _run(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except KeyboardInterrupt:
        typer.echo("interrupted: finished work is on disk; the manifest says INCOMPLETE",
                   err=True)
        raise typer.Exit(130) from None
    except OSError as exc:
        raise fail(str(exc), 1) from None


@app.command()
def robustness(
    configs: Annotated[list[Path] | None, typer.Argument(
        metavar="CONFIG", help="YAML configs (layouts), each laid over the embedded "
                                    "default and measured into its own run folder; none: the "
                                    "default.", show_default=False)] = None,
    targets: Annotated[str, typer.Option(
        "--targets", metavar="1,2,3,4", help="Which targets of docs/robustness.md to measure "
                                             "and claim, comma-separated.")] = "1,2,3,4",
    seeds: Annotated[str, typer.Option(
        "--seeds", metavar="N", help=f"Episodes (seeds 0..N-1) per condition, 1 to "
                                     f"{MAX_SEEDS}.")] = "30",
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
    quick: Annotated[bool, typer.Option("--quick", help="3 fixed pairs instead of 15 and a "
                                                        "sampled noise table (300).")] = False,
    out: OutOpt = Path("results"), quiet: QuietOpt = False,
) -> None:
    """docs/robustness.md's four targets (keeps walking, degrades gracefully, selects from
    anywhere, remembers well) for each layout: episodes.csv, noise.csv, patterns.csv,
    robustness.md and the targets as claims in the manifest."""
    n_seeds = _whole("--seeds", seeds, 1, MAX_SEEDS)
    from hexgait.study.experiments import robustness as rb
    from hexgait.study.experiments import robustness_run

    try:
        chosen = rb.parse_targets(targets)
    except ValueError as exc:
        raise fail(str(exc), 2) from None
    runs = []
    for path in configs or [None]:
        config, overrides = with_run_options(load_config(path), set_, seed)
        # the layout's name in the report: --label, else the file and the overrides
        name = label if label is not None else str(path) if path is not None else "default"
        if overrides and label is None:
            name += " " + " ".join(f"{k}={v}" for k, v in overrides.items())
        runs.append((config, name, path, overrides))
    from hexgait.gait.memory import GaitMemory

    results = []
    for config, name, path, overrides in runs:
        poses = len(rb.start_poses(GaitMemory.from_config(config)))
        with _progress(rb.total_recall_steps(config.simulation.recall_steps, chosen, poses), quiet,
                       "robustness", compile_kernels=True) as advance, \
                labelled(label, path, overrides):
            _path, result = _run(robustness_run.run_robustness, config, name, out,
                                 seeds=n_seeds, targets=chosen, quick=quick, progress=advance,
                                 echo=typer.echo)
        results.append(result)
    typer.echo("")
    typer.echo(robustness_run.report(results).rstrip("\n"))


@app.command("noise-table")
def noise_table(
    config: ConfigArg = None,
    max_flips: Annotated[str, typer.Option("--max-flips", metavar="N",
                                           help="Flipped cue elements, 0 to N.")] = "6",
    samples: Annotated[str, typer.Option("--samples", metavar="N",
                                         help="Random k-subsets per pattern where there are "
                                              "more (else every one).")] = "300",
    seed: Annotated[str, typer.Option("--seed", metavar="N",
                                      help="Seed of the random subsets (no episodes are "
                                           "run: not the config's seed).")] = "0",
    out: OutOpt = Path("results"),
    set_: SetOpt = None, label: LabelOpt = None,
) -> None:
    """docs/noise_table.md: each stored cue with 0..N elements flipped, recalled, for both
    learning rules: noise.csv, noise_table.md and target 4's noise thresholds as claims."""
    from hexgait.study.experiments import noise

    numbers = {key: _whole(f"--{key.replace('_', '-')}", text, *noise.LIMITS[key])
               for key, text in (("max_flips", max_flips), ("samples", samples),
                                 ("seed", seed))}
    cfg, overrides = with_run_options(load_config(config), set_, None)
    with labelled(label, config, overrides):
        _run(noise.run_noise_table, cfg, out, config_name=str(config) if config else None,
             echo=typer.echo, **numbers)
