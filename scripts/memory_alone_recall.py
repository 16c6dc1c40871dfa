"""E1 without the body: where the memory alone goes from random cues (docs/analysis.md, part 3).

    python scripts/memory_alone_recall.py [CONFIG] [--cues 2000] [--seed 0]
                                          [--loop-steps 30] [--closed-loop-poses 100] [--json]

(a) random ternary cues, (a*) random ternary patterns, (b) random joint angles through the
encoder, each recalled by the memory alone; then (b) in the ideal-kinematics loop and, for
comparison, the MuJoCo closed loop of `hexgait recall`. The computation is
`hexgait.study.experiments.memory_recall` (its docstring defines each cue set).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.study.experiments import memory_recall

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--cues", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--loop-steps", type=int, default=30)
    parser.add_argument("--closed-loop-poses", type=int, default=100,
                        help="poses of the MuJoCo E1 run for comparison (0: skip it)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of markdown")
    args = parser.parse_args(argv)
    return run_report(lambda: memory_recall.memory_recall_report(
        load_config(args.config), args.cues, args.seed, args.loop_steps,
        args.closed_loop_poses, label=args.config), memory_recall.markdown, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
