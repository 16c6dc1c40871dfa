"""The recalls around the first switch to turning, as `hexgait simulate` runs them
(docs/analysis.md, part 2), and the cues that would give the paper's incomplete F'3.

    python scripts/switch_sequence.py [CONFIG] [--seeds 5] [--before 4] [--after 4] [--json]

Part A, the closed loop: the recalls from `before` before the first switch to a turning gait
to `after` after it, for `seed` = 0 .. seeds-1. Part B, the memory alone: every stored pose
with every distance code. The computation is `hexgait.study.experiments.switch_sequence`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.study.experiments import switch_sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--before", type=int, default=4)
    parser.add_argument("--after", type=int, default=4)
    parser.add_argument("--json", action="store_true", help="print JSON instead of markdown")
    args = parser.parse_args(argv)
    return run_report(lambda: switch_sequence.switch_report(
        load_config(args.config), args.seeds, args.before, args.after),
        switch_sequence.markdown, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
