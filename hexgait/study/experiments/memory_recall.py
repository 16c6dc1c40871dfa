"""E1 without the body: where the memory alone goes from random cues (docs/analysis.md,
section 3; `python scripts/memory_alone_recall.py`).

Each cue is recalled by the memory alone (iterated to a fixed point, a 2-cycle or the step
cap, `memory.max_recall_steps`):

- (a) random ternary cues: the current part (angles, touch, distance) uniform in {-1, 0, +1},
  the next angles unknown (0);
- (a*) random ternary patterns: all elements uniform in {-1, 0, +1};
- (b) random joint angles, uniform within the model's joint limits (the distribution of
  `hexgait recall`), through the encoder, with the touch states the angles imply (a foot
  touches when its lift joint is below the midpoint of its gait angles) and the forward gait's
  far distance.

For (b) two loops follow: the ideal-kinematics loop (no body: each recalled next pose becomes
the next sensed pose, `hexgait.gait.analysis.kinematic_walk`, batched here), and the closed
loop in MuJoCo for comparison (the episodes of `hexgait recall`, E1, rebuilt here from the
sim layer).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait import associatron
from hexgait.gait.memory import Completions, GaitMemory
from hexgait.names import JOINTS, LEGS, joint_index

STATUS = {associatron.FIXED_POINT: "fixed_point", associatron.TWO_CYCLE: "two_cycle",
          associatron.STEP_CAP: "step_cap"}

#: The rows of the first table: (key of `memory_recall_report`, label).
ROWS = (("a_random_ternary_cue", "(a) random ternary cue, next unknown"),
        ("a_star_random_ternary_pattern", "(a*) random ternary pattern, all 24"),
        ("b_random_angles", "(b) random joint angles, consistent touch, far"))


def joint_limits(config: ExperimentConfig) -> np.ndarray:
    """(12, 2) joint ranges (rad) of the config's MuJoCo model, in names.JOINTS order."""
    from hexgait.sim.model import build_model

    model = build_model(config)
    return np.array([model.joint(j).range for j in JOINTS])


def consistent_touch(memory: GaitMemory, angles: np.ndarray) -> np.ndarray:
    """(B, 6) touch states the joint angles imply: a foot touches when its lift joint is below
    the midpoint of the lift gait angles."""
    a = memory.codec.layout.angles
    mid = np.radians((a.lift_up_deg + a.lift_down_deg) / 2)
    lifts = [joint_index(leg, "lift") for leg in LEGS]
    return angles[:, lifts] < mid


def random_cues(memory: GaitMemory, n: int, rng: np.random.Generator, *, whole: bool
                ) -> np.ndarray:
    """(n, N) ternary cues uniform in {-1, 0, +1}; unless `whole`, the next angles 0."""
    cues = rng.integers(-1, 2, size=(n, memory.size)).astype(np.int8)
    if not whole:
        cues[:, memory.codec.next_angles.slice] = 0
    return cues


def far_distance(memory: GaitMemory) -> float:
    """The forward (non-turning) gait's stored distance: no obstacle."""
    return max(g.distance_m for g in memory.gaits)


def summarize(memory: GaitMemory, done: Completions) -> dict[str, Any]:
    """Status fractions and how many recalls are stored patterns."""
    n = len(done)
    stored = done.similarity == 1.0
    names = memory.patterns.names
    return {
        "cues": n,
        **{name: float((done.status == code).mean()) for code, name in STATUS.items()},
        "stored_pattern": float(stored.mean()),
        "next_angles_of_nearest": float((done.next_similarity == 1.0).mean()),
        "has_unknown_element": float((done.states == 0).any(axis=1).mean()),
        "mean_similarity": float(done.similarity.mean()),
        "mean_recall_steps": float(done.steps.mean()),
        "stored_by_pattern": {names[i]: int((stored & (done.nearest == i)).sum())
                              for i in range(len(names))},
    }


def kinematic_loop(memory: GaitMemory, angles: np.ndarray, touch: np.ndarray,
                   distance_m: float, steps: int) -> np.ndarray:
    """`hexgait.gait.analysis.kinematic_walk` for a batch, the distance held: (B, steps)
    similarity of each recall. Unknown joints hold their angle; a foot's touch follows its lift
    sign when that is known."""
    angles = angles.copy()
    touch = touch.copy()
    lifts = [joint_index(leg, "lift") for leg in LEGS]
    distance = np.full(len(angles), distance_m)
    out = np.empty((len(angles), steps))
    for t in range(steps):
        done = memory.complete_batch(angles, touch, distance)
        out[:, t] = done.similarity
        target = memory.codec.decode_next(done.states)
        angles = np.where(np.isnan(target), angles, target)
        lift = memory.codec.joint_signs(angles)[:, lifts]
        touch = np.where(lift != 0, lift < 0, touch)
    return out


def first_full(similarity: np.ndarray) -> np.ndarray:
    """Per row the first step from which the similarity stays 1.0 to the end, -1 if never."""
    full = similarity == 1.0
    stays = np.flip(np.cumprod(np.flip(full, axis=1), axis=1), axis=1).astype(bool)
    return np.where(stays.any(axis=1), np.argmax(stays, axis=1), -1)


def loop_summary(similarity: np.ndarray, within: int) -> dict[str, Any]:
    """Of a (cues, steps) similarity array: the shares that reach 1.0 and stay (by step
    `within`), the worst first step, the share whose last recall is stored."""
    first = first_full(similarity)
    reached = first >= 0
    return {
        "cues": len(similarity), "steps": similarity.shape[1],
        "reach_and_stay": float(reached.mean()),
        "reach_within": float((reached & (first <= within)).mean()),
        "worst_first_step": int(first[reached].max()) if reached.any() else None,
        "final_stored": float((similarity[:, -1] == 1.0).mean()),
    }


def closed_loop(config: ExperimentConfig, poses: int, within: int) -> dict[str, Any]:
    """E1 in MuJoCo, the episodes `hexgait recall` runs: its random poses (stream
    [seed, 2], uniform within the joint limits), each dropped from `drop_m`, with its own
    randomization, no obstacles unless `with_obstacles`, `steps` recalls each."""
    from hexgait.sim.model import build_model
    from hexgait.sim.runner import run_episodes
    from hexgait.sim.world import EpisodeSpec

    e = config.experiments.recall
    if not e.with_obstacles:
        config = config.model_copy(update={"world": config.world.model_copy(
            update={"obstacles": ()})})
    model = build_model(config)
    limits = np.array([model.joint(j).range for j in JOINTS])
    rng = np.random.default_rng([config.seed, 2])
    angles = rng.uniform(limits[:, 0], limits[:, 1], size=(poses, len(JOINTS)))
    specs = [EpisodeSpec(seed=(config.seed, p), joint_angles=angles[p], drop_m=e.drop_m,
                         randomize=config.randomization.in_experiments) for p in range(poses)]
    run = run_episodes(config, specs, GaitMemory.from_config(config), steps=e.steps,
                       model=model)
    out = loop_summary(np.array([s.similarity for s in run.steps]).T, within)
    out["fell"] = int(run.world.fell.sum())
    return out


def memory_recall_report(config: ExperimentConfig, cues: int = 2000, seed: int = 0,
                         loop_steps: int = 30, closed_loop_poses: int = 100, *,
                         label: str | None = None) -> dict[str, Any]:
    """The three random-cue summaries (streams [seed, 0], [seed, 1], [seed, 2]), the ideal
    kinematics loop of (b), and (closed_loop_poses > 0) the MuJoCo E1 loop. `label`: the
    config's name in the report."""
    memory = GaitMemory.from_config(config)
    within = config.experiments.recall.within_steps
    rng_a, rng_whole, rng_b = (np.random.default_rng([seed, k]) for k in range(3))
    a = memory.recall_batch(random_cues(memory, cues, rng_a, whole=False))
    whole = memory.recall_batch(random_cues(memory, cues, rng_whole, whole=True))
    limits = joint_limits(config)
    angles = rng_b.uniform(limits[:, 0], limits[:, 1], size=(cues, len(JOINTS)))
    touch = consistent_touch(memory, angles)
    far = far_distance(memory)
    b = memory.complete_batch(angles, touch, np.full(cues, far))
    data = {
        "config": label, "seed": seed, "max_recall_steps": config.memory.max_recall_steps,
        "a_random_ternary_cue": summarize(memory, a),
        "a_star_random_ternary_pattern": summarize(memory, whole),
        "b_random_angles": summarize(memory, b),
        "b_ideal_kinematics_loop": loop_summary(
            kinematic_loop(memory, angles, touch, far, loop_steps), within),
        "within_steps": within,
    }
    if closed_loop_poses > 0:
        data["closed_loop_e1"] = closed_loop(config, closed_loop_poses, within)
    return data


def markdown(data: dict[str, Any]) -> str:
    """The tables of docs/analysis.md, section 3, from `memory_recall_report`."""
    lines = [f"## Memory alone: one recall (iterated, cap {data['max_recall_steps']} steps) "
             f"from random cues (seed {data['seed']})", "",
             "| cues | n | fixed point | 2-cycle | step cap | exactly a stored pattern | "
             "next angles of the nearest | a 0 element | mean similarity |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key, label in ROWS:
        s = data[key]
        lines.append(f"| {label} | {s['cues']} | {s['fixed_point']:.3f} | {s['two_cycle']:.3f} "
                     f"| {s['step_cap']:.3f} | {s['stored_pattern']:.3f} | "
                     f"{s['next_angles_of_nearest']:.3f} | {s['has_unknown_element']:.3f} | "
                     f"{s['mean_similarity']:.3f} |")
    within = data["within_steps"]
    lines += ["", "Stored patterns reached, by pattern: "
              + "; ".join(f"{label.split(')')[0]}): " + ", ".join(
                  f"{k} {v}" for k, v in data[key]["stored_by_pattern"].items())
                  for key, label in ROWS), "",
              "## The same random joint angles (b) in a loop", "",
              f"| loop | cues | recalls | reach 100 % and stay | ... by step {within} | "
              "worst first step | last recall stored |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    loops = [("ideal kinematics (no body)", data["b_ideal_kinematics_loop"])]
    if "closed_loop_e1" in data:
        loops.append(("closed loop, MuJoCo (`hexgait recall`)", data["closed_loop_e1"]))
    for label, s in loops:
        lines.append(f"| {label} | {s['cues']} | {s['steps']} | {s['reach_and_stay']:.3f} | "
                     f"{s['reach_within']:.3f} | {s['worst_first_step']} | "
                     f"{s['final_stored']:.3f} |")
    return "\n".join(lines) + "\n"
