"""`hexgait render RUN_DIR`: an MP4 of a run, rendered headless (MuJoCo's offscreen renderer
on EGL or OSMesa) and written with imageio's ffmpeg, with the time, the recall, the recalled
pattern and the gait drawn on each frame.

The motion to show (`RunMotion`) comes from `hexgait.study.experiments.episodes.run_motion`:
a `simulate` or `virtual-robot` folder keeps it (motion.npz), a `recall` or `sweep` episode is
simulated again. This module only draws it.

MuJoCo picks its GL backend once per process, when it is imported: `gl_backend` tries
MUJOCO_GL if set, else egl then osmesa, each in a short child process, so the command can
say in one line that none works instead of failing inside the renderer."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexgait.config import ExperimentConfig, ObstacleConfig

CAMERAS = ("track", "top", "side")
GL_BACKENDS = ("egl", "osmesa")
DEFAULT_FPS, DEFAULT_SIZE = 30, (640, 480)
MAX_SIDE = 4096


class VideoError(ValueError):
    """A one-line reason the video cannot be made (bad folder, episode, option)."""


def offscreen_model(rm: RunMotion, width: int, height: int,
                    error: type[VideoError] = VideoError):
    """The world a run's motion was recorded in, compiled with an offscreen buffer of at least
    width x height; `error` when the stored state is not that world's."""
    from hexgait.sim.model import build_model

    model = build_model(rm.config)
    if rm.qpos.shape[1] != model.nq:
        raise error(f"the stored state has {rm.qpos.shape[1]} coordinates, the config's "
                    f"world {model.nq}: not the world this run was made in")
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    return model


class RenderUnavailable(RuntimeError):
    """No OpenGL context can be made on this machine (one line: what was tried)."""


class VideoUnavailable(RuntimeError):
    """The MP4 writer (imageio-ffmpeg and its bundled ffmpeg) cannot be used (one line)."""


def video_writer() -> str:
    """The ffmpeg binary that writes the MP4 (imageio-ffmpeg's own); VideoUnavailable when
    imageio-ffmpeg cannot be imported or finds no ffmpeg, so a command can say so before it
    simulates anything."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except ImportError as exc:
        raise VideoUnavailable(f"no MP4 writer: imageio-ffmpeg cannot be imported ({exc}); it "
                               "is a dependency of hexgait: pip install imageio-ffmpeg"
                               ) from None
    except (RuntimeError, OSError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise VideoUnavailable(f"no MP4 writer: imageio-ffmpeg finds no ffmpeg binary "
                               f"({reason}); reinstall imageio-ffmpeg or set "
                               "IMAGEIO_FFMPEG_EXE") from None


# ---------------------------------------------------------------------------------------------
# GL backend

_PROBE = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom "
          "size=\"1\"/></worldbody></mujoco>'); r = mujoco.Renderer(m, 16, 16); "
          "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d); r.render()")


def _probe(backend: str) -> str | None:
    """None when MuJoCo renders with `backend` in a child process, else the last line of its
    error."""
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)  # mujoco sets it from MUJOCO_GL
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                             text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return type(exc).__name__
    if out.returncode == 0:
        return None
    lines = [line for line in out.stderr.strip().splitlines() if line.strip()]
    return lines[-1][:160] if lines else f"exit {out.returncode}"


def gl_backend() -> str:
    """The GL backend to render with, set in MUJOCO_GL for this process (before mujoco is
    imported); RenderUnavailable when none works. An explicit MUJOCO_GL is the only one
    tried."""
    chosen = os.environ.get("MUJOCO_GL")
    tried = [chosen] if chosen else list(GL_BACKENDS)
    problems = []
    for backend in tried:
        problem = _probe(backend)
        if problem is None:
            os.environ["MUJOCO_GL"] = backend
            return backend
        problems.append(f"{backend}: {problem}")
    raise RenderUnavailable("no OpenGL context for MuJoCo's offscreen renderer ("
                            + "; ".join(problems) + "); install EGL (libegl1) or OSMesa "
                            "(libosmesa6), or set MUJOCO_GL")


# ---------------------------------------------------------------------------------------------
# What to show


@dataclass
class RunMotion:
    """A run's motion and what to write on each frame: `config` is the world it was made in
    (the model is built from it), `turning` the controller's turning gaits (the frames'
    gait colours), computed once by whoever made the run."""

    config: ExperimentConfig
    t: np.ndarray  # (n,) s
    qpos: np.ndarray  # (n, nq)
    label_t: list[float] = field(default_factory=list)  # times the label changes
    labels: list[str] = field(default_factory=list)  # e.g. "recall 11: F4"
    gaits: list[str] = field(default_factory=list)  # the gait in force from label_t on
    title: str = ""
    note: str = ""  # for the user (a re-simulated episode that differs, say)
    turning: frozenset[str] = field(kw_only=True)
    # (n, 6) each foot's touch switch at the samples (names.LEGS), where the source has it
    contact: np.ndarray | None = field(default=None, kw_only=True)


# ---------------------------------------------------------------------------------------------
# Frames


def frame_times(t: np.ndarray, fps: float) -> np.ndarray:
    """The video's frame times: every 1/fps s from the first sample to the last, real
    time."""
    if len(t) == 0:
        return np.zeros(0)
    n = math.floor((float(t[-1]) - float(t[0])) * fps + 1e-9) + 1
    return float(t[0]) + np.arange(n) / fps


def parse_size(text: str) -> tuple[int, int]:
    """`WxH`, both even (the H.264 encoder's 4:2:0 chroma needs it), 32 to 4096."""
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit():
        raise VideoError(f"--size {text}: expected WIDTHxHEIGHT in pixels, e.g. 640x480")
    width, height = int(w), int(h)
    if not (32 <= width <= MAX_SIDE and 32 <= height <= MAX_SIDE) or width % 2 or height % 2:
        raise VideoError(f"--size {text}: width and height must be even numbers from 32 to "
                         f"{MAX_SIDE}")
    return width, height


def _camera(mujoco, camera: str, qpos: np.ndarray, obstacles: Sequence[ObstacleConfig],
            heading: float, fovy_deg: float):
    """A camera that frames the path (`qpos`'s x, y) and the obstacles, turned to the start
    `heading` (deg)."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    xy = qpos[:, :2]
    points = [xy]
    for ob in obstacles:
        (cx, cy), (sx, sy) = ob.center, ob.size
        points.append(np.array([[cx - sx / 2, cy - sy / 2], [cx + sx / 2, cy + sy / 2]]))
    everything = np.vstack(points)
    lo, hi = everything.min(axis=0) - 0.25, everything.max(axis=0) + 0.25
    centre = (lo + hi) / 2
    half = float(np.max(hi - lo)) / 2
    fit = half / math.tan(math.radians(fovy_deg) / 2) * 1.1
    if camera == "top":
        cam.lookat[:] = [centre[0], centre[1], 0.0]
        cam.distance, cam.elevation, cam.azimuth = fit, -90.0, heading + 90.0
    elif camera == "side":
        cam.lookat[:] = [centre[0], centre[1], 0.1]
        cam.distance, cam.elevation, cam.azimuth = fit * 1.1, -12.0, heading + 90.0
    else:
        cam.distance, cam.elevation, cam.azimuth = 1.4, -28.0, heading - 135.0
    return cam


GAIT_RGB = {"forward": (31, 119, 180), "turning": (255, 127, 14), "": (150, 150, 150)}


def _overlay(frame: np.ndarray, lines: Sequence[str], family: str, font) -> np.ndarray:
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    pad = max(3, frame.shape[0] // 80)
    boxes = [draw.textbbox((0, 0), line, font=font) for line in lines]
    height = sum(b[3] - b[1] + pad for b in boxes) + pad
    width = max(b[2] - b[0] for b in boxes) + 3 * pad + pad
    shade = np.asarray(image).copy()
    shade[:height, :width] = (shade[:height, :width] * 0.35).astype(np.uint8)
    image = Image.fromarray(shade)
    draw = ImageDraw.Draw(image)
    draw.rectangle([0, 0, pad, height], fill=GAIT_RGB[family])  # the gait's colour, at left
    y = pad
    for line, box in zip(lines, boxes, strict=True):
        draw.text((2 * pad, y - box[1]), line, fill=(255, 255, 255), font=font)
        y += box[3] - box[1] + pad
    return np.asarray(image)


def render_video(rm: RunMotion, out: str | Path, *, fps: float = DEFAULT_FPS,
                 camera: str = "track", size: tuple[int, int] = DEFAULT_SIZE,
                 shadows: bool = False, progress: Callable[[int], None] | None = None
                 ) -> tuple[Path, int]:
    """Write the MP4 (never over an existing file: it is made beside `out` and linked into
    place); returns (path, frames). `shadows`: shadows and reflections, which cost a
    software renderer (llvmpipe) about seven times the time of a frame."""
    import imageio_ffmpeg
    import mujoco
    from PIL import ImageFont

    out = Path(out)
    if camera not in CAMERAS:
        raise VideoError(f"--camera {camera}: one of {', '.join(CAMERAS)}")
    if out.exists() or out.is_symlink():
        raise VideoError(f"{out}: exists; refusing to overwrite it (choose --out)")
    if not out.parent.is_dir():
        raise VideoError(f"{out.parent}: no such folder")
    times = frame_times(rm.t, fps)
    if len(times) == 0:
        raise VideoError("the run has no motion samples to show")
    width, height = size
    model = offscreen_model(rm, width, height)
    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # no EGL/OSMesa context after all
        raise RenderUnavailable(f"no OpenGL context with MUJOCO_GL="
                                f"{os.environ.get('MUJOCO_GL', 'default')}: {exc}") from None
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(shadows)
    turning = rm.turning
    font = ImageFont.load_default(size=max(10, height // 26))
    cam = _camera(mujoco, camera, rm.qpos, rm.config.world.obstacles,
                  rm.config.start.heading_deg, float(model.vis.global_.fovy))
    sample = nearest_samples(rm.t, times)
    label_at = np.searchsorted(np.asarray(rm.label_t, dtype=float), times, side="right") - 1
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    os.fchmod(fd, 0o666 & ~_umask())  # as open() would make it (mkstemp gives 0o600)
    os.close(fd)
    frames = 0
    try:
        # the temporary name has no .mp4 ending: the container is named (-f mp4)
        writer = imageio_ffmpeg.write_frames(tmp, (width, height), fps=fps, codec="libx264",
                                             pix_fmt_out="yuv420p", macro_block_size=2,
                                             output_params=["-f", "mp4"],
                                             ffmpeg_log_level="error")
        writer.send(None)  # start the encoder
        try:
            for tf, i, k in zip(times, sample, label_at, strict=True):
                data.qpos[:] = rm.qpos[i]
                mujoco.mj_forward(model, data)
                if camera == "track":
                    cam.lookat[:] = data.qpos[:3]
                renderer.update_scene(data, cam)
                gait = rm.gaits[k] if k >= 0 else ""
                family = "" if not gait else "turning" if gait in turning else "forward"
                lines = [f"t = {tf:6.2f} s" + ("  (standing)" if tf < 0 else ""),
                         rm.labels[k] if k >= 0 else "before the first recall",
                         f"gait: {gait}" if gait else "gait: -"]
                writer.send(np.ascontiguousarray(_overlay(renderer.render(), lines,
                                                          family, font)))
                frames += 1
                if progress is not None:
                    progress(1)
        finally:
            writer.close()
            renderer.close()
        os.link(tmp, out)  # fails, rather than replaces, if something appeared there
    except FileExistsError:
        raise VideoError(f"{out}: appeared meanwhile; refusing to overwrite it") from None
    finally:
        with suppress(OSError):
            os.unlink(tmp)
    return out, frames


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def nearest_samples(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """For each of `times`, the index of the nearest sample of `t` (increasing)."""
    right = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    left = np.clip(right - 1, 0, len(t) - 1)
    return np.where(np.abs(t[left] - times) <= np.abs(t[right] - times), left, right)


def default_out(run_dir: Path, episode: str | None) -> Path:
    """Beside the run folder (which is sealed: a new file inside it would fail
    `hexgait check`): <run>.mp4, or <run>-<episode>.mp4."""
    name = run_dir.resolve().name + (f"-{episode.replace('/', '-')}" if episode else "")
    return run_dir.resolve().parent / f"{name}.mp4"
