"""The noise table of docs/noise_table.md printed to stdout (or --out PATH), with no run folder:
a thin wrapper over hexgait.study.experiments.noise, the measurement behind `hexgait
noise-table` (which writes the run folder with noise.csv and the claims that `hexgait check`
verifies; use that for the doc).

    python scripts/noise_table.py [CONFIG] [--max-flips 6] [--samples 300] [--seed 0] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.gait.memory import GaitMemory
from hexgait.reading import ConfigError
from hexgait.study.experiments import noise


def table(config_path: str | None, max_flips: int, samples: int, seed: int) -> str:
    config = load_config(config_path)
    rows = noise.noise_rows(config, max_flips, samples, seed)
    return noise.table(rows, cue_size=GaitMemory.from_config(config).codec.cue_size,
                       max_recall_steps=config.memory.max_recall_steps,
                       config_name=config_path, max_flips=max_flips, samples=samples,
                       seed=seed)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--max-flips", type=int, default=noise.MAX_FLIPS)
    parser.add_argument("--samples", type=int, default=noise.SAMPLES)
    parser.add_argument("--seed", type=int, default=noise.SEED)
    parser.add_argument("--out", type=Path, default=None, help="write here instead of stdout")
    args = parser.parse_args()
    try:
        text = table(args.config, args.max_flips, args.samples, args.seed)
    except ConfigError as exc:
        print("\n".join(f"error: {p}" for p in exc.problems), file=sys.stderr)
        return 2
    if args.out:
        args.out.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
