"""Issue 22 targets 2 and 3 (docs/irregular_touch.md): the cue-flip table of the memory
alone, and the closed loop's share of recalls that touch changes, with success, falls and
gait shares per terrain and touch-fault condition (hexgait.study.experiments.touch_use).

    python scripts/touch_use.py --flips
    python scripts/touch_use.py --seeds 8 --terrain flat steps_up_1.5x --fault none touch2_every
"""

from __future__ import annotations

import argparse
import json
import time

from hexgait.config import examples_dir, load_config, with_overrides
from hexgait.gait.memory import GaitMemory
from hexgait.study.experiments import touch_use

CONFIGS = {
    "walsh63": ("robust/walsh63", {}),
    "walsh_high": ("rough/walsh_high", {}),
    "irregular": ("irregular", {"sensing.touch.enabled": True}),
    "tripod": ("irregular", {"controller.kind": "tripod", "simulation.phase_s": 0.25,
                             "controller.tripod.turn_below_m": 0.35}),
}


def config(name: str):
    file, over = CONFIGS[name]
    return with_overrides(load_config(examples_dir() / f"{file}.yaml"), over)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flips", action="store_true", help="the memory-alone cue-flip table")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--first-seed", type=int, default=0,
                    help="episode seeds from here (500: the held-out seeds of docs/irregular.md)")
    ap.add_argument("--config", nargs="+", default=["walsh_high", "irregular", "tripod"],
                    choices=list(CONFIGS))
    ap.add_argument("--terrain", nargs="+", default=["flat", "steps_up_1.5x"],
                    choices=list(touch_use.TERRAINS))
    ap.add_argument("--fault", nargs="+", default=["none", "touch2_random", "touch2_every"],
                    choices=list(touch_use.FAULTS))
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="overrides for irregular, e.g. sensing.touch.hold=2")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.flips:
        for name in ("walsh63", "walsh_high", "irregular"):
            table = touch_use.cue_flip_table(GaitMemory.from_config(config(name)))
            print(f"## {name}: {table['patterns']} stored cues, next pose changed by")
            for v, row in table["variants"].items():
                print(f"  {v:15s} {row['changed']:3d} (gait {row['changed_gait']}) "
                      f"{' '.join(row['which'])}")
        return
    over = {}
    for item in args.set:
        key, value = item.split("=", 1)
        over[key] = json.loads(value)
    t0 = time.time()
    print("| controller | terrain | fault | success | progress m | falls | turn | rough | "
          "touch changed |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for name in args.config:
        cfg = config(name)
        if name == "irregular" and over:
            cfg = with_overrides(cfg, over)
        for t in args.terrain:
            for f in args.fault:
                r = touch_use.loop_row(cfg, name, t, f, args.seeds, first_seed=args.first_seed)
                tc = "" if r["touch_changed"] is None else f"{r['touch_changed']:.3f}"
                print(f"| {name} | {t} | {f} | {r['success']:.2f} | {r['progress_m']:.3f} | "
                      f"{r['falls']} | {r['turn_share']:.3f} | {r['rough_share']:.3f} | {tc} |",
                      flush=True)
    print(f"seeds {args.first_seed}..{args.first_seed + args.seeds - 1}, "
          f"wall {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
