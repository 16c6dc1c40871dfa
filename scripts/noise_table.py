"""Write the noise table of docs/noise_table.md: for 0..K flipped elements of each stored cue,
the fraction of recalls that come out exact, for both learning rules.

    python scripts/noise_table.py [CONFIG] [--max-flips 6] [--samples 300] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hexgait.config import load_config
from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory
from hexgait.reading import ConfigError


def table(config_path: str | None, max_flips: int, samples: int, seed: int) -> str:
    config = load_config(config_path)
    memories = {}
    for rule in ("orthogonal", "correlation"):
        cfg = config.model_copy(update={"memory": config.memory.model_copy(
            update={"learning": rule})})
        memories[rule] = GaitMemory.from_config(cfg)
    rows = {rule: analysis.noise_table(mem, max_flips, samples=samples, seed=seed)
            for rule, mem in memories.items()}
    n_cue = memories["orthogonal"].codec.cue_size
    lines = [
        "# Noise table",
        "",
        f"Made by `python scripts/noise_table.py {config_path or ''}".rstrip()
        + f" --max-flips {max_flips} --samples {samples} --seed {seed}`.",
        "",
        f"Each stored pattern's cue (its {n_cue} current elements, next angles unknown) with k "
        "elements flipped (+1 <-> -1), recalled to a fixed point (cap "
        f"{config.memory.max_recall_steps} steps). Every k-subset is tried when there are at "
        f"most {samples}, otherwise {samples} random ones per pattern (seed {seed}). "
        "\"next exact\": the recalled next angles equal the stored ones; \"pattern exact\": the "
        "whole recall equals the stored pattern.",
        "",
        "| k flipped | cues | orthogonal: next exact | orthogonal: pattern exact | "
        "correlation: next exact | correlation: pattern exact |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for o, c in zip(rows["orthogonal"], rows["correlation"], strict=True):
        lines.append(f"| {o.flips} | {o.cues} | {o.next_exact:.3f} | {o.pattern_exact:.3f} | "
                     f"{c.next_exact:.3f} | {c.pattern_exact:.3f} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--max-flips", type=int, default=6)
    parser.add_argument("--samples", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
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
