"""What `render` and `simulate --render` say when they cannot make a video (docs/seeing.md): a
missing MP4 writer before anything is simulated, a render failure after a finished simulation
(the run stays COMPLETED), and a folder of another command named from its manifest."""

from __future__ import annotations

import sys

import pytest
from typer.testing import CliRunner

from hexgait.config import default_config
from hexgait.runs import COMPLETED, open_run, read_manifest


def _cli(*args):
    from hexgait.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def _error_lines(result):
    return [line for line in result.stderr.splitlines() if line.strip()]


@pytest.fixture
def short_config(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("simulation: {recall_steps: 2}\n")
    return path


@pytest.fixture
def no_writer(monkeypatch):
    """imageio-ffmpeg as if it were not installed (an import of it raises ImportError)."""
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)


def test_a_missing_writer_stops_simulate_render_before_a_run_folder_is_made(
        tmp_path, short_config, no_writer):
    result = _cli("simulate", short_config, "--render", "--out", tmp_path / "r", "--quiet")
    assert result.exit_code == 1
    (line,) = _error_lines(result)
    assert line.startswith("error: --render: no MP4 writer: imageio-ffmpeg cannot be imported")
    assert "Traceback" not in result.output
    assert not (tmp_path / "r").exists()  # never started, so never FAILED


def test_a_missing_writer_stops_render_in_one_line(tmp_path, no_writer):
    with open_run(tmp_path, "simulate", default_config()) as run:
        pass
    result = _cli("render", run.path, "--out", tmp_path / "v.mp4")
    assert result.exit_code == 1
    (line,) = _error_lines(result)
    assert line.startswith("error: no MP4 writer") and "pip install imageio-ffmpeg" in line
    assert not (tmp_path / "v.mp4").exists()


def test_a_render_failure_after_the_simulation_leaves_the_run_completed(
        tmp_path, short_config, monkeypatch):
    import hexgait.study.views.render as render
    import hexgait.study.views.video as video

    def broken_renderer(*_args, **_kwargs):
        raise video.RenderUnavailable("no OpenGL context with MUJOCO_GL=egl: lost (test)")

    monkeypatch.setattr(video, "gl_backend", lambda: "egl")  # the early check passes
    monkeypatch.setattr(render, "snapshot_strip", broken_renderer)
    result = _cli("simulate", short_config, "--render", "--out", tmp_path / "r", "--quiet")
    assert result.exit_code == 1
    (line,) = _error_lines(result)
    assert line.startswith("error: --render: no OpenGL context with MUJOCO_GL=egl: lost")
    (run_dir,) = (tmp_path / "r").iterdir()
    assert f"the simulation itself completed: {run_dir}" in line
    manifest = read_manifest(run_dir)
    assert manifest["status"] == COMPLETED
    assert manifest["render_error"].startswith("no OpenGL context")
    assert manifest["summary"]["distance_walked_m"] > 0  # the simulation's data stand
    rows = (run_dir / "trajectory.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 2  # header and the two recalls
    assert f"run folder: {run_dir}" in result.stdout


def test_simulate_from_python_raises_render_failed_with_the_run_folder(
        tmp_path, monkeypatch):
    import hexgait.study.views.render as render
    from hexgait.study.experiments.simulate import RenderFailed, simulate

    monkeypatch.setattr(render, "snapshot_strip",
                        lambda *a, **k: (_ for _ in ()).throw(OSError("disk full (test)")))
    from hexgait.config import with_overrides

    config = with_overrides(default_config(), {"simulation.recall_steps": 2})
    with pytest.raises(RenderFailed, match="disk full") as info:
        simulate(config, tmp_path, render=True, echo=lambda *_: None)
    assert read_manifest(info.value.run_path)["status"] == COMPLETED


@pytest.mark.parametrize("command", ["sweep", "compare-runs", "robustness"])
def test_render_names_the_command_of_another_folder(tmp_path, command):
    from hexgait.study.experiments.episodes import run_motion
    from hexgait.study.views.video import VideoError

    with open_run(tmp_path, command, default_config()) as run:
        pass
    with pytest.raises(VideoError) as info:
        run_motion(run.path)
    assert str(info.value) == (
        f"{run.path} is a {command} run; render takes simulate or virtual-robot runs, or "
        "--episode ID of a recall, sweep-sensor-errors or benchmark run")


def test_render_cli_on_a_benchmark_folder_without_an_episode_says_so_in_one_line(
        tmp_path, monkeypatch):
    import hexgait.study.views.video as video

    monkeypatch.setattr(video, "gl_backend", lambda: "egl")
    with open_run(tmp_path, "benchmark", default_config()) as run:
        pass
    result = _cli("render", run.path, "--out", tmp_path / "v.mp4")
    assert result.exit_code == 2
    (line,) = _error_lines(result)
    assert line == (f"error: {run.path}: a benchmark run holds many episodes; choose one with "
                    "--episode CONTROLLER/TERRAIN/FAULT/SEED (as in benchmark.csv)")
