"""`hexgait replay`: a run's recorded motion in MuJoCo's interactive viewer (passive mode:
hexgait sets the state, the viewer draws it), paced by the wall clock."""

from __future__ import annotations

import time

from hexgait.study.views.video import RunMotion


def play(motion: RunMotion, speed: float = 1.0) -> int:
    """Show every sample at its time (scaled by `speed`) until the end or the window closes;
    returns the samples shown."""
    import mujoco
    import mujoco.viewer

    from hexgait.sim.model import build_model

    model = build_model(motion.config)
    data = mujoco.MjData(model)
    shown = 0
    with mujoco.viewer.launch_passive(model, data) as viewer:
        start = time.monotonic()
        t0 = float(motion.t[0])
        for t, qpos in zip(motion.t, motion.qpos, strict=True):
            if not viewer.is_running():
                break
            delay = (float(t) - t0) / speed - (time.monotonic() - start)
            if delay > 0:
                time.sleep(delay)
            with viewer.lock():
                data.qpos[:] = qpos
                data.time = float(t)
                mujoco.mj_forward(model, data)
            viewer.sync()
            shown += 1
    return shown
