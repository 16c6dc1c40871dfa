"""`hexgait learn demo`: a memory learned from recorded runs (docs/learning.md).

Reads the recall records of run folders (simulate, run-robot: joints.csv and trajectory.csv),
learns with `gait.demonstration`, checks the memory it makes (every pattern a fixed point,
the projector not the identity) and writes a config laid over the embedded default, whose
header says how it was made, plus a run folder with the transitions and the report.
"""

from __future__ import annotations

import csv
import io
import shlex
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hexgait.columns import check_columns
from hexgait.config import ExperimentConfig, LayoutConfig, load_config, overlay_config
from hexgait.gait.demonstration import (
    Demonstration,
    DemonstrationError,
    LearnedMemory,
    TouchRule,
    completed_from_cues,
    learn_from_demonstrations,
)
from hexgait.names import ANGLE_COLUMNS, COMMAND_COLUMNS, TOUCH_SENSORS
from hexgait.runs import atomic_write, file_sha256, open_run
from hexgait.study.engine.table import DataError, read_limited
from hexgait.study.rundata.data import RunDataError, read_run_config

#: The header line that marks a learned config (and what `rebuild` reads back).
HEADER = "# hexgait learned memory"


def _table(path: Path, columns: tuple[str, ...]) -> np.ndarray:
    """Named float columns of a run's CSV (nan and inf allowed: a held joint, no reading)."""
    source = str(path)
    text = read_limited(path, source)
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    header = next(reader, [])
    missing = [c for c in columns if c not in header]
    if missing:
        raise DataError(f"{source}: missing column(s) {', '.join(missing[:3])}; a recall "
                        f"record needs {', '.join(columns[:3])}, ...")
    index = [header.index(c) for c in columns]
    rows = []
    for line, record in enumerate(reader, start=2):
        if len(record) != len(header):
            raise DataError(f"{source}: line {line}: {len(record)} fields, the header has "
                            f"{len(header)}")
        try:
            rows.append([float(record[i]) for i in index])
        except ValueError:
            raise DataError(f"{source}: line {line}: a value is not a number") from None
    return np.array(rows, dtype=float).reshape(-1, len(columns))


def read_demonstration(run_dir: str | Path
                       ) -> tuple[Demonstration, ExperimentConfig, dict[str, Any]]:
    """A run folder's recalls as a demonstration, the config it ran with and its manifest."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise DemonstrationError(f"{run_dir}: no such run folder")
    try:
        manifest, config = read_run_config(run_dir)
    except RunDataError as exc:
        raise DemonstrationError(str(exc)) from None
    if not (run_dir / "joints.csv").is_file():
        hint = (" (a virtual-robot folder: its board records no distance readings; pass the "
                "run-robot folder of the same session)" if (run_dir / "events.csv").is_file()
                else "")
        raise DemonstrationError(f"{run_dir}: has no joints.csv{hint}")
    try:
        joints = _table(run_dir / "joints.csv", ("t_s", *ANGLE_COLUMNS, *COMMAND_COLUMNS))
        sensed = _table(run_dir / "trajectory.csv", ("t_s", *TOUCH_SENSORS, "distance_m"))
    except DataError as exc:
        raise DemonstrationError(str(exc)) from None
    n = min(len(joints), len(sensed))  # an interrupted run may end between the two writes
    if not np.allclose(joints[:n, 0], sensed[:n, 0]):
        raise DemonstrationError(f"{run_dir}: joints.csv and trajectory.csv disagree on the "
                                 "recall times")
    if not np.isfinite(joints[:n, :13]).all():
        raise DemonstrationError(f"{run_dir / 'joints.csv'}: a sensed angle is not finite")
    # joints.csv gives degrees, as configs do; the demonstration is in radians
    demo = Demonstration(str(run_dir), joints[:n, 0], np.radians(joints[:n, 1:13]),
                         np.radians(joints[:n, 13:25]),
                         sensed[:n, 1:7] > 0.5, sensed[:n, 7])
    return demo, config, manifest


def record_demonstrations(config: ExperimentConfig, seeds: range, out_dir: str | Path, *,
                          echo=print) -> list[Path]:
    """Demonstrations to learn from: `hexgait simulate` of the config once a seed, each robot
    randomized as the experiments' are (`randomization`), each its own run folder."""
    from hexgait.study.experiments.simulate import simulate

    randomized = config.model_copy(update={"randomization": config.randomization.model_copy(
        update={"in_simulate": True})})
    folders = []
    for seed in seeds:
        folders.append(simulate(randomized.model_copy(update={"seed": seed}), out_dir,
                                echo=lambda _line: None))
        echo(f"seed {seed}: {folders[-1]}")
    return folders


@dataclass(frozen=True)
class MemoryCheck:
    """What the learned memory does with its own patterns."""

    patterns: int
    size: int
    rank: int
    fixed_points: int  # patterns whose cue recalls the whole pattern


def check_memory(config: ExperimentConfig) -> MemoryCheck:
    """Recall every stored pattern from its cue (current part only): the learner's own
    completion check (`demonstration.completed_from_cues`), and the patterns' rank."""
    from hexgait.gait.patterns import PatternCodec, build_patterns

    stored = build_patterns(config.gaits, PatternCodec.from_layout(config.layout)).matrix
    fixed, _ = completed_from_cues(config.layout, config.gaits, config.memory)
    return MemoryCheck(len(stored), stored.shape[1], int(np.linalg.matrix_rank(stored)), fixed)


def learned_mapping(learned: LearnedMemory, duration_s: float) -> dict[str, Any]:
    """The config keys of a learned memory, to lay over the embedded default."""
    layout = learned.layout.model_dump(mode="json", exclude_none=True)
    # the default's variables this layout does not use are removed (null), not merged in
    unused = [name for name in load_config().layout.variables if name not in layout["variables"]]
    layout["variables"] = {**{name: None for name in unused}, **layout["variables"]}
    return {
        "memory": {"learning": "orthogonal", "recall": "iterated"},
        "layout": layout,
        "gaits": [g.model_dump(mode="json", exclude_none=True) for g in learned.gaits],
        "start": {"pose": learned.start_pose},
        "simulation": {"phase_s": learned.phase_s,
                       "recall_steps": max(1, round(duration_s / learned.phase_s))},
    }


def learn_demo(run_dirs: list[str | Path], out: str | Path, *,
               layout_file: str | Path | None = None, runs_dir: str | Path = "results",
               touch: TouchRule = "down", stride: int = 1, echo=print
               ) -> tuple[Path, Path]:
    """Learn from the run folders and write the config `out` (never over an existing file)
    and a run folder under `runs_dir`; returns (config path, run folder)."""
    out = Path(out)
    if out.exists():
        raise DemonstrationError(f"--out: {out} exists; a learned config is never written "
                                 "over another (choose a new name)")
    layout: LayoutConfig = load_config(layout_file).layout
    demos, configs, manifests = [], [], []
    for run_dir in run_dirs:
        demo, config, manifest = read_demonstration(run_dir)
        demos.append(demo)
        configs.append(config)
        manifests.append(manifest)
    learned = learn_from_demonstrations(
        demos, layout, control_chunk_s=configs[0].simulation.timestep_s
        * configs[0].simulation.control_substeps, touch=touch,
        memory=load_config().memory, stride=stride,
        servo_speed_deg_s=configs[0].simulation.servo_speed_deg_s)
    duration = configs[0].simulation.recall_steps * configs[0].simulation.phase_s
    mapping = learned_mapping(learned, duration)
    config = overlay_config(mapping, str(out))
    check = check_memory(config)
    if check.rank >= check.size:
        raise DemonstrationError(
            f"{len(demos)} demonstration(s): {check.patterns} patterns span all {check.size} "
            "elements, so the projector is the identity and recall says nothing new; learn "
            "from fewer runs or in a layout with more elements (--layout)")
    command = " ".join(shlex.quote(a) for a in ["hexgait", "learn", "demo", *map(str, run_dirs),
                                                 "--out", str(out)]
                       + (["--layout", str(layout_file)] if layout_file else [])
                       + (["--touch", touch] if touch != "down" else [])
                       + (["--stride", str(stride)] if stride != 1 else []))
    inputs = []
    for d, manifest in zip(run_dirs, manifests, strict=True):
        argv = manifest.get("argv") or []
        inputs.append({"run": str(d), "seed": manifest.get("seed"),
                       "made_by": " ".join(map(str, argv[1:])) if len(argv) > 1 else None,
                       "joints_sha256": file_sha256(Path(d) / "joints.csv"),
                       "trajectory_sha256": file_sha256(Path(d) / "trajectory.csv")})
    extra = {"learn": {"inputs": inputs, "layout_file": str(layout_file) if layout_file
                       else None, "command": command, "resolution": asdict(learned.resolution),
                       "check": asdict(check), "out": str(out)}}
    with open_run(runs_dir, "learn-demo", config, extra=extra) as run:
        with atomic_write(run.path / "transitions.csv", newline="") as handle:
            writer = csv.writer(handle)
            header = ("source", "row", "current", "next", "touch", "distance_m", "dwell_s")
            check_columns(header, "transitions.csv")
            writer.writerow(header)
            for tr in learned.transitions:
                writer.writerow((tr.source, tr.row, " ".join(tr.current), " ".join(tr.next),
                                 "".join("1" if b else "0" for b in tr.touch),
                                 f"{tr.distance_m:.4f}", f"{tr.dwell_s:.4f}"))
        text = _config_text(mapping, command, inputs, learned, check, run.path)
        with atomic_write(run.path / "learned.yaml") as handle:
            handle.write(text)
        with atomic_write(out) as handle:
            handle.write(text)
        run.update(summary={"patterns": check.patterns, "fixed_points": check.fixed_points,
                            "size": check.size, "phase_s": learned.phase_s})
    for line in learned.resolution.lines():
        echo(line)
    echo(f"{check.patterns} patterns, N = {check.size}, rank {check.rank}, "
         f"{check.fixed_points} fixed points; phase {learned.phase_s:g} s")
    echo(f"learned config: {out}")
    echo(f"run folder: {run.path}")
    return out, run.path


def _config_text(mapping: dict[str, Any], command: str, inputs: list[dict[str, str]],
                 learned: LearnedMemory, check: MemoryCheck, run_path: Path) -> str:
    lines = [HEADER + " (hexgait learn demo; docs/learning.md)",
             f"# command: {command}",
             *(f"# input: {i['run']} (seed {i['seed']}; made by: {i['made_by']}) joints.csv "
               f"sha256 {i['joints_sha256'][:16]}" for i in inputs),
             f"# run folder: {run_path}",
             *(f"# {line}" for line in learned.resolution.lines()),
             f"# memory: {check.patterns} patterns, N = {check.size}, rank {check.rank}, "
             f"{check.fixed_points} fixed points; phase {learned.phase_s:g} s ({learned.stride} "
             "of the demonstrations' control periods: --stride)",
             "# Laid over the embedded default; use it as any config (simulate, benchmark "
             "config_file, run-robot)."]
    body = yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None, width=100)
    return "\n".join(lines) + "\n" + body


def rebuild_command(config_file: str | Path) -> str | None:
    """The command recorded in a learned config's header (None: not a learned config)."""
    text = Path(config_file).read_text(encoding="utf-8")
    if not text.startswith(HEADER):
        return None
    for line in text.splitlines():
        if line.startswith("# command: "):
            return line[len("# command: "):]
    return None


__all__ = ["HEADER", "MemoryCheck", "check_memory", "learn_demo", "learned_mapping",
           "read_demonstration", "rebuild_command", "record_demonstrations"]
