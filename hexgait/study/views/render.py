"""Headless snapshots of a run (the paper's Fig. 9) with MuJoCo's offscreen renderer.

MUJOCO_GL must be set before mujoco is imported; the CLI chooses it (`video.gl_backend`)
when --render is asked for. Where no GL context can be made, `RenderUnavailable` says why."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.runs import atomic_write
from hexgait.study.views.video import RenderUnavailable


def snapshot_strip(config: ExperimentConfig, qpos: np.ndarray, patterns: Sequence[str],
                   out_png: Path, frames: int = 6, width: int = 320, height: int = 240,
                   times: Sequence[float] | None = None) -> Path:
    """Snapshots of the robot at `frames` recalls spread over the run: `qpos` (steps, nq) the
    state at each recall, `patterns` the pattern each recalled and `times` its time (for the
    titles)."""
    import mujoco

    from hexgait.sim.model import build_model

    if len(qpos) == 0:
        raise RenderUnavailable("no recall steps to show")
    model = build_model(config)
    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # no EGL/OSMesa context on this machine
        backend = os.environ.get("MUJOCO_GL", "default")
        raise RenderUnavailable(f"no OpenGL context with MUJOCO_GL={backend}: {exc}") from None
    try:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.distance, camera.elevation = 1.6, -35.0
        picks = np.linspace(0, len(qpos) - 1, frames).round().astype(int)
        images = []
        for k in picks:
            data.qpos[:] = qpos[k]
            mujoco.mj_forward(model, data)
            camera.lookat[:] = data.qpos[:3]
            camera.azimuth = math.degrees(math.atan2(data.qpos[1], data.qpos[0])) + 180.0 + 60.0
            renderer.update_scene(data, camera)
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.6 * len(images), 2.4))
    axes = fig.subplots(1, len(images))
    for ax, img, k in zip(np.atleast_1d(axes), images, picks, strict=True):
        ax.imshow(img)
        when = f"t = {times[k]:.1f} s, " if times is not None else ""
        ax.set_title(f"{when}recall {k}, {patterns[k]}", fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    with atomic_write(out_png, "wb") as handle:
        fig.savefig(handle, format="png", dpi=120)
    return out_png
