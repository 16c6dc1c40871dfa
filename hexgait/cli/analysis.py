"""The analyses a user reruns, each into a run folder with its table as CSV and markdown:
`tune-baseline` (docs/controllers.md) and `rough-gaits` (docs/rough.md). Thin: the
computation is in hexgait.study.experiments.benchmark_tuning and .rough_gaits."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import (
    LabelOpt,
    OutOpt,
    SeedOpt,
    SetOpt,
    fail,
    labelled,
    load_run_config,
    new_app,
    run_or_fail,
)

app = new_app()

@app.command("tune-baseline")
def tune_baseline(
    spec: Annotated[Path | None, typer.Option(
        "--spec", metavar="FILE", help="Tuning spec; default: configs/benchmark/tuning.yaml.",
        show_default=False)] = None,
    out: OutOpt = Path("results"),
    label: LabelOpt = None,
) -> None:
    """Tune every baseline of the spec with the same budget of episodes on its training
    terrains and seeds (one grid tuner): tuning.csv, tuning.md and tuned.yaml (the record to
    freeze as configs/benchmark/tuned.yaml) in a run folder; prints each best set
    (docs/controllers.md)."""
    from hexgait.reading import ConfigError
    from hexgait.study.engine.plan import first_problem
    from hexgait.study.experiments import benchmark_tuning

    path = spec if spec is not None else benchmark_tuning.default_spec_path()
    try:
        loaded = benchmark_tuning.load_spec(path)
        benchmark_tuning.plan_tuning(loaded)  # a bad entry: one line, before any folder
    except ConfigError as exc:
        raise fail(first_problem(exc), 2) from None
    with labelled(label, spec, {}):  # the spec's own keys set every config: no --set here
        run_or_fail(lambda: benchmark_tuning.run_tuning(loaded, out, path, echo=typer.echo))


@app.command("rough-gaits")
def rough_gaits(
    configs: Annotated[list[Path] | None, typer.Argument(
        metavar="FILE", help="Configs to compare; none: configs/rough/walsh_high.yaml and "
                                  "configs/robust/walsh63.yaml.", show_default=False)] = None,
    seeds: Annotated[int, typer.Option("--seeds", min=1, max=1000,
                                       help="Randomized episodes per terrain.")] = 10,
    steps: Annotated[int, typer.Option("--steps", min=1, max=100000,
                                       help="Recalls per episode.")] = 40,
    terrain: Annotated[list[str] | None, typer.Option(
        "--terrain", help="A terrain of the table (repeat for several); default: all of "
                          "them.", show_default=False)] = None,
    out: OutOpt = Path("results"),
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """The share of recalls per gait, the touch-against-lift readings, progress and falls of
    each config on flat and rough open ground: rough_gaits.csv, rough_gaits.md
    (docs/rough.md)."""
    from hexgait.study.experiments import rough_gaits as rough

    unknown = [t for t in terrain or [] if t not in rough.TERRAINS]
    if unknown:
        raise fail(f"--terrain {unknown[0]!r}: one of {', '.join(map(repr, rough.TERRAINS))}", 2)
    chosen = {t: rough.TERRAINS[t] for t in dict.fromkeys(terrain)} if terrain else None
    named = [(str(p), p) for p in configs] if configs else rough.default_configs()
    loaded, overrides = [], {}
    for name, path in named:  # --set and --seed over each config
        config, overrides = load_run_config(path, set_, seed)
        loaded.append((name, config))
    # one run folder for all the configs: named after them unless --label names it
    default = " vs ".join(Path(path).stem for _, path in named)
    with labelled(label, None, overrides, default):
        run_or_fail(lambda: rough.run_rough_gaits(loaded, out, seeds, steps, chosen,
                                                  echo=typer.echo))
