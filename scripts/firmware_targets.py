"""docs/hardware.md section 8's numbers (issue 24: the firmware in the loop), rerun.

    make -C firmware
    PYTHONPATH=. python scripts/firmware_targets.py [--steps 120] [--phases 0,0.01,0.02,0.03]
        [--losses 2.0,2.1,...,3.1] [--sensitivity N] [--rehearsal] [--json PATH] [--out DIR]

1. The basic motion (`--steps` recalls) by `run-robot` in lockstep (one process, one clock)
   through the firmware ELF and through the Python board beside the emulator
   (`VirtualBoard.beside_emulator`; the same session: the same phase), for each phase of
   the PC against
   the board (`--phases`: seconds the board runs before the PC starts; the PC's 50 Hz poses
   then meet the firmware's 20 ms pulse slots at another point): first turning recall,
   collision, disarm, the time-aligned and path-shape distance of the torso paths (whole, and
   before 6.0 s: the straight walk to the box), the Python board against itself at phase 0
   (how much the PC's phase alone moves the path), and the firmware's own pulse trains
   replayed into a fresh body (the body is deterministic in its pins).
   `--sensitivity N`: N runs of the Python board with one slew step of one channel one
   period late, at random moments: how far one pin-level difference moves the walk.
2. Link loss (`--losses`: seconds after the first ARM at which the robot goes deaf): from
   the last valid frame to the safe stance on every pin and to the joints within 2 deg of
   it; the torso speed 1.5 s later; falls.
3. `--rehearsal`: `hexgait virtual-robot --board firmware` and `hexgait run-robot` as two
   processes over a pty in real time, and `hexgait compare` of its path against `hexgait
   simulate` (paper Fig. 10), the clocks aligned by the PC's first recall.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "firmware" / "harness"))


def config(steps: int | None):
    from hexgait.config import load_config

    cfg = load_config()
    if steps is None:
        return cfg
    return cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"recall_steps": steps})})


def lockstep(cfg, cal, out: Path, board=None, faults=None, pre_s: float = 0.0,
             linger_s: float = 0.0, body_hook=None):
    """run-robot in one process against a virtual robot; returns (robot, summary, error);
    the run folder is summary["run_dir"]."""
    from hexgait.hardware.calibration import HardwareSettings
    from hexgait.hardware.link import RobotDisarmed
    from hexgait.hardware.session import run_robot
    from hexgait.hardware.virtual.robot import Lockstep, sim_virtual_robot
    from hexgait.runs import read_manifest

    robot = sim_virtual_robot(cfg, cal, faults, board=board)
    if body_hook is not None:
        body_hook(robot)
    robot.advance_to(pre_s)
    ls = Lockstep(robot)
    error = None
    try:
        try:
            run = run_robot(cfg, HardwareSettings(), cal, "lockstep", out_dir=out,
                            transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep,
                            echo=lambda _: None)
        except RobotDisarmed as exc:
            error, run = exc, next(out.glob("run-robot-*"))
        if linger_s:
            robot.advance_to(robot.time + linger_s)
    finally:
        robot.close()
    return robot, read_manifest(run)["summary"] | {"run_dir": str(run)}, error


def recall_offset_s(run_dir: Path) -> float:
    """From the first ARM to the PC's first recall (frames.csv and trajectory.csv share the
    PC's clock): `hexgait simulate`'s t = 0 is its first recall, path.csv's the first ARM."""
    with (Path(run_dir) / "frames.csv").open() as handle:
        arm_t = next(float(r["t_s"]) for r in csv.DictReader(handle)
                     if r["dir"] == "tx" and r["type"] == "ARM")
    with (Path(run_dir) / "trajectory.csv").open() as handle:
        return float(next(csv.DictReader(handle))["t_s"]) - arm_t


def on_simulate_clock(path: np.ndarray, run_dir: Path) -> np.ndarray:
    shifted = path.copy()
    shifted[:, 0] -= recall_offset_s(run_dir)
    return shifted


def simulate_path(cfg) -> np.ndarray:
    from hexgait.study.experiments.simulate import run_episode

    path = run_episode(cfg).path
    return path[path[:, 0] >= 0]


def walked(robot) -> np.ndarray:
    path = robot.body.robot.path.copy()
    path[:, 0] -= robot.first_arm_s
    return path[path[:, 0] >= 0]


def targets(robot) -> tuple[np.ndarray, np.ndarray]:
    m = robot.body.robot.motion
    return m["t"] - robot.first_arm_s, m["target"]


#: the basic motion's first turning recall is 19 or 23 (0.7 s standing up, 0.3 s a recall):
#: the paths before 6.0 s are the straight walk towards the box
BEFORE_TURN_S = 6.0


def before(path: np.ndarray) -> np.ndarray:
    return path[path[:, 0] <= BEFORE_TURN_S]


def deviation(a: np.ndarray, b: np.ndarray) -> dict:
    from hexgait.study.measures.deviation import path_distance, time_aligned

    t, s = time_aligned(a, b), path_distance(a, b)
    return {"time_aligned_mean_cm": round(t.mean_m * 100, 2),
            "time_aligned_max_cm": round(t.max_m * 100, 2),
            "final_cm": round(t.final_m * 100, 2), "shape_mean_cm": round(s.mean_m * 100, 2)}


def replay_paths(cfg, cal, log: Path, first_arm_s: float, end_s: float) -> np.ndarray:
    """The firmware's own pulse trains (pulses.csv: each channel's last complete pulse before
    the step, as FirmwareBoard reads the pins) replayed open loop into a fresh body of the
    same world, stepped as in the run (10 ms): the body is deterministic in its pins if this
    gives the firmware's path."""
    import bisect

    import emulator as em

    from hexgait.hardware.virtual.bodies import SimBody

    trains = {ch: ([q.end * 1000 / em.F_CPU for q in train], [q.width_us for q in train])
              for ch, train in em.read_pulses(log).items()}
    body = SimBody.from_config(cfg, cal, keep_motion=False)
    positions = np.full(12, np.nan)
    while body.time + 0.5 * body.dt <= end_s:
        now = body.time * 1000
        for ch, (ends, widths) in trains.items():
            k = bisect.bisect_right(ends, now) - 1
            if k >= 0 and widths[k] >= 300:
                positions[ch] = widths[k]
        body.set_pulses(None if np.isnan(positions).any() else positions.copy())
        body.step()
    path = body.robot.path.copy()
    path[:, 0] -= first_arm_s
    return path[path[:, 0] >= 0]


def walk_row(robot, summary) -> dict:
    from hexgait.gait.paths import path_summary

    body = robot.body.robot
    return {"first_turn_step": summary["first_turn_step"], "collided": bool(body.collided),
            "fell": bool(body.fell), "disarmed_confirmed": summary["disarmed_confirmed"],
            "recall_steps": summary["recall_steps"],
            **{k: round(v, 3) for k, v in path_summary(walked(robot)).items()}}


def basic_motion(cfg, cal, out: Path, phases: list[float]) -> dict:
    from hexgait.hardware.virtual.board import VirtualBoard
    from hexgait.hardware.virtual.firmware import FirmwareBoard

    result: dict = {"phases": []}
    paths: dict[str, np.ndarray] = {}
    sim = simulate_path(cfg)
    for pre in phases:
        py, py_summary, _ = lockstep(cfg, cal, out / f"python-{pre:g}",
                                     VirtualBoard.beside_emulator(cal), pre_s=pre)
        folder = out / f"firmware-{pre:g}"
        t = time.perf_counter()
        fw, summary, _ = lockstep(cfg, cal, folder,
                                  FirmwareBoard.start(cal, log_dir=folder / "board"),
                                  pre_s=pre)
        row = {"phase_s": pre, "wall_s": round(time.perf_counter() - t, 1),
               "python": walk_row(py, py_summary), "firmware": walk_row(fw, summary),
               "firmware_vs_python": deviation(walked(py), walked(fw)),
               "firmware_vs_python_before_turn": deviation(before(walked(py)),
                                                           before(walked(fw)))}
        row["python_vs_simulate"] = deviation(
            sim, on_simulate_clock(walked(py), py_summary["run_dir"]))
        row["firmware_vs_simulate"] = deviation(
            sim, on_simulate_clock(walked(fw), summary["run_dir"]))
        paths.setdefault("python", walked(py))
        row["python_vs_python_phase0"] = deviation(paths["python"], walked(py))
        np.save(out / f"path-python-{pre:g}.npy", walked(py))
        np.save(out / f"path-firmware-{pre:g}.npy", walked(fw))
        replayed = replay_paths(cfg, cal, folder / "board", fw.first_arm_s, fw.time)
        row["firmware_pins_replayed_vs_firmware"] = deviation(walked(fw), replayed)
        print("phase:", row, flush=True)
        result["phases"].append(row)
    return result


def one_step_late_board(cal, channel: int, at_ms: float):
    """The Python board with one pin-level difference: channel `channel`'s first slew step
    at or after `at_ms` is not taken (it is one step behind from then until it reaches its
    target), the size of the differences between the firmware's pins and the Python
    board's model measured in the replay (0.8 % of samples, one slew step for one period)."""
    from hexgait.hardware.virtual.board import VirtualBoard

    class OneStepLate(VirtualBoard):
        def __post_init__(self) -> None:
            super().__post_init__()
            self.skipped_at_ms: float | None = None

        def _run_slots(self, now_ms: float) -> None:
            if (self.skipped_at_ms is None and self._slew_out is not None
                    and self._slot_next_ms[channel] <= now_ms
                    and self._slot_next_ms[channel] >= at_ms
                    and self.targets_us[channel] != self._slew_out[channel]):
                self.skipped_at_ms = float(self._slot_next_ms[channel])
                self._slot_next_ms[channel] += self.servo_period_ms  # the step not taken
                self._pulse_end_ms[channel] = self.skipped_at_ms + self._pulse_us[channel] / 1000
            super()._run_slots(now_ms)

    return OneStepLate(cal)


def sensitivity(cfg, cal, out: Path, count: int, seed: int = 0) -> dict:
    """How far one pin-level difference moves the basic motion: the Python board against
    itself with a single slew step of a single channel one period late, at a random moment
    (uniform over the walk, and over the straight walk before the turn) and channel; the
    time-aligned distance of the torso paths, whole and before the turn. If one step moves
    the whole path by more than 5 cm, no board short of pin-exact can stay within 5 cm of
    another through the turn (issue 24, target 1)."""
    rng = np.random.default_rng(seed)
    ref, ref_summary, _ = lockstep(cfg, cal, out / "reference")
    end_ms = 1000 * (ref.time - 0.5)
    rows = []
    for k in range(count):
        ch = int(rng.integers(12))
        at_ms = float(rng.uniform(1000 * ref.first_arm_s + 500, end_ms))
        late, summary, _ = lockstep(cfg, cal, out / f"late-{k}",
                                    one_step_late_board(cal, ch, at_ms))
        row = {"channel": ch, "at_s": round(at_ms / 1000 - ref.first_arm_s, 2),
               "skipped": late.board.skipped_at_ms is not None,
               "first_turn_step": summary["first_turn_step"],
               "whole": deviation(walked(ref), walked(late)),
               "before_turn": deviation(before(walked(ref)), before(walked(late)))}
        print("one step late:", row, flush=True)
        rows.append(row)
    whole = np.array([r["whole"]["time_aligned_mean_cm"] for r in rows])
    return {"reference_first_turn_step": ref_summary["first_turn_step"], "runs": rows,
            "whole_mean_cm": {"median": float(np.median(whole)), "min": float(whole.min()),
                              "max": float(whole.max()),
                              "share_over_5cm": float(np.mean(whole > 5.0))}}


def link_losses(cal, out: Path, losses: list[float]) -> list[dict]:
    import emulator as em

    from hexgait.hardware.virtual.faults import LinkFaults
    from hexgait.hardware.virtual.firmware import FirmwareBoard

    cfg = config(20)
    rows = []
    safe = [int(v) for v in cal.safe_pulses_us]
    for deaf in losses:
        folder = out / f"loss-{deaf:g}"
        robot, summary, error = lockstep(cfg, cal, folder,
                                         FirmwareBoard.start(cal, log_dir=folder / "board"),
                                         LinkFaults(deaf_after_s=deaf), linger_s=1.5)
        log = folder / "board"
        rx = em.read_rx(log)
        last = max(r.cycle for r in rx.frames if r.frame is not None)
        ends = []
        for ch, train in em.read_pulses(log).items():
            k = len(train)
            while k > 0 and abs(train[k - 1].width_us - safe[ch]) <= 10:
                k -= 1
            ends.append(max(train[k].end, last))
        body = robot.body.robot
        m = body.motion
        off = np.degrees(np.abs(m["qpos"][:, body.world.joint_qpos]
                                - cal.safe_angles_rad)).max(axis=1)
        t_last = last / em.F_CPU
        late = np.flatnonzero((m["t"] > t_last) & (off > 2.0))
        tail = body.path[body.path[:, 0] > body.path[-1, 0] - 1.0]
        speed = np.linalg.norm(np.diff(tail[:, 1:3], axis=0), axis=1).sum() / (
            tail[-1, 0] - tail[0, 0])
        row = {"deaf_after_s": deaf, "ended_by": summary["ended_by"],
               "error": str(error) if error else None,
               "disarmed_confirmed": summary["disarmed_confirmed"],
               "last_frame_to_pins_safe_ms": round((max(ends) - last) * 1000 / em.F_CPU, 1),
               "last_frame_to_joints_within_2deg_ms":
                   round((m["t"][late[-1] + 1] - t_last) * 1000, 1) if late.size else 0.0,
               "max_joint_off_at_loss_deg": round(float(np.interp(t_last, m["t"], off)), 1),
               "speed_last_s_mm_s": round(float(speed) * 1000, 3), "fell": bool(body.fell),
               "collided": bool(body.collided)}
        print("link loss:", row, flush=True)
        rows.append(row)
    return rows


def rehearsal(out: Path) -> dict:
    """Two processes over a pty, as a user rehearses; then simulate and compare."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    hexgait = [sys.executable, "-m", "hexgait.cli"]
    out.mkdir(parents=True, exist_ok=True)
    link = out / "robot-link"
    robot = subprocess.Popen([*hexgait, "virtual-robot", "--board", "firmware", "--link",
                              str(link), "--sessions", "1", "--out", str(out / "vr")],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             env=env, cwd=REPO)
    assert robot.stdout is not None
    first = robot.stdout.readline()
    assert first.startswith("virtual robot: serving on"), first
    pc = subprocess.run([*hexgait, "run-robot", "--port", str(link), "--out", str(out / "rr")],
                        capture_output=True, text=True, env=env, cwd=REPO, timeout=600)
    robot_out = robot.communicate(timeout=120)[0]
    print(pc.stdout, pc.stderr, first, robot_out, sep="\n", flush=True)
    sim = subprocess.run([*hexgait, "simulate", "--out", str(out / "sim")], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=600)
    (vr_run,) = (out / "vr").iterdir()
    (rr_run,) = (out / "rr").iterdir()
    (sim_run,) = (out / "sim").iterdir()
    # the clocks: simulate's t = 0 is its first recall; path.csv's the first ARM; the PC's
    # frames.csv and trajectory.csv share its clock
    offset = -recall_offset_s(rr_run)
    cmp = subprocess.run([*hexgait, "compare", str(sim_run), "--measured",
                          str(vr_run / "path.csv"), "--offset-s", f"{offset:.3f}", "--out",
                          str(out / "cmp")], capture_output=True, text=True, env=env,
                         cwd=REPO, timeout=600)
    print(sim.stdout[-500:], cmp.stdout, cmp.stderr, sep="\n", flush=True)
    (cmp_run,) = (out / "cmp").iterdir()
    manifest = json.loads((cmp_run / "manifest.json").read_text())
    vr = json.loads((vr_run / "manifest.json").read_text())
    rr = json.loads((rr_run / "manifest.json").read_text())
    return {"offset_s": round(offset, 3), "compare": manifest["summary"],
            "virtual_robot": {k: vr["summary"].get(k) for k in (
                "distance_walked_m", "net_displacement_m", "collided", "fell", "firmware",
                "board_decoder", "sessions_ended")} | {"serve": vr.get("serve")},
            "run_robot": {k: rr["summary"].get(k) for k in (
                "recall_steps", "first_turn_step", "disarmed_confirmed", "ended_by",
                "data_age_median_ms", "data_age_max_ms", "link", "decoder")},
            "folders": {"simulate": str(sim_run), "virtual_robot": str(vr_run),
                        "run_robot": str(rr_run), "compare": str(cmp_run)}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--phases", default="0,0.01,0.02,0.03")
    parser.add_argument("--losses", default=",".join(f"{2.0 + 0.1 * k:.1f}" for k in range(12)))
    parser.add_argument("--rehearsal", action="store_true")
    parser.add_argument("--sensitivity", type=int, default=0,
                        help="runs of the Python board with one slew step one period late")
    parser.add_argument("--out", type=Path, default=Path("results") / "firmware-targets")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    from hexgait.hardware.calibration import load_calibration

    cal = load_calibration()
    result: dict = {"loadavg_before": Path("/proc/loadavg").read_text().split()[:3]}
    if args.phases:
        result["basic_motion"] = basic_motion(config(args.steps), cal, args.out / "basic",
                                              [float(v) for v in args.phases.split(",")])
    if args.losses:
        result["link_loss"] = link_losses(cal, args.out / "loss",
                                          [float(v) for v in args.losses.split(",")])
    if args.sensitivity:
        result["sensitivity"] = sensitivity(config(args.steps), cal, args.out / "sensitivity",
                                            args.sensitivity)
    if args.rehearsal:
        result["rehearsal"] = rehearsal(args.out / "rehearsal")
    result["loadavg_after"] = Path("/proc/loadavg").read_text().split()[:3]
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
