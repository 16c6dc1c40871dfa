"""The `run-robot` session, in the pieces it is made of: connect (handshake), stand up (arm,
then move to the config's start pose), walk (the controller loop), and stop (disarm to the
safe stance) on every way out; `SessionFiles` are the run folder's logs as they grow."""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from hexgait.columns import check_columns
from hexgait.config import ExperimentConfig, GaitConfig, SensorsConfig
from hexgait.gait.baselines import build_controller
from hexgait.gait.controller import GaitController, StepRecord, run_loop
from hexgait.gait.patterns import RobotState, start_joint_angles
from hexgait.gait.records import RecordFiles
from hexgait.gait.sensors import SensorFaults, Stream, episode_rng
from hexgait.gait.switching import gait_switches
from hexgait.gait.teaching import record_lessons
from hexgait.hardware import protocol as p
from hexgait.hardware.calibration import Calibration, HardwareSettings, check_link_budget
from hexgait.hardware.link import DisarmNotConfirmed, FrameLog, Link, open_port
from hexgait.hardware.robot import HardwareRobot
from hexgait.names import JOINTS, LEGS
from hexgait.runs import FAILED, Run, create_exclusive, open_run

SENSOR_COLUMNS = ("t_s", "board_seq", "board_ms", "touch", "distance_adc", "distance_m",
                  "state", "flags", "last_rx_seq", "rx_errors")


def start_angles(memory: GaitController, pose: str, gaits: Sequence[GaitConfig]
                 ) -> np.ndarray | None:
    """The joint angles of start pose `pose` (a stored pattern of the gait table `gaits`,
    in the controller's codec), or None for `home`."""
    return None if pose == "home" else start_joint_angles(pose, gaits, memory.codec)


def warm_memory(memory: GaitController) -> GaitController:
    """The controller (the config's `controller.kind`) with one completion done: the memory's
    first recall compiles or loads the numba kernels, which must not happen while the robot
    is armed. The loop resets the controller before it walks."""
    memory.reset(1)
    memory.complete(RobotState(np.zeros(len(JOINTS)), np.zeros(len(LEGS), bool), 1.0))
    return memory


@dataclass
class SessionFiles:
    """sensors.csv (every report), trajectory.csv and joints.csv (every recall:
    `gait.records.RecordFiles`) of a run folder, flushed as they grow so that an interrupted
    run keeps them."""

    folder: Path
    _sensors: IO[str] = field(init=False)
    _recalls: RecordFiles = field(init=False)

    def __post_init__(self) -> None:
        self._sensors = create_exclusive(self.folder / "sensors.csv")
        self._sensor_rows = csv.writer(self._sensors)
        check_columns(SENSOR_COLUMNS, "sensors.csv")
        self._sensor_rows.writerow(SENSOR_COLUMNS)
        self._recalls = RecordFiles(self.folder)

    @property
    def records(self) -> list[StepRecord]:
        return self._recalls.records

    def on_report(self, t: float, frame: p.Frame, distance: float) -> None:
        r = frame.msg
        assert isinstance(r, p.Report)
        bits = "".join("1" if b else "0" for b in r.touch_states())
        self._sensor_rows.writerow((f"{t:.6f}", frame.seq, r.board_ms, bits, r.distance_adc,
                                    f"{distance:.4f}", p.BoardState(r.state).name, r.flags,
                                    r.last_rx_seq, r.rx_errors))
        if frame.seq % 25 == 0:  # about every 0.5 s
            self._sensors.flush()

    def on_step(self, record: StepRecord) -> None:
        self._recalls.write(record)

    def close(self) -> None:
        self._sensors.close()
        self._recalls.close()


def connect(robot: HardwareRobot, run: Run, port: str, dry_run: bool,
            echo: Callable[[str], None]) -> p.HelloAck:
    """The handshake; the board's identity goes into the manifest."""
    ack = robot.handshake()
    run.update(board={"protocol_version": ack.protocol_version,
                      "firmware": f"{ack.firmware_major}.{ack.firmware_minor}",
                      "calibration_crc": f"0x{ack.calibration_crc:04X}"})
    echo(f"connected to {port}: protocol {ack.protocol_version}, firmware "
         f"{ack.firmware_major}.{ack.firmware_minor}"
         + ("; dry run: not arming, nothing moves" if dry_run else ""))
    return ack


def stand_up(robot: HardwareRobot, calibration: Calibration, start: np.ndarray | None,
             settle_s: float) -> None:
    """Arm, let the servos reach the safe stance (the time a full-range move takes), then move
    to the start pose (`start_angles`; None: stay) in `settle_s` (simulation.settle_s) and
    stand as the simulation does."""
    robot.arm()
    lo, hi = calibration.joint_limits_rad
    full_range_deg = float(np.max(np.degrees(hi - lo)))
    robot.wait(full_range_deg / calibration.servo_file.max_speed_deg_s)
    if start is not None:
        robot.move_to(start, settle_s)


def walk(robot: HardwareRobot, memory: GaitController, steps: int, phase_s: float,
         sensors: SensorsConfig, seed: int, on_step: Callable[[StepRecord], None]) -> None:
    """The controller loop, `phase_s` a recall, with the sensor faults (touch and distance)
    of the config's `sensors` from the fault stream of its `seed`, as in simulation."""
    run_loop(robot, memory, steps, phase_s, SensorFaults.from_config(sensors),
             episode_rng(seed, Stream.FAULT), on_step=on_step)


def session_summary(turning: frozenset[str], robot: HardwareRobot, link: Link,
                    records: list[StepRecord], wall_s: float, stopped: bool | None,
                    error: BaseException | None) -> dict[str, Any]:
    """The manifest's summary; `turning`: the controller's turning gaits."""
    switches = gait_switches([r.gait for r in records], turning)
    return {"recall_steps": len(records), "wall_seconds": round(wall_s, 3),
            "first_turn_step": switches.first,
            "link": link.stats.as_dict(), "decoder": link.decoder.stats.as_dict(),
            "board_rx_errors": robot.report.rx_errors if robot.report else None,
            "disarmed_confirmed": stopped,
            "ended_by": type(error).__name__ if error else "completed",
            **robot.stats.summary()}


def run_robot(config: ExperimentConfig, settings: HardwareSettings, calibration: Calibration,
              port: str, *, steps: int | None = None, dry_run: bool = False,
              out_dir: str | Path = "results", echo: Callable[[str], None] = print,
              warn: Callable[[str], None] | None = None, transport: Any = None,
              clock: Callable[[], float] = time.monotonic,
              sleep: Callable[[float], None] = time.sleep,
              figures: Callable[[Path, list[StepRecord], frozenset[str]], Any] | None = None
              ) -> Path:
    """Handshake, arm, the gait loop for `steps` recalls, and disarm on every way out. Writes
    a run folder: manifest.json, frames.csv (every frame), sensors.csv (every report),
    trajectory.csv (every recall). `transport` replaces opening `port` (tests); `warn`
    (default: `echo`) gets one-line warnings (sensor data older than its bound). `figures`
    (the CLI's: the gait diagram and similarity of `hexgait.study.views.plots`) draws the run's
    figures into the folder from its recalls and the controller's turning gaits before the
    folder is sealed, however the session ended. The config's parts are cut here, once.

    A session that ends without a confirmed disarm raises DisarmNotConfirmed (after the
    summary is written), so the run folder says FAILED and the command exits non-zero."""
    budget = check_link_budget(settings)
    steps = config.simulation.recall_steps if steps is None else steps
    memory = warm_memory(build_controller(config))
    start = start_angles(memory, config.start.pose, config.gaits)
    if transport is None:
        transport = open_port(port, settings.baud)  # fails before anything is written
    extra = {"port": port, "baud": settings.baud, "dry_run": dry_run, "steps": steps,
             "hardware": settings.model_dump(mode="json"), "calibration": calibration.as_dict(),
             "link_budget": asdict(budget) | {"to_board_load": budget.to_board_load,
                                              "to_pc_load": budget.to_pc_load}}
    started = clock()
    try:
        with open_run(out_dir, "run-robot", config, extra=extra) as run:
            link = Link(transport, clock, FrameLog(run.path / "frames.csv", clock))
            files = SessionFiles(run.path)
            sensing = config.sensors.distance
            robot = HardwareRobot(link, calibration, settings, tuple(sensing.window_m),
                                  sensing.hold_s, dry_run, sleep, files.on_report,
                                  warn or echo)
            error: BaseException | None = None
            try:
                connect(robot, run, port, dry_run, echo)
                stand_up(robot, calibration, start, config.simulation.settle_s)
                walk(robot, memory, steps, config.simulation.phase_s, config.sensors,
                     config.seed, files.on_step)
            except BaseException as exc:
                error = exc
                raise
            finally:
                stopped = robot.safe_stop()
                summary = session_summary(memory.turning, robot, link, files.records,
                                          clock() - started, stopped, error)
                if stopped is False:  # however the session ended: never a success
                    summary["ended_by"] = (summary["ended_by"] if error is not None
                                           else "DisarmNotConfirmed")
                    run.update(status=FAILED, disarm="NOT confirmed")
                run.update(summary=summary)
                link.close()
                files.close()
                learning = record_lessons(memory, run.path)
                if learning is not None:
                    run.update(online_learning=learning)
                if figures is not None and files.records:
                    figures(run.path, files.records, memory.turning)
                if error is not None and stopped is not None:
                    echo("disarmed to the safe stance: " + ("confirmed" if stopped else
                         "NOT confirmed (the board's watchdog moves it there on its own)"))
                if error is None:
                    _echo_result(echo, summary, files, link, port, stopped, run.path)
                if error is None and stopped is False:
                    raise DisarmNotConfirmed(
                        f"the disarm was NOT confirmed: no report said SAFE_STANCE after "
                        f"{robot.stats.disarm_tries} DISARM tries ({settings.disarm_timeout_s:g}"
                        f" s each); the board's watchdog moves the robot to the safe stance "
                        f"within {settings.watchdog_ms} ms; check it before walking again "
                        f"(run recorded FAILED: {run.path})")
    finally:
        transport.close()  # once more, harmlessly, when the session got to close it
    return run.path


def _echo_result(echo: Callable[[str], None], summary: dict[str, Any], files: SessionFiles,
                 link: Link, port: str, stopped: bool | None, path: Path) -> None:
    first_turn = summary["first_turn_step"]
    echo(f"ran {len(files.records)} recalls in {summary['wall_seconds']:.1f} s on {port}; "
         f"frames sent {link.stats.tx_frames}, received {link.stats.rx_frames}, bad "
         f"{link.decoder.stats.bad}, lost {link.stats.frames_lost}")
    echo("turning gait: " + (f"first selected at recall {first_turn}" if first_turn is not None
                             else "never selected"))
    if summary.get("data_age_median_ms") is not None:
        echo(f"sensor data age at the recalls: median {summary['data_age_median_ms']:.1f} ms, "
             f"max {summary['data_age_max_ms']:.1f} ms (bound {summary['data_age_bound_ms']:.0f}"
             f" ms, over it {summary['data_age_over_bound']} times)")
    echo("dry run: nothing was armed" if stopped is None else "disarmed to the safe stance: "
         + ("confirmed" if stopped else "NOT confirmed (the board's watchdog holds it)"))
    echo(f"run folder: {path}")
