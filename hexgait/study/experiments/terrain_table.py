"""The difficulty table of docs/terrain.md (`python scripts/render_terrains.py --table-only`):
each terrain kind's difficulty-driven feature sizes at a few levels, in m and in leg lengths
(`hexgait.sim.terrain.difficulty_table` on the model's `robot_scale()`)."""

from __future__ import annotations

from typing import Any

from hexgait.config import TERRAIN_KINDS

LEVELS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Keys whose values are not lengths (not scaled by the leg length).
DEGREES = ("slope_deg",)


def difficulty_rows(levels: tuple[float, ...] = LEVELS) -> dict[str, Any]:
    """{"leg_m", "foot_radius_m", "levels", "rows": [{"kind", "key", "unit" ("m" or "deg"),
    "values": [one a level], "legs": [value / leg length, or None for degrees]}]}."""
    from hexgait.sim.model import robot_scale
    from hexgait.sim.terrain import difficulty_table

    scale = robot_scale()
    rows = []
    for kind in TERRAIN_KINDS:
        for key, values in difficulty_table(kind, scale, levels).items():
            degrees = key in DEGREES
            rows.append({"kind": kind, "key": key, "unit": "deg" if degrees else "m",
                         "values": list(values),
                         "legs": None if degrees else [v / scale.leg_m for v in values]})
    return {"leg_m": scale.leg_m, "foot_radius_m": scale.foot_radius_m, "levels": list(levels),
            "rows": rows}


def markdown(data: dict[str, Any]) -> str:
    """The leg length line and the table, as docs/terrain.md quotes them."""
    levels = data["levels"]
    lines = [f"leg length {data['leg_m'] * 1000:.1f} mm, foot radius "
             f"{data['foot_radius_m'] * 1000:.1f} mm", "",
             "| kind | key | " + " | ".join(f"d = {d:g}" for d in levels) + " |",
             "|---|---|" + "---:|" * len(levels)]
    for row in data["rows"]:
        if row["unit"] == "deg":
            cells = [f"{v:.1f} deg" for v in row["values"]]
        else:
            cells = [f"{v * 1000:.0f} mm ({legs:.2f} L)"
                     for v, legs in zip(row["values"], row["legs"], strict=True)]
        lines.append(f"| {row['kind']} | `{row['key']}` | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
