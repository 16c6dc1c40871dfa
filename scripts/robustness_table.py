"""The robustness targets of issue 12 (docs/robustness.md) printed to stdout, with no run
folder: a thin wrapper over hexgait.study.experiments.robustness, the measurement behind
`hexgait robustness` (which writes the run folder, the CSV files and the claims that
`hexgait check` verifies; use that for the docs' tables).

    python scripts/robustness_table.py [CONFIG ...] [--seeds N] [--quick] [--targets 1,2,3,4]
                                       [--set KEY=VALUE ...] [--json]
    python scripts/robustness_table.py --render r.json ...   # the tables of earlier --json

No CONFIG: the default layout. The numbers are the command's, seed for seed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hexgait.config import ConfigError, load_config, parse_override, with_overrides
from hexgait.study.experiments import robustness as rb
from hexgait.study.experiments import robustness_run

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report


def evaluate(path: str | None, seeds: int, quick: bool, overrides: dict | None = None,
             targets: frozenset[int] = rb.TARGETS) -> dict:
    config = load_config(path)
    label = path or "default"
    if overrides:
        config = with_overrides(config, overrides)
        label += " " + " ".join(f"{k}={v}" for k, v in overrides.items())
    return rb.evaluate(config, label, seeds=seeds, quick=quick, targets=targets)[0]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", default=[None])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--quick", action="store_true",
                        help="3 fixed pairs instead of 15, a sampled noise table")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a dotted config key in every config (repeatable), "
                             "e.g. --set memory.recall=clamped")
    parser.add_argument("--targets", default="1,2,3,4",
                        help="which targets to measure, e.g. 3 or 1,2")
    parser.add_argument("--render", nargs="+", metavar="JSON", default=None,
                        help="print the tables of earlier --json outputs instead of running")
    args = parser.parse_args()

    def build() -> list[dict]:
        if args.render:
            return [r for path in args.render for r in json.loads(Path(path).read_text())]
        overrides = dict(parse_override(text) for text in args.set)
        try:
            targets = rb.parse_targets(args.targets)
        except ValueError as exc:
            raise ConfigError([str(exc)]) from None
        return [evaluate(c, args.seeds, args.quick, overrides, targets)
                for c in (args.configs or [None])]

    return run_report(build, robustness_run.report, args.json)


if __name__ == "__main__":
    sys.exit(main())
