"""The analyses a user reruns, each into a run folder with its table as CSV and markdown:
`tune-baseline` (docs/controllers.md) and `rough-gaits` (docs/rough.md). Thin: the
computation is in hexgait.study.experiments.baseline_tuning and .rough_gaits."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import OutOpt, fail, load_config, new_app

app = new_app()

#: What `tune-baseline` tunes (hexgait.study.experiments.baseline_tuning.GRIDS).
KINDS = ("cpg", "tripod")


@app.command("tune-baseline")
def tune_baseline(
    kind: Annotated[str, typer.Argument(metavar="KIND", help="tripod or cpg.",
                                        show_default=False)],
    config: Annotated[Path | None, typer.Argument(
        metavar="FILE", help="Base config (its controller.kind must be KIND); none: "
                               "configs/controllers/KIND.yaml.", show_default=False)] = None,
    seeds: Annotated[int, typer.Option("--seeds", min=1, max=1000,
                                       help="Episodes per parameter set.")] = 3,
    first_seed: Annotated[int, typer.Option("--first-seed", min=0, max=2**31 - 1,
                                            help="Seeds first-seed .. first-seed + seeds - 1 "
                                                 "(randomized episodes).")] = 100,
    steps: Annotated[int | None, typer.Option(
        "--steps", min=1, max=100000, help="Recalls per episode; default: the config's "
                                           "simulation.recall_steps.", show_default=False)] = None,
    out: OutOpt = Path("results"),
) -> None:
    """Score every parameter set of a baseline controller's grid on the basic-motion world
    (mean net displacement, 0 for a collision or fall): tuning.csv, tuning.md, the best set
    in the manifest (docs/controllers.md)."""
    if kind not in KINDS:
        raise fail(f"KIND {kind!r}: one of {', '.join(KINDS)}", 2)
    from hexgait.study.experiments import baseline_tuning

    base = load_config(config if config is not None else baseline_tuning.config_path(kind))
    if base.controller.kind != kind:
        raise fail(f"FILE {config}: controller.kind is {base.controller.kind}, not {kind}", 2)
    if steps is not None:
        from hexgait.config import with_overrides

        base = with_overrides(base, {"simulation.recall_steps": steps})
    seed_list = list(range(first_seed, first_seed + seeds))
    _run(lambda: baseline_tuning.run_tuning(kind, base, seed_list, out, echo=typer.echo))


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
    loaded = [(label, load_config(path)) for label, path in named]
    _run(lambda: rough.run_rough_gaits(loaded, out, seeds, steps, chosen, echo=typer.echo))


def _run(work) -> None:
    """The run's one-line errors: an --out that cannot hold a run folder exit 2, the disk
    exit 1, Ctrl-C exit 130 (the folder says INCOMPLETE)."""
    from hexgait.runs import RunFolderError

    try:
        work()
    except RunFolderError as exc:
        raise fail(str(exc), 2) from None
    except KeyboardInterrupt:
        typer.echo("interrupted: the run folder's manifest says INCOMPLETE", err=True)
        raise typer.Exit(130) from None
    except OSError as exc:
        raise fail(str(exc), 1) from None
