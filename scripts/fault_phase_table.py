"""Per-phase vulnerability to reversed touch sensors (docs/analysis.md, part 1).

    python scripts/fault_phase_table.py [CONFIG] [--seeds 5] [--intervals 1 2 3 5 10 20]
                                        [--models periodic random] [--json]

Part A, the memory alone: every stored cue with every subset of k reversed touch sensors.
Part B (skipped with --seeds 0), the closed loop: 2 sensors reversed every n recalls over the
120-recall basic motion, where the faults land and which change the recall. The computation
is `hexgait.study.experiments.fault_phase` (its docstring says what each part measures).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.study.experiments import fault_phase

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--seeds", type=int, default=5, help="episodes per condition (0: part A "
                        "only)")
    parser.add_argument("--intervals", type=int, nargs="+", default=list(fault_phase.INTERVALS))
    parser.add_argument("--models", nargs="+", default=list(fault_phase.MODELS),
                        choices=fault_phase.MODELS)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--json", action="store_true", help="print JSON instead of markdown")
    args = parser.parse_args(argv)
    return run_report(lambda: fault_phase.fault_phase_report(
        load_config(args.config), args.intervals, args.seeds, args.models, args.threads),
        fault_phase.markdown, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
