"""Which motion a run folder shows (`hexgait render`, `replay`, `view`): a `simulate` or
`virtual-robot` folder keeps it (motion.npz: the full state at the path samples); a `recall`,
`sweep-sensor-errors` or `benchmark` episode (chosen with --episode) is simulated again from
the run's config (a benchmark's: its point of the suite) and the episode's seed, which gives
the same numbers (a batch of one is any batch's episode: tests/test_batch.py; a sweep
episode's path and a benchmark episode's progress are checked against those stored). A
`run-robot` folder has no simulated state to show. The views draw what this returns."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.study.views.video import RunMotion, VideoError


def _records(run_dir: Path) -> tuple[list[float], list[str], list[str]]:
    path = run_dir / "trajectory.csv"
    if not path.is_file():
        return [], [], []
    from hexgait.study.engine.table import DataError, read_limited

    try:
        rows = list(csv.DictReader(io.StringIO(read_limited(path, str(path)), newline="")))
    except (DataError, csv.Error) as exc:
        raise VideoError(str(exc)) from None
    try:
        return ([float(r["t_s"]) for r in rows],
                [f"recall {int(r['step'])}: {r['pattern']}" for r in rows],
                [r["gait"] for r in rows])
    except (KeyError, ValueError) as exc:
        raise VideoError(f"{path}: not a trajectory.csv of recalls ({exc})") from None


# the commands whose run folders keep the motion, and those whose episodes are simulated again
WITH_MOTION = ("simulate", "virtual-robot")
WITH_EPISODES = ("recall", "sweep-sensor-errors", "benchmark")
EPISODE_IDS = {"recall": "POSE (0, 1, ...)", "sweep-sensor-errors": "CONDITION/SEED (e.g. "
               "none_k0_i1/0)", "benchmark": "CONTROLLER/TERRAIN/FAULT/SEED (as in "
               "benchmark.csv)"}


def check_motion_source(run_dir: str | Path, episode: str | None = None, *,
                        verb: str = "render") -> tuple[str, ExperimentConfig]:
    """(the command that made the folder, its config) when `run_motion` can show it with
    this `episode`; VideoError (one line) otherwise. Cheap: nothing is simulated or
    rendered, so a command can refuse a wrong folder before it sets up a GL context."""
    from hexgait.runs import RunFolderError, read_manifest
    from hexgait.study.rundata.data import read_run_config
    from hexgait.study.rundata.motion import MOTION_FILE

    run_dir = Path(run_dir)
    try:
        command = read_manifest(run_dir).get("command")
    except RunFolderError as exc:
        raise VideoError(str(exc)) from None
    if command not in (*WITH_MOTION, *WITH_EPISODES, "run-robot"):
        # the manifest says which command made the folder: no need to guess
        raise VideoError(f"{run_dir} is a {command} run; {verb} takes "
                         f"{' or '.join(WITH_MOTION)} runs, or --episode ID of a "
                         f"{', '.join(WITH_EPISODES[:-1])} or {WITH_EPISODES[-1]} run")
    _, config = read_run_config(run_dir)
    if command in WITH_EPISODES:
        if episode is None:
            raise VideoError(f"{run_dir}: a {command} run holds many episodes; choose one "
                             "with --episode " + EPISODE_IDS[command])
        return command, config
    if episode is not None:
        raise VideoError(f"--episode: a {command} run has one episode; leave --episode out")
    if command == "run-robot":
        raise VideoError(f"{run_dir}: a run-robot folder holds no simulated state (the real "
                         "robot's joints are in joints.csv); " + verb + " the virtual robot's "
                         "folder instead")
    if not (run_dir / MOTION_FILE).is_file():
        raise VideoError(f"{run_dir}: a {command} run without {MOTION_FILE} (the robot's "
                         "state over time): made by a hexgait that did not record it, or the "
                         "file was removed")
    return command, config


def run_motion(run_dir: str | Path, episode: str | None = None, *, verb: str = "render"
               ) -> RunMotion:
    """The motion of a run folder (and of which episode, for recall and sweep runs); `verb`
    is the command asking, for its one-line errors."""
    from hexgait.study.rundata.motion import MOTION_FILE, read_motion

    run_dir = Path(run_dir)
    command, config = check_motion_source(run_dir, episode, verb=verb)
    if command == "benchmark":
        return _benchmark_episode(run_dir, episode)
    if command in WITH_EPISODES:
        return (_recall_episode if command == "recall" else _sweep_episode)(config, run_dir,
                                                                          episode)
    try:
        motion = read_motion(run_dir / MOTION_FILE)
    except ValueError as exc:
        raise VideoError(str(exc)) from None
    if command == "virtual-robot":
        from hexgait.study.rundata.motion import commanded_gaits

        label_t, gaits = commanded_gaits(config, motion)
        labels = [f"commanded: {g}" for g in gaits]
    else:
        label_t, labels, gaits = _records(run_dir)
    from hexgait.gait.switching import turning_gaits

    return RunMotion(config, motion["t"], motion["qpos"], label_t, labels, gaits,
                     title=f"{command} {run_dir.name}",
                     turning=turning_gaits(config.gaits, config.layout),
                     contact=np.asarray(motion["contact"], dtype=bool))


def _episode_motion(config: ExperimentConfig, spec, steps: int, memory=None, model=None
                    ) -> tuple[RunMotion, np.ndarray]:
    from hexgait.gait.memory import GaitMemory
    from hexgait.sim.runner import run_episodes

    memory = memory or GaitMemory.from_config(config)
    run = run_episodes(config, [spec], memory, steps=steps, nthread=1, model=model,
                       keep_motion=True)
    motion = run.world.motion_arrays(0)
    assert motion is not None
    active = [s for s in run.steps if s.active[0]]
    label_t = [s.t for s in active]
    names = [memory.pattern_name(int(s.patterns[0])) for s in active]
    gaits = [memory.gait_name(int(s.patterns[0])) for s in active]
    labels = [f"recall {s.step}: {n}" for s, n in zip(active, names, strict=True)]
    return (RunMotion(config, motion["t"], motion["qpos"], label_t, labels, gaits,
                      turning=memory.turning, contact=motion["contact"]),
            run.world.path(0))


def _recall_episode(config: ExperimentConfig, run_dir: Path, episode: str) -> RunMotion:
    from hexgait.study.experiments.recall import recall_setup

    run_config, memory, model, specs = recall_setup(config)
    try:
        pose = int(episode)
    except ValueError:
        pose = -1
    if not 0 <= pose < len(specs):
        raise VideoError(f"--episode {episode}: a recall run has poses 0 to {len(specs) - 1}")
    rm, _ = _episode_motion(run_config, specs[pose], run_config.experiments.recall.steps,
                            memory, model)
    rm.title = f"recall {run_dir.name}, pose {pose}"
    return rm


def _sweep_episode(config: ExperimentConfig, run_dir: Path, episode: str) -> RunMotion:
    from hexgait.study.experiments import sensor_sweep as sweep

    key, _, seed_text = episode.partition("/")
    conditions = {c.key: c for c in sweep.episode_conditions(config)}
    seeds = config.experiments.sweep.seeds
    if key not in conditions or not seed_text.isdigit() or not int(seed_text) < seeds:
        raise VideoError(f"--episode {episode}: expected CONDITION/SEED with CONDITION one of "
                         f"{', '.join(conditions)} and SEED 0 to {seeds - 1}")
    condition, seed = conditions[key], int(seed_text)
    rm, path = _episode_motion(config, sweep.episode_specs(config, condition)[seed],
                               config.simulation.recall_steps)
    rm.title = f"sweep {run_dir.name}, {key} seed {seed}"
    try:
        stored = sweep._load_condition(run_dir, condition)["paths"][seed]
    except (ValueError, IndexError) as exc:
        rm.note = f"the stored episode cannot be read to check against ({exc})"
    else:
        if stored.shape != path.shape or not np.allclose(stored, path, atol=1e-9):
            rm.note = ("the episode simulated again differs from the path the sweep stored "
                       "(another hexgait, MuJoCo or numba version?)")
    return rm


def _benchmark_episode(run_dir: Path, episode: str) -> RunMotion:
    """A benchmark episode, CONTROLLER/TERRAIN/FAULT/SEED: its point's config from the suite
    the manifest keeps, simulated again as `metrics.run_chunk` runs it (a batch of one), its
    progress checked against benchmark.csv's row."""
    from hexgait.config import ConfigError
    from hexgait.gait.baselines import build_controller
    from hexgait.gait.paths import along_heading
    from hexgait.gait.sensors import SensorFaults
    from hexgait.runs import RunFolderError
    from hexgait.sim.world import EpisodeSpec
    from hexgait.study.engine.plan import point_config
    from hexgait.study.experiments.benchmark import DATA_FILE, resume_suite
    from hexgait.study.experiments.benchmark_suite import plan_suite

    try:
        suite = resume_suite(run_dir)
        plan = plan_suite(suite)
    except (RunFolderError, ConfigError) as exc:
        raise VideoError(f"{run_dir}: its suite cannot be read ({exc})") from None
    *names, seed_text = episode.split("/")
    wanted = dict(zip(("controller", "terrain", "fault"), names, strict=False))
    point = next((i for i, lab in enumerate(plan.labels) if len(names) == 3
                  and lab == wanted), None)
    if point is None or not seed_text.isdigit() or int(seed_text) not in suite.seed_list:
        first = "/".join(plan.labels[0].values())
        raise VideoError(f"--episode {episode}: expected CONTROLLER/TERRAIN/FAULT/SEED, e.g. "
                         f"{first}/{suite.seed_list[0]}, with controllers "
                         f"{', '.join(suite.controllers)}; terrains {', '.join(suite.terrains)}"
                         f"; faults {', '.join(suite.faults)}; seeds {suite.seed_list[0]} to "
                         f"{suite.seed_list[-1]}")
    seed = int(seed_text)
    try:
        config = point_config(plan.base, plan.points[point], f"{run_dir}: {episode}")
    except ConfigError as exc:
        raise VideoError(str(exc)) from None
    spec = EpisodeSpec(seed=(config.seed, seed), faults=SensorFaults.from_config(config.sensors),
                       randomize=config.randomization.in_experiments)
    rm, path = _episode_motion(config, spec, config.simulation.recall_steps,
                               build_controller(config))
    rm.title = f"benchmark {run_dir.name}, {episode}"
    stored = None
    table = run_dir / DATA_FILE
    if table.is_file():
        with table.open(newline="") as handle:
            for row in csv.DictReader(handle):
                if all(row.get(k) == v for k, v in wanted.items()) and row.get("seed") == str(
                        seed):
                    stored = row.get("progress_m")
    if stored in (None, ""):
        rm.note = "benchmark.csv has no row of this episode to check against"
    elif abs(float(stored) - float(along_heading(path)[-1])) > 1e-5:
        rm.note = (f"the episode simulated again walks {float(along_heading(path)[-1]):.4f} m, "
                   f"benchmark.csv says {float(stored):.4f} m (another hexgait, MuJoCo or "
                   "numba version?)")
    return rm


def view_run(run_dir: str | Path, episode: str | None = None, *, host: str = "127.0.0.1",
             port: int = 0, camera: str = "track", size: tuple[int, int] = (640, 480)):
    """`hexgait view` from Python: serve the run's motion (or one episode's) in a web page
    from a background thread; returns a `web_view.RunningViewer` (`.url`, `.stop()`, a
    context manager). Port 0: any free one. MuJoCo's GL backend is chosen here when mujoco
    is not imported yet; VideoError / RenderUnavailable (one line) when it cannot start."""
    import sys

    from hexgait.study.views.video import gl_backend
    from hexgait.study.views.web_view import start_viewer

    check_motion_source(run_dir, episode, verb="view")
    if "mujoco" not in sys.modules:
        gl_backend()  # MuJoCo reads MUJOCO_GL once, when it is imported
    return start_viewer(run_motion(run_dir, episode, verb="view"), host=host, port=port,
                        camera=camera, size=size)
