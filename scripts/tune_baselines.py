"""The first tuning of the baseline controllers (docs/controllers.md): a small grid of each
baseline's parameters on the flat basic-motion world, each set run over a few seeds with the
config's randomization, scored by the mean net displacement with a collided or fallen episode
counting 0. The best set is printed; docs/controllers.md records it and the config defaults
freeze it (this script is not run again to retune).

    python scripts/tune_baselines.py tripod|cpg [--seeds 3] [--first-seed 100] [--json]

The computation is `hexgait.study.experiments.baseline_tuning`. The tuning for the benchmark,
on training terrains, is `hexgait tune-baseline` (configs/benchmark/tuning.yaml).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.study.experiments import baseline_tuning

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kind", choices=sorted(baseline_tuning.GRIDS))
    parser.add_argument("--seeds", type=int, default=baseline_tuning.SEEDS)
    parser.add_argument("--first-seed", type=int, default=baseline_tuning.FIRST_SEED)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    return run_report(lambda: baseline_tuning.tune(
        args.kind, seeds, load_config(baseline_tuning.config_path(args.kind))),
        baseline_tuning.markdown, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
