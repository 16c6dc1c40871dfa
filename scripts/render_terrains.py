"""Render the pictures of docs/terrain.md: the robot standing (after the settle) on each
terrain kind of the default config at difficulty 0.5, headless, beside a hillshaded top view
of the ground's heights with contours, a colour bar and a scale bar in metres
(`hexgait.study.views.terrain_map`), one PNG per kind; and print the difficulty table of
docs/terrain.md (feature sizes at each level, in m and leg lengths).

    MUJOCO_GL=egl python scripts/render_terrains.py [--out docs/img] [--difficulty 0.5]
                                                   [--width 360] [--height 220] [--table-only]

MUJOCO_GL defaults to egl here (osmesa also works). The file kind renders a height map this
script writes (concentric ripples, 81 x 81, saved as terrain_file_example.npy beside the
pictures), so every picture is regenerated from the repository alone. The table is
`hexgait.study.experiments.terrain_table`; `--table-only` prints it without rendering (no GL
needed).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from hexgait.config import TERRAIN_KINDS, _default_mapping, _merge, config_from_mapping
from hexgait.study.experiments import terrain_table

#: Colours in the saved PNGs: a palette keeps each picture well under 100 KB.
COLOURS = 96


def example_heights() -> np.ndarray:
    """Concentric ripples, 0.4 m apart: a height map for the file kind."""
    g = np.linspace(-1.0, 1.0, 81)
    r = np.hypot(*np.meshgrid(g, g))
    return np.cos(2 * math.pi * r / 0.4).astype(np.float32)


#: The top view: this far (m) each side of a point this far ahead of the start.
MAP_HALF_M, MAP_AHEAD_M = 1.0, 0.5


def render(config, path: Path, width: int, height: int) -> int:
    """The render beside the height map, saved as a palette PNG; its size in bytes."""
    import io

    from PIL import Image

    from hexgait.sim.model import robot_scale
    from hexgait.sim.terrain import generate
    from hexgait.study.views.terrain_map import height_grid, terrain_figure

    ground = generate(config.world.terrain, config.start, config.seed, robot_scale())
    heading = math.radians(config.start.heading_deg)
    x0, y0 = config.start.position[:2]
    center = (x0 + MAP_AHEAD_M * math.cos(heading), y0 + MAP_AHEAD_M * math.sin(heading))
    heights, extent = height_grid(ground, center, MAP_HALF_M)
    fig = terrain_figure(robot_image(config, width, height), heights, extent,
                         title=f"{config.world.terrain.kind} terrain, difficulty "
                               f"{config.world.terrain.difficulty:g}",
                         start=(x0, y0), heading_deg=config.start.heading_deg)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    image = Image.open(buffer).convert("RGB")
    image = image.quantize(colors=COLOURS, method=Image.Quantize.MEDIANCUT)
    image.save(path, optimize=True)
    return path.stat().st_size


def robot_image(config, width: int, height: int) -> np.ndarray:
    """The robot standing on the terrain, from behind its left shoulder (RGB array)."""
    import mujoco

    from hexgait.sim.world import BatchWorld, EpisodeSpec

    world = BatchWorld(config, [EpisodeSpec(seed=0)], nthread=1)
    model = world.model
    data = mujoco.MjData(model)
    data.qpos[:] = world.qpos[0]
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        heading = math.radians(config.start.heading_deg)
        # from behind the robot's left shoulder, looking along its heading into the features
        camera.lookat[:] = data.qpos[:3] + np.array([0.45 * math.cos(heading),
                                                     0.45 * math.sin(heading), -0.08])
        camera.distance, camera.elevation = 1.5, -32.0
        camera.azimuth = math.degrees(heading) - 40.0
        option = mujoco.MjvOption()
        option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = False
        renderer.update_scene(data, camera, scene_option=option)
        return renderer.render().copy()
    finally:
        renderer.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/img")
    parser.add_argument("--difficulty", type=float, default=0.5)
    parser.add_argument("--width", type=int, default=360)
    parser.add_argument("--height", type=int, default=220)
    parser.add_argument("--table-only", action="store_true",
                        help="print the difficulty table only; render nothing")
    args = parser.parse_args(argv)
    if args.table_only:
        sys.stdout.write(terrain_table.markdown(terrain_table.difficulty_rows()))
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    heights = out / "terrain_file_example.npy"
    np.save(heights, example_heights())

    for kind in TERRAIN_KINDS:
        if kind == "mixed":
            continue  # a course of patches of the other kinds, each pictured on its own
        terrain = {"kind": kind, "difficulty": args.difficulty}
        if kind == "file":
            terrain.update(path=str(heights), size_m=[3.0, 3.0], center=[-0.6, 0.0])
        config = config_from_mapping(_merge(_default_mapping(), {"world": {"terrain": terrain}}),
                                     "render_terrains")
        path = out / f"terrain_{kind}.png"
        size = render(config, path, args.width, args.height)
        print(f"{path}: {size / 1024:.0f} KB", file=sys.stderr)

    sys.stdout.write(terrain_table.markdown(terrain_table.difficulty_rows()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
