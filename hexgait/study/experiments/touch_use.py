"""Does the memory use touch, and does a bad switch hurt it (issue 22 targets 2 and 3;
docs/irregular_touch.md; `python scripts/touch_use.py`).

- `cue_flip_table`: the memory alone. For each stored pattern's cue, the touch segment
  flipped, zeroed or forced to +1 / -1, and the mismatch segment forced on / off: how often
  the recalled next pose (the decoded next angles) changes against the cue's own recall.
- `loop_rows`: the closed loop. Per recall, the memory's recall of the cue the robot used
  (after the sensing stages) against its recall of the same cue with touch and mismatch
  neutralised (`touch_trust.neutral_cues`: each switch the contact its lift expects, no
  mismatch). The counterfactual is recalled beside the walk and commands nothing. With
  success (0.35 m along the start heading, no fall), progress, falls and the share of
  recalls per gait, per terrain and touch-fault condition.

Seed s is the episode seed (config.seed, s), randomized as the config's experiments are;
terrain seed 1000 (the benchmark's held-out terrain)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, steps_lasting, with_overrides
from hexgait.gait.memory import Completions, GaitMemory
from hexgait.gait.paths import along_heading
from hexgait.gait.touch_trust import neutral_cues

#: the variants of the cue-flip table: name -> (segment, how)
FLIPS = {"touch reversed": ("touch", "flip"), "touch 0": ("touch", 0),
         "touch +1": ("touch", 1), "touch -1": ("touch", -1),
         "mismatch on": ("mismatch", 1), "mismatch off": ("mismatch", -1)}

#: label -> config overrides (the benchmark's cells, configs/benchmark/default.yaml):
#: steps_up at 1.5x the paper gait's 27 mm foot clearance (0.0407 m), blocks at 3x
TERRAINS: dict[str, dict[str, Any]] = {
    "flat": {"world.terrain": {"kind": "flat"}},
    "corridor": {"world.terrain": {"kind": "flat"},
                 "world.corridor": {"width_m": 0.5, "start_m": -0.2, "length_m": 1.2}},
    "steps_up_1.5x": {"world.terrain": {"kind": "steps", "direction": "up", "rise_m": 0.0407,
                                        "seed": 1000}},
    "blocks_3x": {"world.terrain": {"kind": "blocks", "block_height_m": 0.0814,
                                    "seed": 1000}},
    "steps_up_1x": {"world.terrain": {"kind": "steps", "direction": "up", "rise_m": 0.0271,
                                      "seed": 1000}},
    "steps_up_2x": {"world.terrain": {"kind": "steps", "direction": "up", "rise_m": 0.0542,
                                      "seed": 1000}},
    "blocks_4x": {"world.terrain": {"kind": "blocks", "block_height_m": 0.1085,
                                    "seed": 1000}},
    "heightfield_2x": {"world.terrain": {"kind": "heightfield", "amplitude_m": 0.0542,
                                         "seed": 1000}},
}
#: label -> sensors.touch_faults
FAULTS: dict[str, dict[str, Any]] = {
    "none": {"reversed": 0},
    "touch2_random": {"reversed": 2, "model": "random", "interval_steps": 3},
    "touch2_every": {"reversed": 2, "model": "periodic", "interval_steps": 1},
    "touch2_fixed": {"reversed": 2, "model": "periodic", "interval_steps": 1,
                     "legs": ["L1", "R2"]},
    "touch1_random": {"reversed": 1, "model": "random", "interval_steps": 3},
    "touch1_every": {"reversed": 1, "model": "periodic", "interval_steps": 1},
    "touch1_fixed": {"reversed": 1, "model": "periodic", "interval_steps": 1, "legs": ["R1"]},
}
GOAL_M = 0.35
DURATION_S = 7.5


def _varied(cue: np.ndarray, seg: slice, how: Any) -> np.ndarray:
    out = cue.copy()
    out[seg] = -out[seg] if how == "flip" else how
    return out


def cue_flip_table(memory: GaitMemory) -> dict[str, Any]:
    """Per variant (FLIPS), the stored cues whose recalled next pose changes: {"patterns":
    n, "variants": {name: {"changed": k, "changed_gait": k', "which": [pattern, ...]}}}."""
    codec = memory.codec
    n = len(memory.patterns.names)
    cues = np.stack([memory.cue_of(i) for i in range(n)])
    base = memory.recall_batch(cues)
    base_next = codec.decode_next(base.states)
    out: dict[str, Any] = {}
    for name, (segment, how) in FLIPS.items():
        seg = getattr(codec, segment)
        if seg is None:
            continue
        varied = np.stack([_varied(c, seg.slice, how) for c in cues])
        done = memory.recall_batch(varied)
        changed = ~_same_pose(codec.decode_next(done.states), base_next)
        gait = np.array([memory.gait_name(int(a)) != memory.gait_name(int(b))
                         for a, b in zip(done.nearest, base.nearest, strict=True)])
        out[name] = {"changed": int(changed.sum()), "changed_gait": int(gait.sum()),
                     "which": [memory.pattern_name(i) for i in np.flatnonzero(changed)]}
    return {"patterns": n, "variants": out}


def _same_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise equality of decoded angles, nan (no target) equal to nan."""
    return np.all(np.isclose(a, b) | (np.isnan(a) & np.isnan(b)), axis=-1)


@dataclass
class Counterfactual:
    """A `GaitController`: the memory as it walks, and per recall whether the recall of the
    same cue with touch and mismatch neutralised would have commanded another next pose."""

    memory: GaitMemory
    changed: list[np.ndarray] = field(default_factory=list)  # (B,) bool per recall

    @property
    def codec(self):
        return self.memory.codec

    @property
    def turning(self) -> frozenset[str]:
        return self.memory.turning

    def reset(self, batch: int) -> None:
        self.memory.reset(batch)

    def complete_batch(self, angles, touch, distance_m) -> Completions:
        mem = self.memory
        cues = mem.sensed_cues(angles, touch, distance_m)
        done = mem.recall_batch(cues)
        blind = mem.recall_batch(neutral_cues(mem.codec, cues, np.asarray(angles, dtype=float)))
        self.changed.append(~_same_pose(mem.codec.decode_next(done.states),
                                        mem.codec.decode_next(blind.states)))
        mem.after_recall(done)
        return done

    def pattern_name(self, index: int) -> str:
        return self.memory.pattern_name(index)

    def gait_name(self, index: int) -> str:
        return self.memory.gait_name(index)


def loop_row(config: ExperimentConfig, label: str, terrain: str, fault: str, seeds: int,
             threads: int | None = 1, first_seed: int = 0) -> dict[str, Any]:
    """One (controller, terrain, fault) cell over `seeds` episodes of DURATION_S, episode
    seeds first_seed .. first_seed + seeds - 1."""
    from hexgait.gait.baselines import build_controller
    from hexgait.gait.sensors import SensorFaults
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    cfg = with_overrides(config, {"world.obstacles": [], **TERRAINS[terrain],
                                  "sensors.touch_faults": FAULTS[fault]})
    faults = SensorFaults.from_config(cfg.sensors)
    specs = [EpisodeSpec(seed=(cfg.seed, s), faults=faults, randomize=True)
             for s in range(first_seed, first_seed + seeds)]
    memory = (Counterfactual(GaitMemory.from_config(cfg))
              if cfg.controller.kind == "associatron" else build_controller(cfg))
    steps = steps_lasting(DURATION_S, cfg.simulation.phase_s)
    run = run_episodes(cfg, specs, memory, steps=steps, nthread=threads)
    world = run.world
    counts: dict[str, int] = {}
    recalls = changed = 0
    for k, st in enumerate(run.steps):
        for i in np.flatnonzero(st.active):
            g = memory.gait_name(int(st.patterns[i]))
            counts[g] = counts.get(g, 0) + 1
            recalls += 1
            if isinstance(memory, Counterfactual):
                changed += bool(memory.changed[k][i])
    success = progress = 0.0
    falls = 0
    for j in range(seeds):
        along = along_heading(world.path(j))
        bad = bool(world.fell[j] or world.collided[j] or world.unstable[j])
        success += bool((along >= GOAL_M).any() and not bad)
        progress += float(along[-1])
        falls += bool(world.fell[j])
    turning = getattr(memory, "turning", frozenset())
    return {"controller": label, "terrain": terrain, "fault": fault, "seeds": seeds,
            "recalls": recalls, "success": success / seeds, "progress_m": progress / seeds,
            "falls": falls,
            "turn_share": sum(v for g, v in counts.items() if g in turning) / recalls,
            "rough_share": counts.get("rough", 0) / recalls,
            "touch_changed": (changed / recalls
                              if isinstance(memory, Counterfactual) else None)}


def loop_rows(configs: Sequence[tuple[str, ExperimentConfig]], terrains: Sequence[str],
              faults: Sequence[str], seeds: int, threads: int | None = 1
              ) -> list[dict[str, Any]]:
    return [loop_row(c, label, t, f, seeds, threads)
            for label, c in configs for t in terrains for f in faults]


__all__ = ["FAULTS", "FLIPS", "TERRAINS", "Counterfactual", "cue_flip_table", "loop_row",
           "loop_rows"]
