"""Issue 13 part 2 (docs/rough.md): which gait the memory selects on which ground. For each
config and terrain, the fraction of recalls whose nearest stored pattern belongs to each gait,
the touch-against-lift readings (lifted feet touching, lowered feet free, per recall), net
progress and falls, over randomized seeds on open ground (no obstacle box).

    python scripts/rough_gait_table.py [CONFIG ...] [--seeds 10] [--steps 40]
                                       [--terrains NAME ...] [--json]

No CONFIG: configs/rough/walsh_high.yaml against configs/robust/walsh63.yaml (the same
memory without the rough gait). The computation is `hexgait.study.experiments.rough_gaits`;
`hexgait rough-gaits` writes the same tables into a run folder.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.study.experiments import rough_gaits

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report

ROOT = Path(__file__).resolve().parents[1]


def label(path: Path) -> str:
    """The config's name in the tables: its path from the repository, else as given."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", type=Path)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--terrains", nargs="+", choices=list(rough_gaits.TERRAINS),
                        metavar="NAME", help="terrains of the table (default: all: "
                        + ", ".join(rough_gaits.TERRAINS) + ")")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    named = ([(label(p), p) for p in args.configs] if args.configs
             else rough_gaits.default_configs())
    terrains = ({t: rough_gaits.TERRAINS[t] for t in args.terrains} if args.terrains
                else None)
    return run_report(lambda: [rough_gaits.rough_gait_table(load_config(p), name, args.seeds,
                                                            args.steps, terrains)
                               for name, p in named], rough_gaits.markdown, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
