"""The first tuning of the baseline controllers (docs/controllers.md; `python
scripts/tune_baselines.py`), the one the config defaults froze: a small grid of each
baseline's parameters on the flat basic-motion world, each set run over a few seeds with the
config's randomization, scored by the mean net displacement with a collided, fallen or
unstable episode counting 0. The best set (the first of equal scores, in grid order) is what
docs/controllers.md records and the config defaults freeze. The tuning for the benchmark
(`hexgait tune-baseline`, on training terrains) is `benchmark_tuning`."""

from __future__ import annotations

import itertools
import time
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, examples_dir

#: The grids: every combination is run. The tripod's only parameter is its distance rule's
#: threshold; the CPG's are its rhythm and the threshold.
GRIDS: dict[str, dict[str, tuple[Any, ...]]] = {
    "tripod": {"turn_below_m": (0.25, 0.30, 0.35)},
    "cpg": {"period_s": (0.45, 0.6, 0.9, 1.2), "duty": (0.5, 0.6), "coupling_per_s": (2.0, 8.0),
            "turn_below_m": (0.25, 0.30, 0.35)},
}
#: The seeds of the tuning: not those of the tests (0) or of the sweep (0..29).
FIRST_SEED = 100
SEEDS = 3


def config_path(kind: str) -> Path:
    """The example config of a baseline: configs/controllers/<kind>.yaml."""
    return examples_dir() / "controllers" / f"{kind}.yaml"


def grid_points(grid: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Every combination of the grid, the last key varying fastest."""
    return [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]


def with_params(config: ExperimentConfig, kind: str, params: dict[str, Any]) -> ExperimentConfig:
    """The config with `controller.<kind>` updated by `params`."""
    section = getattr(config.controller, kind).model_copy(update=params)
    return config.model_copy(update={"controller": config.controller.model_copy(
        update={kind: section})})


def score(config: ExperimentConfig, seeds: list[int]) -> dict[str, Any]:
    """Net displacement of each seed's episode (0 when it collided, fell or went unstable,
    rounded to mm) and its mean (the score, m, rounded to mm)."""
    from hexgait.gait.baselines import build_controller
    from hexgait.gait.paths import after_start, net_displacement
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    specs = [EpisodeSpec(seed=s, randomize=True, label=f"seed {s}") for s in seeds]
    run = run_episodes(config, specs, build_controller(config), nthread=1)
    w = run.world
    nets = [0.0 if (w.collided[i] or w.fell[i] or w.unstable[i])
            else net_displacement(after_start(w.path(i))[:, 1:3]) for i in range(len(seeds))]
    return {"net_m": [round(n, 3) for n in nets], "score_m": round(float(np.mean(nets)), 3),
            "collided": int(w.collided.sum()), "fell": int(w.fell.sum())}


def tune(kind: str, seeds: list[int], base: ExperimentConfig,
         grid: dict[str, tuple[Any, ...]] | None = None) -> dict[str, Any]:
    """Score every point of the grid (default GRIDS[kind]) on `base` over `seeds`: {"kind",
    "seeds", "rows": [{"params", "net_m", "score_m", "collided", "fell"}, ...] in grid order,
    "best" (one of the rows), "wall_s"}."""
    grid = GRIDS[kind] if grid is None else grid
    rows = []
    started = time.perf_counter()
    for params in grid_points(grid):
        rows.append({"params": params, **score(with_params(base, kind, params), seeds)})
    best = max(rows, key=lambda r: r["score_m"])  # the first of equals: grid order
    return {"kind": kind, "seeds": seeds, "rows": rows, "best": best,
            "wall_s": round(time.perf_counter() - started, 1)}


def csv_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    """One flat row per grid point: the parameters, each seed's net displacement
    (`net_seed_<s>`), the score, collisions, falls, and whether it is the best."""
    out = []
    for r in data["rows"]:
        out.append({**r["params"],
                    **{f"net_seed_{s}": n for s, n in zip(data["seeds"], r["net_m"],
                                                          strict=True)},
                    "score_m": r["score_m"], "collided": r["collided"], "fell": r["fell"],
                    "best": int(r["params"] == data["best"]["params"])})
    return out


def markdown(data: dict[str, Any]) -> str:
    """The table and the best set, as docs/controllers.md quotes them."""
    keys = list(data["rows"][0]["params"])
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
