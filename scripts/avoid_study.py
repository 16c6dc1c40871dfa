"""Obstacle avoidance from anywhere (issue 22 target 4, docs/irregular_turn.md): each seed's
placement (box left, right, centred or two in sequence; near or far; yawed up to 45 degrees;
start heading up to 30 degrees off) from each start pose; prints collisions per placement
and pose as a markdown table.

    python scripts/avoid_study.py --config configs/irregular.yaml --seeds 30
"""

from __future__ import annotations

import argparse

from hexgait.config import load_config, parse_override, with_overrides
from hexgait.study.experiments.avoidance import POSES, open_ground, study


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", action="append", required=True,
                        help="a config file (repeat for several)")
    parser.add_argument("--seeds", type=int, default=30, help="placements: seeds 0..N-1")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--poses", default=",".join(POSES),
                        help="comma-separated start poses (home, stored patterns)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="set a dotted config key in every config")
    parser.add_argument("--open-ground", action="store_true",
                        help="instead: the turning share and progress on open ground")
    parser.add_argument("--steps", type=int, default=None, help="recalls (default: config's)")
    args = parser.parse_args(argv)
    poses = [p.strip() for p in args.poses.split(",") if p.strip()]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for path in args.config:
        config = load_config(path)
        if args.set:
            config = with_overrides(config, dict(parse_override(o) for o in args.set))
        label = path + "".join(f" {o}" for o in args.set)
        if args.open_ground:
            rows = open_ground(config, list(seeds), args.steps)
            print(f"### {label}: open ground\n\n| seed | turning share | progress (m) |\n"
                  "|---:|---:|---:|\n" + "".join(f"| {s} | {t:.3f} | {p:.2f} |\n"
                                                 for s, t, p in rows), flush=True)
            continue
        _, table = study(config, label, seeds, poses, args.steps)
        print(table, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
