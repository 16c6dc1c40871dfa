"""The firmware in the loop: its real-time factor and the cost of the basic motion's 36 s walk,
against baselines measured in the same run.

    python benchmarks/bench_firmware.py [--steps 120] [--build firmware/build] [--json PATH]

1. `run-robot` through the firmware ELF (`FirmwareBoard`: simavr in lockstep with the MuJoCo
   body, 160 000 cycles a 10 ms body step) in one process on one clock (`Lockstep`), the
   basic motion (`--steps` recalls; 120: 36.8 s from the first ARM): wall seconds, robot
   seconds, real-time factor (robot seconds per wall second), and the part spent waiting for
   the emulator;
2. the same session against the Python board (`VirtualBoard`): the baseline;
3. the emulator alone on the same number of cycles, idle board (no frames): in one `run`
   command, and in 10 ms steps (the lockstep's command round trips);
4. the MuJoCo body alone for the same number of 10 ms steps (SimRobot.wait, standing).

Absolute rates depend on the machine and its load (recorded: /proc/loadavg before and
after); compare the ratios. Needs `make -C firmware`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from hexgait.config import load_config
from hexgait.hardware.calibration import HardwareSettings, load_calibration
from hexgait.hardware.session import run_robot
from hexgait.hardware.virtual.firmware import F_CPU, Emulator, FirmwareBoard, firmware_files
from hexgait.hardware.virtual.robot import Lockstep, sim_virtual_robot
from hexgait.runs import read_manifest


def loadavg() -> list[float]:
    try:
        return [float(v) for v in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        return []


def session(cfg, cal, out: Path, board=None) -> dict:
    """run-robot in lockstep; wall and robot seconds."""
    robot = sim_virtual_robot(cfg, cal, board=board)
    ls = Lockstep(robot)
    t = time.perf_counter()
    try:
        run = run_robot(cfg, HardwareSettings(), cal, "lockstep", out_dir=out,
                        transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep,
                        echo=lambda _: None)
    finally:
        robot.close()
    wall = time.perf_counter() - t
    summary = read_manifest(run)["summary"]
    stats = robot.stats()
    result = {"wall_s": wall, "robot_s": robot.time, "walk_s": robot.time - robot.first_arm_s,
              "real_time_factor": robot.time / wall, "recall_steps": summary["recall_steps"],
              "first_turn_step": summary["first_turn_step"],
              "disarmed_confirmed": summary["disarmed_confirmed"],
              "collided": robot.body.robot.collided, "fell": robot.body.robot.fell}
    if "firmware" in stats:
        result["emulator_wall_s"] = stats["firmware"]["emulator_wall_s"]
        result["emulator_share"] = stats["firmware"]["emulator_wall_s"] / wall
        result["cycles"] = stats["firmware"]["cycles"]
    return result


def emulator_alone(elf: Path, harness: Path, seconds: float) -> dict:
    """The idle board: one `run` for all the cycles, and one `run` per 10 ms step."""
    cycles = round(seconds * F_CPU)
    out = {}
    for label, step in (("one_call", cycles), ("steps_10ms", F_CPU // 100)):
        emu = Emulator(harness, elf, None)
        try:
            t = time.perf_counter()
            at = 0
            while at < cycles:
                at = min(at + step, cycles)
                emu.run([f"run {at}"])
            wall = time.perf_counter() - t
        finally:
            emu.close()
        out[label] = {"wall_s": wall, "real_time_factor": seconds / wall}
    return out


def body_alone(cfg, cal, steps: int) -> dict:
    from hexgait.hardware.virtual.bodies import SimBody

    body = SimBody.from_config(cfg, cal, keep_motion=False)
    t = time.perf_counter()
    for _ in range(steps):
        body.step()
    wall = time.perf_counter() - t
    return {"steps": steps, "wall_s": wall, "real_time_factor": steps * body.dt / wall}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=None,
                        help="recalls (default: the config's, 120: the basic motion)")
    parser.add_argument("--build", type=Path, default=None,
                        help="make -C firmware BUILD=... output (default firmware/build)")
    parser.add_argument("--out", type=Path, default=Path("results") / "bench-firmware")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()

    elf, harness = firmware_files(*((args.build / "avr" / "hexgait_bridge.elf",
                                     args.build / "hexgait_sim") if args.build else ()))
    cfg = load_config()
    if args.steps is not None:
        cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
            update={"recall_steps": args.steps})})
    cal = load_calibration()
    load_before = loadavg()
    args.out.mkdir(parents=True, exist_ok=True)

    session(cfg, cal, args.out / "warm-up", None)  # numba, MuJoCo, page cache
    python = session(cfg, cal, args.out / "python-board", None)
    firmware = session(cfg, cal, args.out / "firmware-board",
                       FirmwareBoard.start(cal, elf, harness, args.out / "firmware-board"
                                           / "board"))
    emulator = emulator_alone(elf, harness, firmware["robot_s"])
    body = body_alone(cfg, cal, round(firmware["robot_s"] / 0.01))
    load_after = loadavg()

    results = {
        "recall_steps": firmware["recall_steps"], "threads": os.environ.get("HEXGAIT_THREADS"),
        "loadavg_before": load_before, "loadavg_after": load_after, "cpus": os.cpu_count(),
        "firmware_session": firmware, "python_session": python,
        "emulator_alone": emulator, "body_alone": body,
        "ratio_firmware_vs_python_wall": firmware["wall_s"] / python["wall_s"],
        "ratio_lockstep_steps_vs_one_call": (emulator["steps_10ms"]["wall_s"]
                                             / emulator["one_call"]["wall_s"]),
        "ratio_session_vs_emulator_plus_body": firmware["wall_s"] / (
            emulator["steps_10ms"]["wall_s"] + body["wall_s"]),
    }
    walk = firmware["walk_s"]
    print(f"basic motion, {firmware['recall_steps']} recalls ({walk:.1f} s from the first "
          f"ARM, {firmware['robot_s']:.1f} s of robot time); load average before "
          f"{load_before}, after {load_after} ({os.cpu_count()} cpus)\n")
    print(f"{'what':<58} {'wall s':>8} {'x real time':>11} {'ratio':>7}")
    rows = [("run-robot through the firmware ELF (lockstep)", firmware["wall_s"],
             firmware["real_time_factor"], 1.0),
            ("  of which waiting for the emulator", firmware["emulator_wall_s"],
             firmware["robot_s"] / firmware["emulator_wall_s"],
             firmware["emulator_wall_s"] / firmware["wall_s"]),
            ("run-robot through the Python board (baseline)", python["wall_s"],
             python["real_time_factor"], python["wall_s"] / firmware["wall_s"]),
            ("the emulator alone, 10 ms steps (idle board)", emulator["steps_10ms"]["wall_s"],
             emulator["steps_10ms"]["real_time_factor"],
             emulator["steps_10ms"]["wall_s"] / firmware["wall_s"]),
            ("the emulator alone, one call (idle board)", emulator["one_call"]["wall_s"],
             emulator["one_call"]["real_time_factor"],
             emulator["one_call"]["wall_s"] / firmware["wall_s"]),
            ("the MuJoCo body alone, 10 ms steps (standing)", body["wall_s"],
             body["real_time_factor"], body["wall_s"] / firmware["wall_s"])]
    for label, wall, rtf, ratio in rows:
        print(f"{label:<58} {wall:>8.2f} {rtf:>11.2f} {ratio:>7.2f}")
    print(f"\n(ratio = that line's wall time / the firmware session's; the firmware session "
          f"costs {results['ratio_firmware_vs_python_wall']:.1f}x the Python board's)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
