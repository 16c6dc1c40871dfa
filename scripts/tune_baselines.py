"""The one tuning of the baseline controllers (docs/controllers.md): a small grid of each
baseline's parameters on the flat basic-motion world, each set run over a few seeds with the
config's randomization, scored by the mean net displacement with a collided or fallen episode
counting 0. The best set is printed; docs/controllers.md records it and the config defaults
freeze it (this script is not run again to retune).

    python scripts/tune_baselines.py tripod|cpg [--seeds 3] [--first-seed 100] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path
from typing import Any

import numpy as np
from _report import run_report

from hexgait.config import ExperimentConfig, load_config
from hexgait.gait.baselines import build_controller
from hexgait.gait.paths import after_start, net_displacement
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "controllers"

#: The grids: every combination is run. The tripod's only parameter is its distance rule's
#: threshold; the CPG's are its rhythm and the threshold.
GRIDS: dict[str, dict[str, tuple[Any, ...]]] = {
    "tripod": {"turn_below_m": (0.25, 0.30, 0.35)},
    "cpg": {"period_s": (0.45, 0.6, 0.9, 1.2), "duty": (0.5, 0.6), "coupling_per_s": (2.0, 8.0),
            "turn_below_m": (0.25, 0.30, 0.35)},
}


def with_params(config: ExperimentConfig, kind: str, params: dict[str, Any]) -> ExperimentConfig:
    section = getattr(config.controller, kind).model_copy(update=params)
    return config.model_copy(update={"controller": config.controller.model_copy(
        update={kind: section})})


def score(config: ExperimentConfig, seeds: list[int]) -> dict[str, Any]:
    """Net displacement of each seed's episode (0 when it collided or fell) and its mean."""
    specs = [EpisodeSpec(seed=s, randomize=True, label=f"seed {s}") for s in seeds]
    run = run_episodes(config, specs, build_controller(config), nthread=1)
    w = run.world
    nets = [0.0 if (w.collided[i] or w.fell[i] or w.unstable[i])
            else net_displacement(after_start(w.path(i))[:, 1:3]) for i in range(len(seeds))]
    return {"net_m": [round(n, 3) for n in nets], "score_m": round(float(np.mean(nets)), 3),
            "collided": int(w.collided.sum()), "fell": int(w.fell.sum())}


def tune(kind: str, seeds: list[int]) -> dict[str, Any]:
    base = load_config(CONFIGS / f"{kind}.yaml")
    grid = GRIDS[kind]
    rows = []
    started = time.perf_counter()
    for values in itertools.product(*grid.values()):
        params = dict(zip(grid, values, strict=True))
        rows.append({"params": params, **score(with_params(base, kind, params), seeds)})
    best = max(rows, key=lambda r: r["score_m"])  # the first of equals: grid order
    return {"kind": kind, "seeds": seeds, "rows": rows, "best": best,
            "wall_s": round(time.perf_counter() - started, 1)}


def markdown(data: dict[str, Any]) -> str:
    keys = list(GRIDS[data["kind"]])
    out = [f"Tuning `{data['kind']}` on the basic-motion world, seeds {data['seeds']} "
           f"(randomized), {data['wall_s']} s:\n",
           "| " + " | ".join(keys) + " | net per seed (m) | score (m) | collided | fell |",
           "|" + "---:|" * (len(keys) + 4)]
    for r in data["rows"]:
        out.append("| " + " | ".join(f"{r['params'][k]:g}" for k in keys)
                   + f" | {', '.join(f'{n:.2f}' for n in r['net_m'])} | {r['score_m']:.3f} | "
                   f"{r['collided']} | {r['fell']} |")
    best = data["best"]
    out.append("\nbest: " + ", ".join(f"{k} = {best['params'][k]:g}" for k in keys)
               + f" (score {best['score_m']:.3f} m)\n")
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kind", choices=sorted(GRIDS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    return run_report(lambda: tune(args.kind, seeds), markdown, args.json)


if __name__ == "__main__":
    raise SystemExit(main())
