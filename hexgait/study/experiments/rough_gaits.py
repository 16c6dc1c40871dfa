"""Which gait the memory selects on which ground (docs/rough.md; `hexgait rough-gaits`,
`python scripts/rough_gait_table.py`). For a config and each terrain, the fraction of recalls
whose nearest stored pattern belongs to each gait, the touch-against-lift readings (lifted
feet touching, lowered feet free, per recall), net progress and falls, over randomized seeds
on open ground (no obstacle box).

Seed s of every terrain is the episode seed (config.seed, s), randomized, and the terrain's
own seed 1000 + s (flat: no terrain), so every config meets the same ground and the same
robot. Progress: displacement along the start heading (m).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, examples_dir, with_overrides
from hexgait.names import LEGS, joint_index

#: The configs of docs/rough.md: the rough-gait memory against the same memory without it.
DEFAULT_CONFIGS = ("rough/walsh_high", "robust/walsh63")

#: label -> world.terrain. blocks and steps at d = 1 (34 mm): at d = 0.5 (17 mm) the 25 deg
#: lift clears them and the sensors report about what they do on flat ground.
TERRAINS: dict[str, dict[str, Any]] = {
    "flat": {"kind": "flat"},
    "heightfield 0.3": {"kind": "heightfield", "difficulty": 0.3},
    "heightfield 0.6": {"kind": "heightfield", "difficulty": 0.6},
    "heightfield 1.0": {"kind": "heightfield", "difficulty": 1.0},
    "blocks 0.5": {"kind": "blocks", "difficulty": 0.5},
    "blocks 1.0": {"kind": "blocks", "difficulty": 1.0},
    "steps 0.5": {"kind": "steps", "difficulty": 0.5},
    "steps 1.0": {"kind": "steps", "difficulty": 1.0},
}
#: The seed of terrain seed s is TERRAIN_SEED_BASE + s.
TERRAIN_SEED_BASE = 1000
LIFTS = [joint_index(leg, "lift") for leg in LEGS]


def default_configs() -> list[tuple[str, Path]]:
    """(label, file) of each of DEFAULT_CONFIGS: `configs/rough/walsh_high.yaml`, ..."""
    return [(f"configs/{name}.yaml", examples_dir() / f"{name}.yaml") for name in DEFAULT_CONFIGS]


def terrain_config(config: ExperimentConfig, terrain: dict[str, Any], s: int
                   ) -> ExperimentConfig:
    """The config on open ground (no obstacles) with the terrain, its seed 1000 + s."""
    ground = dict(terrain)
    if ground["kind"] != "flat":
        ground["seed"] = TERRAIN_SEED_BASE + s
    return with_overrides(config, {"world.obstacles": [], "world.terrain": ground})


def mismatches(memory: Any, angles: np.ndarray, touch: np.ndarray) -> tuple[int, int]:
    """(lifted feet touching, lowered feet free) of one sensed state: the lift joints' signs
    in the memory's code against the touch switches."""
    lift = memory.codec.joint_signs(angles)[LIFTS]
    return int(((lift > 0) & touch).sum()), int(((lift < 0) & ~touch).sum())


def terrain_row(base: ExperimentConfig, memory: Any, label: str, terrain: dict[str, Any],
                seeds: int, steps: int, threads: int | None = 2) -> dict[str, Any]:
    """One terrain, `seeds` episodes of `steps` recalls: the share of recalls per gait, the
    mismatch readings per recall, progress (mean, population sd) and falls."""
    from hexgait.sim.runner import run_grouped
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.experiments.sensed_cues import LoggingMemory

    items = []
    for s in range(seeds):
        config = terrain_config(base, terrain, s)
        items.append((config, EpisodeSpec(seed=(config.seed, s), randomize=True)))
    log = LoggingMemory(memory)
    done = run_grouped(items, log, steps=steps, nthread=threads)
    # one batch per terrain seed, run in the order of their first episode: the log holds
    # their steps one batch after the other
    offsets: dict[int, int] = {}
    logged = 0
    for g in done:
        if id(g.run) not in offsets:
            offsets[id(g.run)] = logged
            logged += len(g.run.steps)
    if logged != len(log.steps):
        raise RuntimeError(f"{len(log.steps)} batches logged, {logged} recall steps run")
    counts = dict.fromkeys((g.name for g in base.gaits), 0)
    lifted = lowered = recalls = 0
    progress, falls = [], 0
    heading = math.radians(base.start.heading_deg)
    for g in done:
        run, i = g.run, g.index
        for k, step in enumerate(run.steps):
            if not step.active[i]:
                continue
            counts[memory.gait_name(int(step.patterns[i]))] += 1
            sensed = log.steps[offsets[id(run)] + k]
            up, down = mismatches(memory, sensed.angles[i], sensed.touch[i])
            lifted += up
            lowered += down
            recalls += 1
        torso = run.world.path(i)
        d = torso[-1][1:3] - torso[0][1:3]
        progress.append(float(d[0] * math.cos(heading) + d[1] * math.sin(heading)))
        falls += bool(run.world.fell[i])
    return {"terrain": label, "recalls": recalls,
            "gaits": {k: v / recalls for k, v in counts.items()},
            "lifted_touching": lifted / recalls, "lowered_free": lowered / recalls,
            "progress_m": float(np.mean(progress)),
            "progress_sd_m": float(np.std(progress)), "falls": falls}


def rough_gait_table(config: ExperimentConfig, label: str, seeds: int = 10, steps: int = 40,
                     terrains: dict[str, dict[str, Any]] | None = None,
                     threads: int | None = 2) -> dict[str, Any]:
    """Every terrain (default TERRAINS) for one config: {"config": label, "size",
    "patterns", "seeds", "steps", "rows": [terrain_row, ...]}."""
    from hexgait.gait.memory import GaitMemory

    memory = GaitMemory.from_config(config)
    rows = [terrain_row(config, memory, name, terrain, seeds, steps, threads)
            for name, terrain in (terrains or TERRAINS).items()]
    return {"config": label, "size": memory.size, "patterns": len(memory.patterns.names),
            "seeds": seeds, "steps": steps, "rows": rows}


def csv_rows(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat row per (config, terrain), a column per gait share (`share_<gait>`; empty
    where a config has no such gait)."""
    gaits = list(dict.fromkeys(g for r in results for g in r["rows"][0]["gaits"]))
    out = []
    for r in results:
        for row in r["rows"]:
            out.append({"config": r["config"], "size": r["size"], "seeds": r["seeds"],
                        "steps": r["steps"], "terrain": row["terrain"],
                        "recalls": row["recalls"],
                        **{f"share_{g}": row["gaits"].get(g, "") for g in gaits},
                        "lifted_touching": row["lifted_touching"],
                        "lowered_free": row["lowered_free"], "progress_m": row["progress_m"],
                        "progress_sd_m": row["progress_sd_m"], "falls": row["falls"]})
    return out


def markdown(results: list[dict[str, Any]]) -> str:
    """One table per config, as `python scripts/rough_gait_table.py` prints them."""
    out = []
    for r in results:
        gaits = list(r["rows"][0]["gaits"])
        out.append(f"#### {r['config']} (N = {r['size']}, {r['patterns']} patterns, "
                   f"{r['seeds']} seeds x {r['steps']} recalls)\n")
        out.append("| terrain | " + " | ".join(gaits) + " | lifted touching / recall | "
                   "lowered free / recall | progress (m) | falls |")
        out.append("|---|" + "---:|" * (len(gaits) + 4))
        for row in r["rows"]:
            out.append(f"| {row['terrain']} | "
                       + " | ".join(f"{row['gaits'][g]:.3f}" for g in gaits)
                       + f" | {row['lifted_touching']:.3f} | {row['lowered_free']:.3f} | "
                       f"{row['progress_m']:.2f} ± {row['progress_sd_m']:.2f} | "
                       f"{row['falls']}/{r['seeds']} |")
        out.append("")
    return "\n".join(out) + "\n"


COMMAND = "rough-gaits"


def run_rough_gaits(configs: list[tuple[str, ExperimentConfig]], out_dir: str | Path,
                    seeds: int = 10, steps: int = 40,
                    terrains: dict[str, dict[str, Any]] | None = None,
                    threads: int | None = 2, echo: Any = print) -> Path:
    """`hexgait rough-gaits`: every (label, config) on every terrain in a new run folder
    under `out_dir` (manifest with the first config, every config, the terrains, seeds and
    steps; `rough_gaits.csv`, `rough_gaits.md`)."""
    from hexgait.runs import open_run
    from hexgait.study.experiments.table_files import write_table

    terrains = dict(TERRAINS if terrains is None else terrains)
    extra = {"rough_gaits": {
        "configs": {label: config.model_dump(mode="json") for label, config in configs},
        "terrains": terrains, "seeds": seeds, "steps": steps,
        "terrain_seed": f"{TERRAIN_SEED_BASE} + s", "episode_seed": "(config.seed, s)"}}
    with open_run(out_dir, COMMAND, configs[0][1], extra=extra) as run:
        results = []
        for label, config in configs:
            results.append(rough_gait_table(config, label, seeds, steps, terrains, threads))
            echo(f"{label}: {len(terrains)} terrain(s) x {seeds} seed(s) done")
        written = write_table(run.path, "rough_gaits", csv_rows(results), markdown(results))
    echo(f"run folder: {run.path} ({', '.join(written)})")
    return run.path
