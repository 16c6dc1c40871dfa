"""docs/learning.md's demonstration numbers, rerun.

    PYTHONPATH=. python scripts/learning_targets.py [--seeds 30] [--first-seed 500] [--rebuild]
        [--benchmark RUN_DIR]

Prints, for configs/learned/tripod_demo.yaml in the tripod's basic-motion world, on held-out
randomized seeds, how many episodes command the tripod's poses at every recall, and where
the others first differ. With --rebuild, also records the demonstrations again (`hexgait
learn record`, the seeds the committed configs' headers name) into a temporary folder, learns
each committed learned config again (`hexgait learn demo`, the same options) and says whether
its YAML (the lines below the header) is the committed one. With --benchmark (a run folder
of `hexgait benchmark configs/benchmark/learning.yaml`), the learned CPG memory's progress
against both CPGs on each terrain, paired by seed, with 95 % bootstrap intervals.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LEARNED = REPO / "configs" / "learned"
DEMOS = LEARNED / "demos"
#: each committed learned config: its demonstrations (config, seeds) and learn-demo options
RECIPES = {
    "tripod_demo.yaml": ([("tripod.yaml", range(100, 110))], {}),
    "cpg_demo.yaml": ([("cpg_flat.yaml", range(100, 103)), ("cpg_heightfield.yaml",
                                                              range(100, 103))],
                      {"layout_file": LEARNED / "two_tripods_layout.yaml"}),
}


def _body(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if not line.startswith("#")]


def rebuild() -> bool:
    from hexgait.config import load_config
    from hexgait.study.experiments.learn_demo import learn_demo, record_demonstrations

    same = True
    with tempfile.TemporaryDirectory() as tmp:
        for name, (demos, options) in RECIPES.items():
            runs = []
            for config, seeds in demos:
                runs += record_demonstrations(load_config(DEMOS / config), seeds,
                                              Path(tmp) / config, echo=lambda _: None)
            out, _ = learn_demo(runs, Path(tmp) / name, runs_dir=tmp, echo=lambda _: None,
                                **options)
            equal = _body(out) == _body(LEARNED / name)
            same &= equal
            print(f"{name}: rebuilt from {len(runs)} demonstrations: "
                  f"{'the same YAML' if equal else 'DIFFERS'}")
    return same


def ratios(run_dir: Path) -> None:
    import csv

    from hexgait.study.experiments.learning_targets import progress_ratio

    with open(run_dir / "benchmark.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    for terrain in sorted({r["terrain"] for r in rows}):
        for reference in ("cpg_default", "cpg"):
            r = progress_ratio(rows, "learned_cpg", reference, terrain)
            print(f"{terrain}: learned_cpg / {reference} progress {r.ratio:.3f} "
                  f"[{r.low:.3f}, {r.high:.3f}] over {r.seeds} seeds")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--first-seed", type=int, default=500)
    parser.add_argument("--rebuild", action="store_true")
    parser.add_argument("--benchmark", type=Path, default=None)
    args = parser.parse_args()
    if args.benchmark is not None:
        ratios(args.benchmark)
    from hexgait.config import load_config
    from hexgait.study.experiments.learning_targets import agreement, in_world_of

    demo = load_config(DEMOS / "tripod.yaml")
    learned = in_world_of(load_config(LEARNED / "tripod_demo.yaml"), demo)
    result = agreement(demo, learned, range(args.first_seed, args.first_seed + args.seeds))
    same = [r for r in result if r.first_difference is None]
    print(f"tripod_demo.yaml: {len(same)} of {len(result)} held-out seeds "
          f"({args.first_seed}..{args.first_seed + args.seeds - 1}) command the tripod's "
          f"poses at all {result[0].steps} recalls")
    for r in result:
        if r.first_difference is not None:
            print(f"  seed {r.seed}: first differs at recall {r.first_difference} "
                  f"({r.agreeing} of {r.steps} agree)")
    ok = len(same) == len(result)
    if args.rebuild:
        ok &= rebuild()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
