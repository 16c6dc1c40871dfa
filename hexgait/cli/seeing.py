"""Commands that show and compare runs: `render` (an MP4), `replay` (MuJoCo's viewer), `view`
(a web page, for headless machines),
`export-world` (the config's world as MJCF), `compare-runs`. Heavy modules (mujoco,
matplotlib, imageio) are imported inside the commands."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexgait.cli.common import ConfigArg, OutOpt, QuietOpt, fail, load_config, new_app
from hexgait.cli.common import progress as _progress

app = new_app()

RunDirArg = Annotated[Path, typer.Argument(help="A run folder.", show_default=False)]
EpisodeOpt = Annotated[str | None, typer.Option(
    "--episode", help="Which episode of a recall run (POSE), sweep run (CONDITION/SEED, "
                      "e.g. periodic_k2_i1/0) or benchmark run (CONTROLLER/TERRAIN/FAULT/"
                      "SEED).", show_default=False)]


@app.command()
def render(
    run_dir: RunDirArg,
    out: Annotated[Path | None, typer.Option("--out", help="The MP4 to write (default: "
                                             "<run folder>.mp4 beside the run folder, which "
                                             "is sealed).", show_default=False)] = None,
    fps: Annotated[int, typer.Option("--fps", min=1, max=120, help="Frames per second "
                                     "(real time).")] = 30,
    camera: Annotated[str, typer.Option("--camera", help="track (follows the torso), top "
                                        "(the whole world from above) or side.")] = "track",
    size: Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT in pixels, both even."
                                      )] = "640x480",
    episode: EpisodeOpt = None,
    shadows: Annotated[bool, typer.Option("--shadows", help="Shadows and reflections (slow "
                                          "on a software renderer).")] = False,
    quiet: QuietOpt = False,
) -> None:
    """An MP4 of a run, with the time, recall, recalled pattern and gait on each frame.

    simulate and virtual-robot folders keep their motion; a recall or sweep episode is
    simulated again from the run's config and seed (--episode). Headless: EGL or OSMesa."""
    from hexgait.study.experiments.episodes import run_motion
    from hexgait.study.views.video import (
        CAMERAS,
        RenderUnavailable,
        VideoError,
        VideoUnavailable,
        default_out,
        frame_times,
        gl_backend,
        parse_size,
        render_video,
        video_writer,
    )

    try:
        if camera not in CAMERAS:
            raise VideoError(f"--camera {camera}: one of {', '.join(CAMERAS)}")
        width_height = parse_size(size)
        target = out or default_out(run_dir, episode)
        from hexgait.runs import refuse_inside_run

        refuse_inside_run(target, "--out")  # a sealed run folder is its own command's
        if target.exists() or target.is_symlink():
            raise VideoError(f"{target}: exists; refusing to overwrite it (choose --out)")
        video_writer()  # before an episode is simulated again
        gl_backend()  # before mujoco is imported
        motion = run_motion(run_dir, episode)
        if motion.note:
            typer.echo(f"warning: {motion.note}", err=True)
        with _progress(len(frame_times(motion.t, fps)), quiet, "render", "frames") as advance:
            path, frames = render_video(motion, target, fps=fps, camera=camera,
                                        size=width_height, shadows=shadows,
                                        progress=advance)
    except (RenderUnavailable, VideoUnavailable) as exc:
        raise fail(str(exc)) from None
    except ValueError as exc:  # VideoError, RunDataError: the folder or an option
        raise fail(str(exc), 2) from None
    except OSError as exc:
        raise fail(str(exc)) from None
    typer.echo(f"wrote {path}: {frames} frames at {fps} fps ({frames / fps:.1f} s), "
               f"{width_height[0]}x{width_height[1]}, camera {camera}")


@app.command()
def replay(
    run_dir: RunDirArg,
    speed: Annotated[float, typer.Option("--speed", min=0.05, max=20.0,
                                         help="Playback speed (1: real time).")] = 1.0,
    episode: EpisodeOpt = None,
) -> None:
    """Play a run in MuJoCo's interactive viewer (passive: the recorded motion, in real time
    or scaled by --speed). Needs a display; `hexgait render` makes a video without one."""
    import os
    import sys

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        raise fail("replay needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                   "`hexgait render RUN_DIR` makes an MP4 without one")
    if os.environ.get("MUJOCO_GL", "glfw") != "glfw":
        raise fail(f"replay opens a window with GLFW; MUJOCO_GL={os.environ['MUJOCO_GL']} is "
                   "for headless rendering: unset it")
    from hexgait.study.experiments.episodes import run_motion

    try:
        motion = run_motion(run_dir, episode, verb="replay")
    except ValueError as exc:
        raise fail(str(exc), 2) from None
    from hexgait.study.views.replay import play

    try:
        shown = play(motion, speed)
    except Exception as exc:  # the viewer could not open a window (no GLFW, no GL)
        if isinstance(exc, KeyboardInterrupt):
            raise typer.Exit(130) from None
        raise fail(f"the viewer could not start: {type(exc).__name__}: {exc}") from None
    typer.echo(f"replayed {shown} of {len(motion.t)} samples at {speed:g}x")


@app.command()
def view(
    run_dir: RunDirArg,
    port: Annotated[int, typer.Option("--port", help="The TCP port to serve on (0: any free "
                                      "one).")] = 8765,
    host: Annotated[str, typer.Option("--host", help="The address to listen on; the default "
                                      "is this machine only (reach it with ssh -L).")
                    ] = "127.0.0.1",
    episode: EpisodeOpt = None,
    camera: Annotated[str, typer.Option("--camera", help="track (follows the torso), top "
                                        "(the whole world from above) or side.")] = "track",
    size: Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT of the frames in pixels."
                                      )] = "640x480",
) -> None:
    """Play a run in a web browser: play, pause, speed, a time scrubber, the recall, pattern
    and gait of the moment and each foot's touch switch. Frames come from MuJoCo's offscreen
    renderer (EGL or OSMesa): no display needed. Serves until Ctrl-C (docs/viewer.md)."""
    from hexgait.study.experiments.episodes import check_motion_source, run_motion
    from hexgait.study.views.video import (
        CAMERAS,
        RenderUnavailable,
        VideoError,
        gl_backend,
        parse_size,
    )

    try:
        if camera not in CAMERAS:
            raise VideoError(f"--camera {camera}: one of {', '.join(CAMERAS)}")
        if not 0 <= port <= 65535:
            raise VideoError(f"--port {port}: a TCP port, 0 to 65535 (0: any free one)")
        width_height = parse_size(size)
        check_motion_source(run_dir, episode, verb="view")  # a wrong folder: say so at once
        gl_backend()  # before mujoco is imported
        motion = run_motion(run_dir, episode, verb="view")
        if motion.note:
            typer.echo(f"warning: {motion.note}", err=True)
        from hexgait.study.views.web_view import duration_text, start_viewer

        viewer = start_viewer(motion, host=host, port=port, camera=camera,
                              size=width_height)
    except RenderUnavailable as exc:
        raise fail(str(exc)) from None
    except ValueError as exc:  # VideoError, ViewerError, RunDataError: the folder or an option
        raise fail(str(exc), 2) from None
    except OSError as exc:
        raise fail(str(exc)) from None
    typer.echo(f"serving {motion.title or run_dir} ({duration_text(motion)}) at {viewer.url}"
               "  (Ctrl-C to stop)")
    try:
        viewer.wait()
    except KeyboardInterrupt:  # Ctrl-C is how the viewer is meant to end: exit 0
        typer.echo("stopped")
    finally:
        viewer.stop()


@app.command("export-world")
def export_world(
    config: ConfigArg = None,
    out: Annotated[Path | None, typer.Option("--out", help="The MJCF file to write (default: "
                                             "standard output); never overwritten.",
                                             show_default=False)] = None,
) -> None:
    """The config's whole world (floor, robot, obstacles, a `start` keyframe) as one MJCF
    file, for MuJoCo's own tools (python -m mujoco.viewer --mjcf FILE)."""
    cfg = load_config(config)
    import sys

    from hexgait.sim.model import world_xml

    text = world_xml(cfg)
    if out is None:
        sys.stdout.write(text)
        return
    from hexgait.runs import RunFolderError, create_exclusive, refuse_inside_run

    try:
        refuse_inside_run(out, "--out")
    except RunFolderError as exc:
        raise fail(str(exc), 2) from None
    try:
        with create_exclusive(out, newline=None) as handle:
            handle.write(text)
    except FileExistsError:
        raise fail(f"--out {out}: exists; refusing to overwrite it", 2) from None
    except OSError as exc:
        raise fail(f"--out {out}: {exc.strerror or exc}") from None
    typer.echo(f"wrote {out}: the world of {config or 'the default config'} "
               f"({len(cfg.world.obstacles)} obstacle(s)); open it with "
               f"python -m mujoco.viewer --mjcf {out}")


@app.command("compare-runs")
def compare_runs(
    run_dirs: Annotated[list[Path], typer.Argument(help="Two or more run folders (simulate, "
                                                        "virtual-robot, run-robot); the "
                                                        "first is the reference.",
                                                   show_default=False)],
    out: OutOpt = Path("results"),
    quiet: QuietOpt = False,
) -> None:
    """Put runs side by side: one table of their summaries, their configs' differences, the
    deviation of each from the first (as `compare`), overlaid trajectories, similarity
    curves and gait diagrams, in a new run folder."""
    if len(run_dirs) < 2:
        raise fail("compare-runs needs at least two run folders", 2)
    from hexgait.study.views.compare_runs import compare_runs as run_compare

    try:
        with _progress(len(run_dirs), quiet, "compare-runs", "runs") as advance:
            run_compare(run_dirs, out, echo=typer.echo, progress=advance)
    except ValueError as exc:
        raise fail(str(exc), 2) from None
