"""`hexgait learn`: gait memories learned instead of written (docs/learning.md). Each command
writes a config laid over the embedded default, loadable by every command, with a header
and a run folder that say how it was made. Thin: the learning is in hexgait.gait.demonstration
and hexgait.study.experiments.learn_demo."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli import learn_search
from hexgait.cli.common import LabelOpt, SetOpt, fail, labelled, new_app, run_or_fail

#: `hexgait learn ...`: a group of its own (cli/__init__.py adds it with name="learn").
app = new_app("Learn a gait memory: from demonstration, by search, on line (docs/learning.md).")


@app.command("demo")
def demo(
    run_dirs: Annotated[list[Path], typer.Argument(
        metavar="RUN_DIR...", help="Run folders whose recalls to learn from (simulate, "
                                   "run-robot: joints.csv and trajectory.csv).",
        show_default=False)],
    out: Annotated[Path, typer.Option("--out", metavar="FILE",
                                      help="The learned config to write (a new file).",
                                      show_default=False)],
    layout: Annotated[Path | None, typer.Option(
        "--layout", metavar="FILE", help="A config whose layout encodes the patterns; "
                                         "default: the embedded default's.",
        show_default=False)] = None,
    touch: Annotated[str, typer.Option(
        "--touch", help="Touch stored where it decides nothing: down (the pose's down feet, "
                        "as a gait table) or sensed (each foot's majority reading).")] = "down",
    stride: Annotated[int, typer.Option(
        "--stride", min=1, max=100, help="Recalls of the demonstration a learned phase spans "
                                         "(the learned phase: this many control periods).")
                      ] = 1,
    runs: Annotated[Path, typer.Option("--runs", metavar="DIR",
                                       help="Parent folder of the learning's run folder.")
                    ] = Path("results"),
    label: LabelOpt = None,
) -> None:
    """Learn a memory from recorded runs of any controller: each change of the commanded
    pose is a pattern (pose, touch, distance -> next pose) in the layout's code; cues that
    demand different next poses are separated by a grown distance threshold, by touch, or
    settled by majority (the header says which); orthogonal learning."""
    from hexgait.gait.demonstration import DemonstrationError
    from hexgait.study.experiments.learn_demo import learn_demo

    if touch not in ("down", "sensed"):
        raise fail(f"--touch {touch!r}: one of 'down', 'sensed'", 2)
    with labelled(label, None, {}, Path(out).stem):
        run_or_fail(lambda: learn_demo(run_dirs, out, layout_file=layout, runs_dir=runs,
                                       touch=touch, stride=stride, echo=typer.echo),  # type: ignore[arg-type]
                    (DemonstrationError,))


@app.command("record")
def record(
    config: Annotated[Path | None, typer.Argument(
        metavar="CONFIG", help="The controller to demonstrate (a config; none: the default).",
        show_default=False)] = None,
    seeds: Annotated[int, typer.Option("--seeds", min=1, max=1000,
                                       help="Demonstrations, one a seed.")] = 5,
    first_seed: Annotated[int, typer.Option("--first-seed", min=0, max=2**31,
                                            help="The first seed.")] = 100,
    out: Annotated[Path, typer.Option("--out", metavar="DIR",
                                      help="Parent folder of the run folders.")
                   ] = Path("results"),
    set_: SetOpt = None, label: LabelOpt = None,
) -> None:
    """Record demonstrations for `learn demo`: `simulate` of the config once a seed, each
    robot randomized as in the experiments; prints each run folder. Each demonstration's
    config seed (key `seed`) is its seed: --first-seed .. --first-seed + --seeds - 1."""
    from hexgait.cli.common import load_run_config
    from hexgait.study.experiments.learn_demo import record_demonstrations

    loaded, overrides = load_run_config(config, set_, None)
    with labelled(label, config, overrides):
        run_or_fail(lambda: record_demonstrations(loaded, range(first_seed, first_seed + seeds),
                                                  out, echo=typer.echo))


# `hexgait learn search`: its options are many, so its thin command has a file of its own
app.command("search")(learn_search.search)
