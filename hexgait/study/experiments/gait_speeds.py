"""What docs/simulation.md reports under "Measured" (`python scripts/gait_speeds.py`): the
open-loop speed of each gait table (`hexgait.sim.replay.replay_gait`, an empty floor) and the
paper's basic motion in the closed loop (`run_episode`, as `hexgait simulate` runs it) for
several seeds."""

from __future__ import annotations

import math
import time
from typing import Any

from hexgait.config import ExperimentConfig

#: Below this forward distance (m) a gait's heading drift per metre is not given.
MIN_FORWARD_FOR_DRIFT_M = 0.05


def gait_replays(config: ExperimentConfig, seconds: float = 10.0) -> list[dict[str, Any]]:
    """One row per gait of the config: forward distance, speed, turn, turn rate,
    displacement and heading drift (deg per metre forward; nan when it barely moves
    forward) over `seconds` of open-loop replay."""
    from hexgait.sim.replay import replay_gait

    rows = []
    for gait in config.gaits:
        r = replay_gait(config, gait.name, seconds)
        drift = (abs(r.turned_deg) / r.forward_m if r.forward_m > MIN_FORWARD_FOR_DRIFT_M
                 else math.nan)
        rows.append({"gait": gait.name, "seconds": seconds, "forward_m": r.forward_m,
                     "speed_m_s": r.forward_m / seconds, "turned_deg": r.turned_deg,
                     "turn_rate_deg_s": r.turned_deg / seconds,
                     "displacement_m": r.displacement_m, "drift_deg_per_m": drift,
                     "fell": r.fell})
    return rows


def basic_motion(config: ExperimentConfig, seeds: int = 5) -> list[dict[str, Any]]:
    """One row per seed 0..seeds-1: the `hexgait simulate` summary of the config with that
    seed, and the episode's wall time (s)."""
    from hexgait.study.experiments.simulate import run_episode

    rows = []
    for seed in range(seeds):
        started = time.perf_counter()
        s = run_episode(config.model_copy(update={"seed": seed})).summary
        rows.append({"seed": seed, "first_turn_step": s.first_turn_step,
                     "first_turn_x_m": s.first_turn_x_m,
                     "first_turn_y_m": s.first_turn_y_m, "turn_selections": s.turn_selections,
                     "min_clearance_m": s.min_clearance_m, "collided": s.collided,
                     "fell": s.fell, "final_x_m": s.final_x_m,
                     "final_y_m": s.final_y_m,
                     "final_heading_deg": s.final_heading_deg,
                     "distance_walked_m": s.distance_walked_m,
                     "wall_s": time.perf_counter() - started})
    return rows


def replay_markdown(rows: list[dict[str, Any]]) -> str:
    """The open-loop table of docs/simulation.md ("–": no drift for a gait that barely moves
    forward)."""
    seconds = rows[0]["seconds"] if rows else 0.0
    lines = [f"Open-loop gait replay, {seconds:g} s on an empty floor:", "",
             "| gait | forward (m) | speed (m/s) | turned (deg) | turn rate (deg/s) | "
             "displacement (m) | heading drift (deg/m) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        drift = "–" if math.isnan(r["drift_deg_per_m"]) else f"{r['drift_deg_per_m']:.2f}"
        lines.append(f"| {r['gait']} | {r['forward_m']:.3f} | {r['speed_m_s']:.3f} | "
                     f"{r['turned_deg']:.1f} | {r['turn_rate_deg_s']:.1f} | "
                     f"{r['displacement_m']:.3f} | {drift} |")
    return "\n".join(lines) + "\n"


def basic_motion_markdown(rows: list[dict[str, Any]]) -> str:
    """The closed-loop table of docs/simulation.md."""
    lines = [f"Closed loop, the config's world, seeds 0..{len(rows) - 1}:", "",
             "| seed | first turn (recall) | at x, y (m) | switches | min clearance (cm) | "
             "collision | fall | end x, y (m) | end heading (deg) | wall (s) |",
             "|---:|---:|---|---:|---:|---|---|---|---:|---:|"]
    for r in rows:
        x, y = r["first_turn_x_m"], r["first_turn_y_m"]
        at = f"{x:.2f}, {y:.2f}" if x is not None else "-"
        clearance = (f"{100 * r['min_clearance_m']:.1f}" if r["min_clearance_m"] is not None
                     else "-")
        lines.append(f"| {r['seed']} | {r['first_turn_step']} | {at} | {r['turn_selections']} | "
                     f"{clearance} | {'yes' if r['collided'] else 'no'} | "
                     f"{'yes' if r['fell'] else 'no'} | {r['final_x_m']:.2f}, {r['final_y_m']:.2f} "
                     f"| {r['final_heading_deg']:.0f} | {r['wall_s']:.1f} |")
    return "\n".join(lines) + "\n"


def markdown(data: dict[str, Any]) -> str:
    """Both tables, as `python scripts/gait_speeds.py` prints them."""
    return replay_markdown(data["replays"]) + "\n" + basic_motion_markdown(data["basic_motion"])
