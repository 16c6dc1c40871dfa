"""The recalls around the first switch to turning, as `hexgait simulate` runs them, and the cues
that would give the paper's incomplete F'3 (docs/analysis.md, section 2;
`python scripts/switch_sequence.py`).

Part A, the closed loop (`episode_window`): for the config with `seed` = s (the nominal robot
of `hexgait simulate`: `run_episode`), the recalls from `before` recalls before the first
switch to a turning gait to `after` recalls after it: the phase of the sensed pose, the
distance the memory saw, the recalled pattern, its similarity over the whole pattern and over
the next angles. A recall "F'k" is one that is no stored pattern (similarity < 1).

Part B, the memory alone (`memory_alone`): every stored pose with every distance code the
encoder can make (far, near, very near, no reading), and whether the recall is a stored
pattern.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.analysis import pose_state
from hexgait.gait.memory import GaitMemory
from hexgait.gait.switching import gait_switches
from hexgait.study.experiments.sensed_cues import OFF_GAIT, cue_pose

#: The distances of part B: one a distance code.
DISTANCES = (("far (0.80 m)", 0.80), ("near (0.20 m)", 0.20), ("very near (0.05 m)", 0.05),
             ("no reading (nan)", float("nan")))


def recall_label(memory: GaitMemory, state: np.ndarray) -> str:
    """The stored pattern a recall is, or "X'" (nearest X, not stored) with "incomplete" when
    some element is 0."""
    stored = memory.patterns.matrix
    hits = [i for i in range(len(stored)) if np.array_equal(stored[i], state)]
    if hits:
        return memory.pattern_name(hits[0])
    nearest = int(np.argmax(stored.astype(int) @ state.astype(int)))
    return memory.pattern_name(nearest) + "'" + (" incomplete" if (state == 0).any() else "")


def cue_difference(memory: GaitMemory, cue: np.ndarray, pose: str) -> str:
    """Which segments of a sensed cue differ from the stored cue of its pose, and by how many
    elements ("=" when none; "–" for an off-gait pose)."""
    if pose == OFF_GAIT:
        return "–"
    stored = memory.cue_of(memory.patterns.index(pose))
    parts = []
    for seg in memory.codec.segments:
        if seg.time == "next":
            continue
        n = int((cue[seg.slice] != stored[seg.slice]).sum())
        if n:
            parts.append(f"{seg.name} {n}")
    return ", ".join(parts) or "="


def episode_window(config: ExperimentConfig, memory: GaitMemory, seed: int, before: int,
                   after: int) -> dict[str, Any]:
    """One `hexgait simulate` episode of the config with `seed`: its recalls recomputed from
    the sensed state (checked against the episode's records), the window around the first
    switch to turning, and the recalls of the whole run that are no stored pattern."""
    from hexgait.sim.robot import SimRobot
    from hexgait.study.experiments.simulate import run_episode

    cfg = config.model_copy(update={"seed": seed})
    robot = SimRobot.from_config(cfg)
    result = run_episode(cfg, memory, robot=robot)
    records = result.records
    angles = result.qpos[:, robot.world.joint_qpos]  # the sensed angles of every recall
    codec = memory.codec
    touch = np.array([[c == "1" for c in r.touch] for r in records])
    distance = np.array([r.distance_m for r in records])
    cues = codec.encode_states(angles, touch, distance)
    done = memory.recall_batch(cues)
    if not np.allclose(done.similarity, [r.similarity for r in records]):
        raise RuntimeError("recomputed recalls differ from the episode's records")
    switches = gait_switches([r.gait for r in records], memory.turning)
    first = switches.first
    poses = [cue_pose(memory, c) for c in cues]
    rows = []
    lo, hi = (0, 0) if first is None else (max(0, first - before), min(len(records),
                                                                       first + after + 1))
    for t in range(lo, hi):
        r = records[t]
        rows.append({
            "step": t, "offset": t - first, "sensed_pose": poses[t],
            "cue_vs_stored": cue_difference(memory, cues[t], poses[t]),
            "distance_m": r.distance_m,
            "distance_code": cues[t, codec.distance.slice].tolist(),
            "recall": recall_label(memory, done.states[t]), "pattern": r.pattern,
            "similarity": r.similarity, "next_similarity": r.next_similarity})
    not_stored = [t for t in range(len(records)) if records[t].similarity < 1.0]
    return {
        "seed": seed, "first_switch": first, "switches": switches.count,
        "window": rows,
        "not_stored_steps": not_stored,
        "not_stored_labels": sorted({recall_label(memory, done.states[t]) for t in not_stored}),
        "incomplete_recalls": int((done.states == 0).any(axis=1).sum()),
        "f3_pose_not_stored": [t for t in not_stored if poses[t] == "F3"],
        "distance_codes_seen": sorted({tuple(c) for c in
                                       cues[:, codec.distance.slice].tolist()}),
    }


def memory_alone(memory: GaitMemory) -> list[dict[str, Any]]:
    """Every stored pose with each distance code: what the memory recalls."""
    rows = []
    for i, name in enumerate(memory.patterns.names):
        for label, d in DISTANCES:
            c = memory.complete(pose_state(memory, i, d))
            rows.append({"pose": name, "distance": label,
                         "distance_code": memory.codec.encode_distance(d).tolist(),
                         "recall": recall_label(memory, c.state), "similarity": c.similarity,
                         "next_similarity": c.next_similarity})
    return rows


def switch_report(config: ExperimentConfig, seeds: int = 5, before: int = 4, after: int = 4
                  ) -> dict[str, Any]:
    """Parts A (seeds 0..seeds-1) and B, and the F'3 summary."""
    memory = GaitMemory.from_config(config)
    episodes = [episode_window(config, memory, s, before, after) for s in range(seeds)]
    alone = memory_alone(memory)
    return {
        "episodes": episodes, "memory_alone": alone,
        "f3_prime_in_closed_loop": sum(1 for e in episodes if e["f3_pose_not_stored"]),
        "f3_prime_codes": [r["distance_code"] for r in alone
                           if r["pose"] == "F3" and r["similarity"] < 1.0],
    }


def markdown(data: dict[str, Any]) -> str:
    """The tables of docs/analysis.md, section 2 (one row a recall), from `switch_report`."""
    lines = ["## A. Recalls around the first switch to turning (`hexgait simulate`, seed s)", "",
             "| seed | step | offset | sensed pose | distance seen (m) | code | cue ≠ stored cue | "
             "recall | similarity | next similarity |",
             "|---:|---:|---:|---|---:|---|---|---|---:|---:|"]
    for e in data["episodes"]:
        if e["first_switch"] is None:
            lines.append(f"| {e['seed']} | – | – | no switch | | | | | | |")
        for r in e["window"]:
            code = " ".join(f"{v:+d}" for v in r["distance_code"])
            lines.append(f"| {e['seed']} | {r['step']} | {r['offset']:+d} | {r['sensed_pose']} "
                         f"| {r['distance_m']:.4f} | {code} | {r['cue_vs_stored']} | "
                         f"{r['recall']} | {r['similarity']:.3f} | {r['next_similarity']:.3f} |")
    lines += ["", "| seed | first switch | switches | recalls not stored (steps) | which | "
              "incomplete (a 0 element) | not stored at the F3 pose | distance codes seen |",
              "|---:|---:|---:|---|---|---:|---|---|"]
    for e in data["episodes"]:
        codes = ", ".join("(" + " ".join(f"{v:+d}" for v in c) + ")"
                          for c in e["distance_codes_seen"])
        lines.append(f"| {e['seed']} | {e['first_switch']} | {e['switches']} | "
                     f"{len(e['not_stored_steps'])} {e['not_stored_steps']} | "
                     f"{', '.join(e['not_stored_labels']) or '–'} | {e['incomplete_recalls']} | "
                     f"{e['f3_pose_not_stored'] or 'none'} | {codes} |")
    lines += ["", "## B. The memory alone: each stored pose with each distance code", "",
              "| pose | " + " | ".join(label for label, _ in DISTANCES) + " |",
              "|---|" + "---|" * len(DISTANCES)]
    names = list(dict.fromkeys(r["pose"] for r in data["memory_alone"]))
    for name in names:
        cells = [f"{r['recall']} ({r['similarity']:.2f} / {r['next_similarity']:.2f})"
                 for r in data["memory_alone"] if r["pose"] == name]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Cells: recall (similarity / next similarity); X' is no stored pattern.", "",
              f"F'3 (a recall at the F3 pose that is no stored pattern) in the closed loop: "
              f"**{data['f3_prime_in_closed_loop']}** of {len(data['episodes'])} episodes; "
              f"in the memory alone it needs the distance code(s) "
              f"{data['f3_prime_codes'] or 'none'} at the F3 pose."]
    return "\n".join(lines) + "\n"
