"""Issue 22's targets 1 and 3 from benchmark runs of configs/benchmark/irregular.yaml
(docs/irregular.md), printed as markdown:

    python scripts/irregular_targets.py results/benchmark-A results/benchmark-B ...

The runs may each hold part of the suite (`hexgait benchmark --controller/--fault`); the
blind tripods' fault-free episodes stand for their touch-fault ones (they read no touch
sensor; checked where both were run)."""

from __future__ import annotations

import argparse
import math
import sys

from hexgait.runs import RunFolderError
from hexgait.study.engine.table import DataError
from hexgait.study.experiments import targets as tg


def _pct(x: float) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--memory", default="irregular")
    ap.add_argument("--blind", nargs="+", default=["tripod", "tripod_high", "cpg"])
    ap.add_argument("--touch-blind", nargs="+", default=["tripod", "tripod_high"])
    a = ap.parse_args(argv)
    try:
        suite, rows = tg.read_runs(a.runs)
    except (DataError, OSError, RunFolderError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    differ = {c: tg.check_touch_blind(rows, c) for c in a.touch_blind}
    rows = tg.fill_touch_blind(rows, a.touch_blind, list(suite.faults))
    print(f"# Targets of suite `{suite.name}` ({suite.seeds} seeds from {suite.first_seed}; "
          f"{len(rows)} rows)\n")
    print("Touch-blind check (episodes run under a touch fault that differ from the same "
          "cell and seed fault-free): " + ", ".join(
              f"{c} {d} of {n}" + (" (none run under a fault: unchecked)" if not n else "")
              for c, (n, d) in differ.items()))
    print("\n## Target 1: ladders (fault-free; highest level passed at "
          f"{100 * suite.pass_rate:.0f} %)\n")
    print(f"| ladder | {a.memory} | best blind | by | verdict | success % by level |")
    print("|---|---|---|---|---|---|")
    for r in tg.ladder_target(suite, rows, a.memory, a.blind):
        rates = "; ".join(f"{c} " + "/".join(_pct(x) for x in v) for c, v in r["rates"].items())
        print(f"| {r['ladder']} | {r['memory']} | {r['best_blind']} | "
              f"{', '.join(r['best_blind_by'])} | {r['verdict']} | {rates} |")
    m = tg.mixed_target(rows, a.memory, a.blind)
    print(f"\n## Target 1: the mixed course\n\n{a.memory}: success "
          f"{_pct(m['memory']['success'])} %, CoT median {m['memory']['cot_median']:.2f}\n")
    print("| blind | success % | success diff [95 %] | CoT median | CoT ratio (paired) [95 %] "
          "| ratio of medians | <= 0.85 |")
    print("|---|---:|---|---:|---|---:|---|")
    for c, v in m["against"].items():
        lo, hi = v["cot_ratio_ci"]
        print(f"| {c} | {_pct(v['blind']['success'])} | {100 * v['success_diff']:+.0f} "
              f"[{100 * v['success_ci'][0]:+.0f}, {100 * v['success_ci'][1]:+.0f}] | "
              f"{v['blind']['cot_median']:.2f} | {v['cot_ratio_paired']:.3f} "
              f"[{lo:.3f}, {hi:.3f}] | {v['cot_ratio_of_medians']:.3f} | "
              f"{'yes' if v['cot_target_met'] else 'no'} |")
    print("\nWhat the course costs over flat ground (paired CoT ratio flat / mixed, seed by "
          "seed): the lowest ratio to its own course CoT a controller walking that gait "
          "could reach by sensing the ground\n")
    print("| controller | pairs | flat / mixed [95 %] |")
    print("|---|---:|---|")
    for c in [a.memory, *a.blind]:
        b = tg.flat_bound(rows, c)
        print(f"| {c} | {b['pairs']} | {b['ratio']:.3f} [{b['ci_low']:.3f}, {b['ci_high']:.3f}] |")
    f = tg.fault_target(suite, rows, a.memory, "tripod", tg.turning_of(suite, a.memory))
    print(f"\n## Target 3: touch faults\n\nfalls of {a.memory} (all cells): {f['falls']}; "
          "turning share on flat ground: " + ", ".join(
              f"{k} {100 * v:.1f} %" for k, v in f["turning_share"].items()) + "\n")
    print(f"| terrain | fault | {a.memory} % | tripod % | diff [95 %] | McNemar p |")
    print("|---|---|---:|---:|---|---:|")
    for r in f["cells"]:
        mark = " **below**" if r in f["below"] else ""
        print(f"| {r['terrain']} | {r['fault']} | {_pct(r['memory'])}{mark} | "
              f"{_pct(r['tripod'])} | {100 * r['diff']:+.0f} [{100 * r['ci'][0]:+.0f}, "
              f"{100 * r['ci'][1]:+.0f}] | {r['p']:.3g} |")
    print(f"\ncells below the tripod: {len(f['below'])} of {len(f['cells'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
