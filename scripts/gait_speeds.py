"""Measure what docs/simulation.md reports: the open-loop speed of each gait and the paper's
basic motion under several seeds.

    python scripts/gait_speeds.py [CONFIG] [--seconds 10] [--seeds 5]

The computation is `hexgait.study.experiments.gait_speeds`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.study.experiments import gait_speeds

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args(argv)

    def build() -> dict:
        config = load_config(args.config)
        return {"replays": gait_speeds.gait_replays(config, args.seconds),
                "basic_motion": gait_speeds.basic_motion(config, args.seeds)}

    return run_report(build, gait_speeds.markdown, as_json=False)


if __name__ == "__main__":
    raise SystemExit(main())
