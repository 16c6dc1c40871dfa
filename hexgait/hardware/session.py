"""The `run-robot` session: handshake, arm, the gait loop, and disarm on every way out, with
the run folder it writes."""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.patterns import RobotState
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import Calibration, HardwareSettings, check_link_budget
from hexgait.hardware.link import (
    Link,
)
from hexgait.hardware.robot import HardwareRobot
from hexgait.names import JOINTS, LEGS


def start_angles(config: ExperimentConfig) -> np.ndarray | None:
    """The config's start pose (a stored pattern's current pose), or None for `home`."""
    from hexgait.gait.patterns import start_joint_angles

    return None if config.start.pose == "home" else start_joint_angles(config)


SENSOR_COLUMNS = ("t_s", "board_seq", "board_ms", "touch", "distance_adc", "distance_m",
                  "state", "flags", "last_rx_seq", "rx_errors")


def run_robot(config: ExperimentConfig, settings: HardwareSettings, calibration: Calibration,
              port: str, *, steps: int | None = None, dry_run: bool = False,
              out_dir: str | Path = "results", echo: Callable[[str], None] = print,
              transport: Any = None, clock: Callable[[], float] = time.monotonic,
              sleep: Callable[[float], None] = time.sleep) -> Path:
    """Handshake, arm, the gait loop for `steps` recalls, and disarm on every way out. Writes
    a run folder: manifest.json, frames.csv (every frame), sensors.csv (every report),
    trajectory.csv (every recall). `transport` replaces opening `port` (tests)."""
    from hexgait.gait.controller import StepRecord, run_loop
    from hexgait.gait.memory import GaitMemory
    from hexgait.gait.sensors import TouchFaults
    from hexgait.hardware.link import FrameLog, open_port
    from hexgait.runs import open_run
    from hexgait.study.episode import obstacle_gaits

    budget = check_link_budget(settings)
    steps = config.simulation.recall_steps if steps is None else steps
    memory = GaitMemory.from_config(config)
    # the first recall compiles or loads the numba kernels: not while the robot is armed
    memory.complete(RobotState(np.zeros(len(JOINTS)), np.zeros(len(LEGS), bool), 1.0))
    if transport is None:
        transport = open_port(port, settings.baud)  # fails before anything is written
    extra = {"port": port, "baud": settings.baud, "dry_run": dry_run, "steps": steps,
             "hardware": settings.model_dump(mode="json"), "calibration": calibration.as_dict(),
             "link_budget": asdict(budget) | {"to_board_load": budget.to_board_load,
                                              "to_pc_load": budget.to_pc_load}}
    started = clock()
    records: list[StepRecord] = []
    try:
        with open_run(out_dir, "run-robot", config, extra=extra) as run:
            log = FrameLog(run.path / "frames.csv", clock)
            link = Link(transport, clock, log)
            sensors_handle = (run.path / "sensors.csv").open("w", newline="")
            sensors = csv.writer(sensors_handle)
            sensors.writerow(SENSOR_COLUMNS)

            def on_report(t: float, frame: p.Frame, distance: float) -> None:
                r = frame.msg
                assert isinstance(r, p.Report)
                bits = "".join("1" if b else "0" for b in r.touch_states())
                sensors.writerow((f"{t:.6f}", frame.seq, r.board_ms, bits, r.distance_adc,
                                  f"{distance:.4f}", p.BoardState(r.state).name, r.flags,
                                  r.last_rx_seq, r.rx_errors))
                if frame.seq % 25 == 0:  # about every 0.5 s: an interrupted run keeps them
                    sensors_handle.flush()

            sensing = config.sensors.distance
            robot = HardwareRobot(link, calibration, settings, tuple(sensing.window_m),
                                  sensing.hold_s, dry_run, sleep, on_report)
            trajectory_handle = (run.path / "trajectory.csv").open("w", newline="")
            writer = csv.DictWriter(trajectory_handle, fieldnames=StepRecord.columns())
            writer.writeheader()

            def write_row(record: StepRecord) -> None:
                records.append(record)
                writer.writerow(asdict(record))
                trajectory_handle.flush()

            stopped: bool | None = None
            error: BaseException | None = None
            try:
                ack = robot.handshake()
                run.update(board={"protocol_version": ack.protocol_version,
                                  "firmware": f"{ack.firmware_major}.{ack.firmware_minor}",
                                  "calibration_crc": f"0x{ack.calibration_crc:04X}"})
                echo(f"connected to {port}: protocol {ack.protocol_version}, firmware "
                     f"{ack.firmware_major}.{ack.firmware_minor}"
                     + ("; dry run: not arming, nothing moves" if dry_run else ""))
                robot.arm()
                # from the safe stance to the config's start pose, then stand as the simulation does
                full_range = float(np.max(np.degrees(calibration.joint_limits_rad[1]
                                                     - calibration.joint_limits_rad[0])))
                robot.wait(full_range / calibration.servo_file.max_speed_deg_s)
                start = start_angles(config)
                if start is not None:
                    robot.move_to(start, config.simulation.settle_s)
                f = config.sensors.touch_faults
                faults = TouchFaults(f.reversed, f.interval_steps, f.legs)
                run_loop(robot, memory, steps, config.simulation.phase_s, faults,
                         np.random.default_rng([config.seed, 1]), on_step=write_row)
            except BaseException as exc:
                error = exc
                raise
            finally:
                stopped = robot.safe_stop()
                turning = obstacle_gaits(config)
                gaits = [r.gait in turning for r in records]
                switches = [k for k in range(1, len(gaits)) if gaits[k] and not gaits[k - 1]]
                first_turn = switches[0] if switches else None
                summary = {
                    "recall_steps": len(records), "wall_seconds": round(clock() - started, 3),
                    "first_turn_step": first_turn,
                    "link": link.stats.as_dict(), "decoder": link.decoder.stats.as_dict(),
                    "board_rx_errors": robot.report.rx_errors if robot.report else None,
                    "disarmed_confirmed": stopped, "ended_by": type(error).__name__ if error
                    else "completed", **robot.stats.summary()}
                run.update(summary=summary)
                link.close()
                sensors_handle.close()
                trajectory_handle.close()
                if error is not None and stopped is not None:
                    echo("disarmed to the safe stance: " + ("confirmed" if stopped else
                         "NOT confirmed (the board's watchdog moves it there on its own)"))
    finally:
        transport.close()  # once more, harmlessly, when the session got to close it
    echo(f"ran {len(records)} recalls in {summary['wall_seconds']:.1f} s on {port}; frames sent "
         f"{link.stats.tx_frames}, received {link.stats.rx_frames}, bad "
         f"{link.decoder.stats.bad}, lost {link.stats.frames_lost}")
    echo("turning gait: " + (f"first selected at recall {first_turn}" if first_turn is not None
                             else "never selected"))
    echo("dry run: nothing was armed" if stopped is None else "disarmed to the safe stance: "
         + ("confirmed" if stopped else "NOT confirmed (the board's watchdog holds it)"))
    echo(f"run folder: {run.path}")
    return run.path
