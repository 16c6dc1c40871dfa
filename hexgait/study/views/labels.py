"""Axis labels in words with their units, for every figure: a dotted config key
(`world.terrain.rise_m`) or a table column (`progress_m`) as a reader says it ("step rise (m)").
The one home of these words; a key not listed is said from its own name (its last part, the
unit from its ending)."""

from __future__ import annotations

#: Config keys a sweep or a benchmark ladder sets, in words with the unit.
CONFIG_KEY_LABELS = {
    "seed": "seed (number)",
    "simulation.recall_steps": "recalls per episode (count)",
    "simulation.phase_s": "recall period (s)",
    "simulation.settle_s": "settling time (s)",
    "start.heading_deg": "start heading (°)",
    "sensors.touch_faults.reversed": "reversed touch sensors (count)",
    "sensors.touch_faults.interval_steps": "touch fault interval (recalls)",
    "memory.learning": "learning rule (name)",
    "controller.kind": "controller (name)",
    "world.terrain.kind": "terrain kind (name)",
    "world.terrain.difficulty": "terrain difficulty (0 to 1)",
    "world.terrain.rise_m": "step rise (m)",
    "world.terrain.block_height_m": "block height (m)",
    "world.terrain.gap_m": "gap width (m)",
    "world.terrain.amplitude_m": "height-field amplitude (m)",
    "world.terrain.slope_deg": "slope (°)",
    "experiments.grid.goal_m": "goal distance (m)",
}

#: Table columns (a metric per episode) in words with the unit.
METRIC_LABELS = {
    "episode_s": "episode length (s)",
    "goal_m": "goal distance (m)",
    "progress_m": "progress along the start heading (m)",
    "mean_speed_m_s": "mean speed (m/s)",
    "success": "success (share of episodes)",
    "reached_goal": "reached the goal (share of episodes)",
    "goal_distance_m": "distance left to the goal (m)",
    "time_to_goal_s": "time to the goal (s)",
    "fell": "fell (share of episodes)",
    "collided": "collided (share of episodes)",
    "unstable": "physics unstable (share of episodes)",
    "heading_drift_deg": "heading drift (°)",
    "first_turn_recall": "first turning recall (recall number)",
    "mean_similarity": "mean similarity to a stored pattern (fraction)",
    "cost_of_transport": "cost of transport (dimensionless)",
    "work_j": "mechanical work (J)",
    "deviation_m": "deviation from the fault-free run (m)",
}

#: Name endings that carry a unit (the longest first), as `config.md` writes them.
UNIT_ENDINGS = (("_m_s", "m/s"), ("_deg_s", "°/s"), ("_deg", "°"), ("_rad", "rad"),
                ("_mm", "mm"), ("_ms", "ms"), ("_m", "m"), ("_s", "s"), ("_hz", "Hz"),
                ("_kg", "kg"), ("_n", "N"), ("_j", "J"), ("_w", "W"), ("_v", "V"),
                ("_pct", "%"))


def _from_name(name: str, fallback_unit: str) -> str:
    for ending, unit in UNIT_ENDINGS:
        if name.endswith(ending) and len(name) > len(ending):
            return f"{name[:-len(ending)].replace('_', ' ')} ({unit})"
    return f"{name.replace('_', ' ')} ({fallback_unit})"


def config_key_label(key: str) -> str:
    """A dotted config key in words with its unit: `world.terrain.rise_m` -> "step rise (m)";
    a key not listed is said from its last part ("amplitude_m" -> "amplitude (m)")."""
    if key in CONFIG_KEY_LABELS:
        return CONFIG_KEY_LABELS[key]
    return _from_name(key.rsplit(".", 1)[-1], "value")


def metric_label(column: str) -> str:
    """A table column in words with its unit: `progress_m` -> "progress along the start
    heading (m)"; `recalls_<gait>` -> the share of recalls of that gait."""
    if column in METRIC_LABELS:
        return METRIC_LABELS[column]
    if column.startswith("recalls_"):
        return f"recalls of gait {column[len('recalls_'):]} (share of recalls)"
    return _from_name(column, "value")


def short_name(key: str) -> str:
    """A config key's words without the unit, for legends ("step rise")."""
    return config_key_label(key).rsplit(" (", 1)[0]
