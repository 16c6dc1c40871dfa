"""Issue 13 part 2 (docs/rough.md): which gait the memory selects on which ground. For each
config and terrain, the fraction of recalls whose nearest stored pattern belongs to each gait,
the touch-against-lift readings (lifted feet touching, lowered feet free, per recall), net
progress and falls, over randomized seeds on open ground (no obstacle box).

    python scripts/rough_gait_table.py [CONFIG ...] [--seeds 10] [--steps 40] [--json]

No CONFIG: configs/rough/walsh_high.yaml against configs/robust/walsh63.yaml (the same
memory without the rough gait). Seed s of every terrain is the episode seed (config.seed, s),
randomized, and the terrain's own seed 1000 + s (flat: no terrain), so every config meets
the same ground and the same robot. Progress: displacement along the start heading (m).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import run_report

from hexgait.config import ExperimentConfig, load_config, with_overrides
from hexgait.names import LEGS, joint_index
from hexgait.sim.runner import run_grouped
from hexgait.sim.world import EpisodeSpec

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIGS = [ROOT / "configs" / "rough" / "walsh_high.yaml",
                   ROOT / "configs" / "robust" / "walsh63.yaml"]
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
LIFTS = [joint_index(leg, "lift") for leg in LEGS]


class _Logged:
    """The config's memory, keeping each recall's sensed angles and touch (the mismatch
    readings are computed from them, whatever the layout)."""

    def __init__(self, memory: Any):
        self.memory = memory
        self.cues: list[tuple[np.ndarray, np.ndarray]] = []

    codec = property(lambda self: self.memory.codec)
    turning = property(lambda self: self.memory.turning)

    def reset(self, batch: int) -> None:
        """Each batch of run_grouped resets; the log keeps them all, in run order."""

    def complete_batch(self, angles: np.ndarray, touch: np.ndarray, distance: np.ndarray):
        self.cues.append((angles.copy(), touch.copy()))
        return self.memory.complete_batch(angles, touch, distance)

    def complete(self, state: Any):
        return self.memory.complete(state)

    def pattern_name(self, index: int) -> str:
        return self.memory.pattern_name(index)

    def gait_name(self, index: int) -> str:
        return self.memory.gait_name(index)


def terrain_config(config: ExperimentConfig, terrain: dict[str, Any], s: int
                   ) -> ExperimentConfig:
    ground = dict(terrain)
    if ground["kind"] != "flat":
        ground["seed"] = 1000 + s
    return with_overrides(config, {"world.obstacles": [], "world.terrain": ground})


def measure(path: Path | None, seeds: int, steps: int) -> dict[str, Any]:
    from hexgait.gait.memory import GaitMemory

    base = load_config(path)
    memory = GaitMemory.from_config(base)
    gaits = [g.name for g in base.gaits]
    rows = []
    for label, terrain in TERRAINS.items():
        items = []
        for s in range(seeds):
            config = terrain_config(base, terrain, s)
            items.append((config, EpisodeSpec(seed=(config.seed, s), randomize=True)))
        logged = _Logged(memory)
        done = run_grouped(items, logged, steps=steps, nthread=2)
        # one batch per terrain seed, run in order: the log holds them one after the other
        counts = dict.fromkeys(gaits, 0)
        lifted = lowered = recalls = 0
        progress, falls = [], 0
        cue_at = 0
        runs_seen: list[int] = []
        for g in done:
            if id(g.run) not in runs_seen:
                runs_seen.append(id(g.run))
        offsets = {}
        for rid in runs_seen:
            run = next(g.run for g in done if id(g.run) == rid)
            offsets[rid] = cue_at
            cue_at += len(run.steps)
        for g in done:
            run, i = g.run, g.index
            for k, step in enumerate(run.steps):
                if not step.active[i]:
                    continue
                counts[memory.gait_name(int(step.patterns[i]))] += 1
                angles, touch = logged.cues[offsets[id(run)] + k]
                lift = memory.codec.joint_signs(angles[i])[LIFTS]
                lifted += int(((lift > 0) & touch[i]).sum())
                lowered += int(((lift < 0) & ~touch[i]).sum())
                recalls += 1
            torso = run.world.path(i)
            heading = math.radians(base.start.heading_deg)
            d = torso[-1][1:3] - torso[0][1:3]
            progress.append(float(d[0] * math.cos(heading) + d[1] * math.sin(heading)))
            falls += bool(run.world.fell[i])
        rows.append({"terrain": label, "recalls": recalls,
                     "gaits": {k: v / recalls for k, v in counts.items()},
                     "lifted_touching": lifted / recalls, "lowered_free": lowered / recalls,
                     "progress_m": float(np.mean(progress)),
                     "progress_sd_m": float(np.std(progress)), "falls": falls})
    return {"config": str(path.relative_to(ROOT) if path else "default"), "size": memory.size,
            "patterns": len(memory.patterns.names), "seeds": seeds, "steps": steps,
            "rows": rows}


def markdown(results: list[dict[str, Any]]) -> str:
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", type=Path)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    paths = args.configs or DEFAULT_CONFIGS
    return run_report(lambda: [measure(p, args.seeds, args.steps) for p in paths], markdown,
                      args.json)


if __name__ == "__main__":
    raise SystemExit(main())
