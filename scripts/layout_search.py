"""Random search over 24-element layouts for the largest noise-table basins (issue 12,
docs/robustness.md "The paper's size cannot meet target 4"). Memory alone, no physics; the
search is `hexgait.study.experiments.layout_search.search`.

    python scripts/layout_search.py [--draws 3000] [--seed 7] [--size 24]

Prints how many layouts were drawn and kept, the best by single and by double flips (as YAML
`layout`/`memory` overrides), and how many of the kept codes would meet target 4 with the
ideal memory (`memory.recall: nearest`).
"""

from __future__ import annotations

import argparse
import sys

import yaml

from hexgait.study.experiments.layout_search import search


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--size", type=int, default=24)
    args = parser.parse_args()
    result = search(args.draws, args.seed, args.size)
    print(f"size {result.size}: drew {result.drawn} layouts, kept {result.kept} (full rank, 8 "
          "fixed points, every cue completed)")
    print(f"ideal memory (nearest stored cue) on the kept codes: {result.ideal_meets} of "
          f"{result.kept} meet target 4 (1 flip >= 0.95, 2 flips >= 0.80)")
    for label, best in (("best single flips", result.best_single),
                        ("best double flips", result.best_double)):
        print(f"\n# {label}: 1 flip {best.one_flip:.4f}, 2 flips {best.two_flips:.4f}")
        print(yaml.safe_dump(best.overrides, sort_keys=False, default_flow_style=None).rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
