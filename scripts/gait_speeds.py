"""Measure what docs/simulation.md reports: the open-loop speed of each gait and the paper's
basic motion under several seeds.

    python scripts/gait_speeds.py [CONFIG] [--seconds 10] [--seeds 5]
"""

from __future__ import annotations

import argparse
import math
import time

from hexgait.config import load_config
from hexgait.sim.replay import replay_gait
from hexgait.study.experiments.simulate import run_episode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=None)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    config = load_config(args.config)

    print(f"Open-loop gait replay, {args.seconds:g} s on an empty floor:\n")
    print("| gait | forward (m) | speed (m/s) | turned (deg) | turn rate (deg/s) | "
          "displacement (m) | heading drift (deg/m) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for gait in config.gaits:
        r = replay_gait(config, gait.name, args.seconds)
        drift = abs(r.turned_deg) / r.forward_m if r.forward_m > 0.05 else math.nan
        print(f"| {gait.name} | {r.forward_m:.3f} | {r.forward_m / args.seconds:.3f} | "
              f"{r.turned_deg:.1f} | {r.turned_deg / args.seconds:.1f} | "
              f"{r.displacement_m:.3f} | {drift:.2f} |")

    print(f"\nClosed loop, the config's world, seeds 0..{args.seeds - 1}:\n")
    print("| seed | first turn (recall) | at x, y (m) | switches | min clearance (cm) | "
          "collision | fall | end x, y (m) | end heading (deg) | wall (s) |")
    print("|---:|---:|---|---:|---:|---|---|---|---:|---:|")
    for seed in range(args.seeds):
        started = time.perf_counter()
        s = run_episode(config.model_copy(update={"seed": seed})).summary
        wall = time.perf_counter() - started
        at = f"{s.first_turn_xy[0]:.2f}, {s.first_turn_xy[1]:.2f}" if s.first_turn_xy else "-"
        clearance = f"{100 * s.min_clearance_m:.1f}" if s.min_clearance_m is not None else "-"
        print(f"| {seed} | {s.first_turn_step} | {at} | {s.turn_selections} | {clearance} | "
              f"{'yes' if s.collided else 'no'} | {'yes' if s.fell else 'no'} | "
              f"{s.final_x:.2f}, {s.final_y:.2f} | {s.final_heading_deg:.0f} | {wall:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
