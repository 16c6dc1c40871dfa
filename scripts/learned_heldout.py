"""Memories (config files, e.g. what `hexgait learn search` wrote) on terrains of a benchmark
suite, on the suite's own seeds, each cell as the benchmark runs it (the suite's base, its
duration, `metrics.run_chunk` on `plan_chunks`' chunks): success with its Wilson interval,
mean progress, falls and the share of recalls in the learned gait. docs/learning_search.md
uses it for the searches whose config is not the suite's `learned` controller.

    python scripts/learned_heldout.py CONFIG ... [--suite configs/benchmark/learned.yaml]
                                      [--terrain NAME ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hexgait.config import default_config, load_config, steps_lasting, with_overrides
from hexgait.reading import read_yaml_mapping
from hexgait.study.engine.plan import plan_chunks
from hexgait.study.experiments.benchmark_suite import load_suite
from hexgait.study.experiments.metrics import recall_field, run_chunk
from hexgait.study.measures.statistics import proportion_ci

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="+", type=Path)
    parser.add_argument("--suite", type=Path, default=ROOT / "configs/benchmark/learned.yaml")
    parser.add_argument("--terrain", nargs="+", default=["steps_up_1.5x", "flat"])
    args = parser.parse_args(argv)
    suite = load_suite(args.suite)
    root = with_overrides(default_config(), suite.base)
    print("| config | terrain | success | Wilson 95 % | progress (m) | falls | learned share |")
    print("|---|---|---:|---|---:|---:|---:|")
    for path in args.configs:
        dump = load_config(path).model_dump(mode="json")
        sections = {key: dump[key] for key in read_yaml_mapping(path)}
        for terrain in args.terrain:
            point = {**sections, **suite.terrains[terrain]}
            config = with_overrides(root, point)
            if suite.duration_s is not None:
                point["simulation.recall_steps"] = steps_lasting(suite.duration_s,
                                                                 config.simulation.phase_s)
            rows = []
            for chunk in plan_chunks(root, [point], suite.seed_list, suite.chunk_size):
                rows += run_chunk(chunk, nthread=1).rows
            k = sum(r["success"] for r in rows)
            ci = proportion_ci(k, len(rows))
            share = sum(r.get(recall_field("learned")) or 0.0 for r in rows) / len(rows)
            progress = sum(r["progress_m"] or 0.0 for r in rows) / len(rows)
            print(f"| {path} | {terrain} | {k}/{len(rows)} | [{ci.ci_low:.2f}, "
                  f"{ci.ci_high:.2f}] | {progress:.3f} | {sum(r['fell'] for r in rows)} | "
                  f"{share:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
