"""The real robot on the PC side: link settings, servo and distance calibration (YAML, errors
in the style of hexgait.config), the firmware's generated C header, the `HardwareRobot` that
plugs into the controller loop, and the `run-robot` session around it.

Safety on this side (docs/protocol.md, "Safety"): every command is clamped to the joint
limits, joint speed is limited, the robot is armed only after a handshake, and it is
disarmed to the safe stance on every way out (end, Ctrl-C, error, link loss) by try/finally.
The firmware enforces its own pulse limits and watchdog as well."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from hexgait.config import FrozenModel
from hexgait.hardware import protocol as p
from hexgait.hardware.link import (
    LinkError,
)
from hexgait.names import JOINTS, LEGS, LegName
from hexgait.reading import ConfigError, read_yaml_mapping, validate_model

CALIBRATION_FILES = ("servos.yaml", "distance.yaml", "board.yaml")


def default_calibration_dir() -> Path:
    """The shipped calibration: inside an installed package, or the checkout's
    configs/calibration."""
    from importlib import resources

    packaged = Path(str(resources.files("hexgait").joinpath("calibration")))
    if (packaged / "servos.yaml").is_file():
        return packaged
    return Path(__file__).resolve().parents[2] / "configs" / "calibration"


# -- settings and calibration models ------------------------------------------------------------


class HardwareSettings(FrozenModel):
    """Link and timing settings of `run-robot` (configs/calibration/hardware.yaml)."""

    port: str | None = None
    baud: Annotated[int, Field(ge=1200, le=1_000_000)] = 57600
    pose_rate_hz: Annotated[float, Field(ge=1.0, le=200.0)] = 50.0
    report_period_ms: Annotated[int, Field(ge=p.REPORT_PERIOD_MIN_MS,
                                           le=p.REPORT_PERIOD_MAX_MS)] = 20
    # the ARM's watchdog: the safe stance on the board's pins within this long of the last
    # valid frame; the servos settle in servos.yaml's settle_ms after it: 230 + 120 = 350 ms
    # to the body at rest (docs/hardware.md section 8)
    watchdog_ms: Annotated[int, Field(ge=p.WATCHDOG_MIN_MS, le=p.WATCHDOG_MAX_MS)] = 230
    link_timeout_s: Annotated[float, Field(ge=0.05, le=10.0)] = 0.5
    handshake_timeout_s: Annotated[float, Field(ge=0.05, le=10.0)] = 0.25  # per try
    handshake_tries: Annotated[int, Field(ge=1, le=20)] = 8
    arm_timeout_s: Annotated[float, Field(ge=0.05, le=10.0)] = 0.3  # per try
    arm_tries: Annotated[int, Field(ge=1, le=20)] = 8
    disarm_timeout_s: Annotated[float, Field(ge=0.02, le=10.0)] = 0.1  # per try
    disarm_tries: Annotated[int, Field(ge=1, le=20)] = 8
    data_age_margin_ms: Annotated[int, Field(ge=0, le=1000)] = 30
    max_link_load: Annotated[float, Field(gt=0.0, le=1.0)] = 0.6
    calibration_dir: str | None = None

    @property
    def data_age_bound_s(self) -> float:
        """Sensor data older than this at a decision gets a warning: two report periods (one
        report lost) plus `data_age_margin_ms` for the radio and the UARTs."""
        return (2 * self.report_period_ms + self.data_age_margin_ms) / 1000.0


class ServoCalibration(FrozenModel):
    pin: Annotated[int, Field(ge=0, le=69)]
    neutral_us: Annotated[int, Field(ge=p.PULSE_MIN_US, le=p.PULSE_MAX_US)]
    direction: Literal[1, -1]
    us_per_deg: Annotated[float, Field(gt=1.0, le=50.0)]
    min_us: Annotated[int, Field(ge=p.PULSE_MIN_US, le=p.PULSE_MAX_US)]
    max_us: Annotated[int, Field(ge=p.PULSE_MIN_US, le=p.PULSE_MAX_US)]
    min_deg: Annotated[float, Field(ge=-180.0, le=180.0)]
    max_deg: Annotated[float, Field(ge=-180.0, le=180.0)]
    safe_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0


class ServoFile(FrozenModel):
    period_us: Annotated[int, Field(ge=8000, le=30000)] = 20000
    max_speed_deg_s: Annotated[float, Field(gt=0.0, le=2000.0)] = 428.0
    # from the last pulse change to the joint within 2 deg of it: the watchdog's deadline
    # (watchdog_ms) is for the body, so the firmware trips this much earlier as well
    settle_ms: Annotated[int, Field(ge=0, le=1000)] = 120
    servos: dict[str, ServoCalibration]


class DistanceFile(FrozenModel):
    vref_v: Annotated[float, Field(gt=0.0, le=5.5)] = 5.0
    table: tuple[tuple[Annotated[int, Field(ge=0, le=p.ADC_MAX)],
                       Annotated[float, Field(gt=0.0, le=1000.0)]], ...]


class BoardFile(FrozenModel):
    link_uart: Annotated[int, Field(ge=0, le=3)] = 1
    touch_active_low: bool = True
    touch_pins: dict[LegName, Annotated[int, Field(ge=0, le=69)]]
    distance_adc_pin: Annotated[int, Field(ge=0, le=15)] = 0


#: Arduino Mega pins taken by each hardware UART (RX, TX).
UART_PINS = {0: (0, 1), 1: (19, 18), 2: (17, 16), 3: (15, 14)}
MEGA_ANALOG_BASE = 54  # A0 as a digital pin


@dataclass(frozen=True)
class Calibration:
    """Servo, distance and wiring calibration, with the arrays in `names.JOINTS` order."""

    servo_file: ServoFile
    distance_file: DistanceFile
    board: BoardFile
    source: str = "<given>"
    neutral_us: np.ndarray = field(init=False, repr=False)
    direction: np.ndarray = field(init=False, repr=False)
    us_per_deg: np.ndarray = field(init=False, repr=False)
    pins: np.ndarray = field(init=False, repr=False)
    pulse_limits_us: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    joint_limits_rad: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    safe_angles_rad: np.ndarray = field(init=False, repr=False)
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        rows = [self.servo_file.servos[j] for j in JOINTS]

        def column(name: str, dtype: type = float) -> np.ndarray:
            values = np.array([getattr(r, name) for r in rows], dtype=dtype)
            values.flags.writeable = False
            return values

        for name, value in (
            ("neutral_us", column("neutral_us")), ("direction", column("direction")),
            ("us_per_deg", column("us_per_deg")), ("pins", column("pin", int)),
            ("pulse_limits_us", (column("min_us", int), column("max_us", int))),
            ("joint_limits_rad", (np.radians(column("min_deg")), np.radians(column("max_deg")))),
            ("safe_angles_rad", np.radians(column("safe_deg"))),
            ("_table", np.array(self.distance_file.table, dtype=float)),
        ):
            object.__setattr__(self, name, value)

    # servo mapping -----------------------------------------------------------------------------
    @property
    def max_speed_rad_s(self) -> float:
        return math.radians(self.servo_file.max_speed_deg_s)

    @property
    def slew_us_per_period(self) -> int:
        """The most a pulse may change in one servo period: the fastest-moving servo's
        microseconds per degree times the speed limit. The firmware (its header), the virtual
        board and nothing else use it, so they slew alike."""
        sf = self.servo_file
        return max(1, round(float(np.max(self.us_per_deg)) * sf.max_speed_deg_s
                            * sf.period_us / 1e6))

    @property
    def safe_pulses_us(self) -> np.ndarray:
        return self.pulses_us(self.safe_angles_rad)

    def clamp_angles(self, angles_rad: np.ndarray) -> tuple[np.ndarray, int]:
        """Angles clamped to the joint limits, and how many were outside them."""
        lo, hi = self.joint_limits_rad
        angles = np.asarray(angles_rad, dtype=float)
        clamped = np.clip(angles, lo, hi)
        return clamped, int(np.count_nonzero(np.abs(clamped - angles) > 1e-12))

    def pulses_us(self, angles_rad: np.ndarray) -> np.ndarray:
        """Pulse widths (us, int) of joint angles, clamped to the pulse limits."""
        deg = np.degrees(np.asarray(angles_rad, dtype=float))
        raw = self.neutral_us + self.direction * self.us_per_deg * deg
        lo, hi = self.pulse_limits_us
        return np.clip(np.rint(raw), lo, hi).astype(int)

    def angles_rad(self, pulses_us: np.ndarray) -> np.ndarray:
        """Joint angles of pulse widths: the inverse mapping (the virtual robot uses it)."""
        pulses = np.asarray(pulses_us, dtype=float)
        return np.radians((pulses - self.neutral_us) / (self.direction * self.us_per_deg))

    # distance ----------------------------------------------------------------------------------
    def distance_m(self, adc: int, window_m: tuple[float, float] = (0.10, 0.80)) -> float:
        """Distance (m) from a raw ADC value: the table, then the window as in simulation
        (hexgait.gait.sensors.psd_distance_from_adc): beyond it inf, nearer the near limit."""
        adcs, cm = self._table[:, 0], self._table[:, 1]
        if adc < adcs[0]:
            return float("inf")
        distance = float(np.interp(adc, adcs, cm)) / 100.0
        near, far = window_m
        if distance > far:
            return float("inf")
        return max(distance, near)

    # the board's table -------------------------------------------------------------------------
    def board_table(self) -> bytes:
        """The servo table the firmware is built with, as hashed for HELLO_ACK: per channel
        pin u8, min_us u16, max_us u16, safe_us u16, little-endian, channels in JOINTS order."""
        import struct

        lo, hi = self.pulse_limits_us
        safe = self.safe_pulses_us
        return b"".join(struct.pack("<BHHH", int(self.pins[i]), int(lo[i]), int(hi[i]),
                                    int(safe[i])) for i in range(len(JOINTS)))

    @property
    def crc(self) -> int:
        return p.crc16_xmodem(self.board_table())

    def as_dict(self) -> dict[str, Any]:
        return {"source": self.source, "servos": self.servo_file.model_dump(mode="json"),
                "distance": self.distance_file.model_dump(mode="json"),
                "board": self.board.model_dump(mode="json"), "crc": f"0x{self.crc:04X}"}


# -- loading, with errors naming the file and the dotted key ------------------------------------


def load_hardware_settings(path: str | Path | None = None) -> HardwareSettings:
    """Settings from a YAML file (every key optional); no path: the defaults."""
    if path is None:
        return HardwareSettings()
    settings, problems = validate_model(HardwareSettings, read_yaml_mapping(Path(path)), str(path))
    if problems:
        raise ConfigError(problems)
    return settings


def load_calibration(directory: str | Path | None = None) -> Calibration:
    """servos.yaml, distance.yaml and board.yaml from `directory` (default: the checkout's
    configs/calibration); every problem of the three files at once."""
    folder = Path(directory) if directory is not None else default_calibration_dir()
    if not folder.is_dir():
        raise ConfigError([f"{folder}: calibration folder not found (it holds "
                           f"{', '.join(CALIBRATION_FILES)}; give it with --calibration DIR)"])
    problems: list[str] = []
    parsed: dict[str, Any] = {}
    for name, model in zip(CALIBRATION_FILES, (ServoFile, DistanceFile, BoardFile),
                           strict=True):
        path = folder / name
        try:
            value, found = validate_model(model, read_yaml_mapping(path), str(path))
        except ConfigError as exc:
            value, found = None, exc.problems
        parsed[name] = value
        problems += found
    servos, distance, board = (parsed[n] for n in CALIBRATION_FILES)
    if servos is not None:
        problems += [f"{folder / 'servos.yaml'}: {k}: {m}" for k, m in _servo_problems(servos)]
    if distance is not None:
        problems += [f"{folder / 'distance.yaml'}: {k}: {m}"
                     for k, m in _distance_problems(distance)]
    if servos is not None and board is not None:
        problems += [f"{folder / 'board.yaml'}: {k}: {m}"
                     for k, m in _pin_problems(servos, board)]
    if problems:
        raise ConfigError(problems)
    return Calibration(servos, distance, board, str(folder))


def _servo_problems(servos: ServoFile) -> list[tuple[str, str]]:
    out = []
    missing = [j for j in JOINTS if j not in servos.servos]
    if missing:
        out.append(("servos", f"missing joints {missing}; every one of {list(JOINTS)} needs "
                              "an entry"))
    for name in servos.servos:
        if name not in JOINTS:
            out.append((f"servos.{name}", f"unknown joint; allowed: {', '.join(JOINTS)}"))
    for name, s in servos.servos.items():
        key = f"servos.{name}"
        if s.min_us >= s.max_us:
            out.append((f"{key}.min_us", f"must be below max_us = {s.max_us}, got {s.min_us}"))
        if not s.min_us <= s.neutral_us <= s.max_us:
            out.append((f"{key}.neutral_us", f"must lie in [min_us, max_us] = "
                                             f"[{s.min_us}, {s.max_us}], got {s.neutral_us}"))
        if s.min_deg >= s.max_deg:
            out.append((f"{key}.min_deg", f"must be below max_deg = {s.max_deg:g}, "
                                          f"got {s.min_deg:g}"))
            continue
        if not s.min_deg <= s.safe_deg <= s.max_deg:
            out.append((f"{key}.safe_deg", f"must lie in the joint limits [{s.min_deg:g}, "
                                           f"{s.max_deg:g}], got {s.safe_deg:g}"))
        for limit in ("min_deg", "max_deg"):
            pulse = s.neutral_us + s.direction * s.us_per_deg * getattr(s, limit)
            if not s.min_us - 0.5 <= pulse <= s.max_us + 0.5:
                out.append((f"{key}.{limit}", f"{getattr(s, limit):g} deg maps to {pulse:.0f} "
                                              f"us, outside the pulse limits [{s.min_us}, "
                                              f"{s.max_us}]: the firmware would stop the "
                                              "joint short of it"))
    return out


def _distance_problems(distance: DistanceFile) -> list[tuple[str, str]]:
    out = []
    rows = distance.table
    if len(rows) < 2:
        out.append(("table", f"needs at least 2 rows [adc, cm], got {len(rows)}"))
    for i in range(1, len(rows)):
        if rows[i][0] <= rows[i - 1][0]:
            out.append((f"table[{i}]", f"adc values must rise row by row, got {rows[i][0]} "
                                       f"after {rows[i - 1][0]}"))
        if rows[i][1] >= rows[i - 1][1]:
            out.append((f"table[{i}]", f"distances must fall as the adc rises, got "
                                       f"{rows[i][1]:g} cm after {rows[i - 1][1]:g} cm"))
    return out


def _pin_problems(servos: ServoFile, board: BoardFile) -> list[tuple[str, str]]:
    out = []
    missing = [leg for leg in LEGS if leg not in board.touch_pins]
    if missing:
        out.append(("touch_pins", f"missing legs {missing}; all of {list(LEGS)} need a pin"))
    used = {pin: f"Serial{board.link_uart}" for pin in UART_PINS[board.link_uart]}
    analog = board.distance_adc_pin
    used[MEGA_ANALOG_BASE + analog] = f"the distance sensor (A{analog})"
    pins = [(f"servos.{n}.pin", n, s.pin) for n, s in servos.servos.items()]
    pins += [(f"touch_pins.{leg}", f"{leg} touch", pin) for leg, pin in board.touch_pins.items()]
    for key, what, pin in pins:
        if pin in used:
            out.append((key, f"pin {pin} is already used by {used[pin]}"))
        else:
            used[pin] = what
    return out


# -- link budget --------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinkBudget:
    """Bytes per second each way at the configured rates, against what the UART carries
    (8N1: 10 bits a byte). The XBee's own radio rate (250 kbit/s) is not the limit."""

    baud: int
    uart_bytes_s: float
    to_board_bytes_s: float
    to_pc_bytes_s: float
    pose_frame_ms: float  # time one POSE frame takes on the UART
    report_frame_ms: float

    @property
    def to_board_load(self) -> float:
        return self.to_board_bytes_s / self.uart_bytes_s

    @property
    def to_pc_load(self) -> float:
        return self.to_pc_bytes_s / self.uart_bytes_s


def link_budget(baud: int, pose_rate_hz: float, report_period_ms: int) -> LinkBudget:
    uart = baud / 10.0
    pose = p.wire_size(p.MsgType.POSE)
    report = p.wire_size(p.MsgType.REPORT)
    return LinkBudget(baud, uart, pose * pose_rate_hz, report * 1000.0 / report_period_ms,
                      1000.0 * pose / uart, 1000.0 * report / uart)


def check_link_budget(settings: HardwareSettings) -> LinkBudget:
    budget = link_budget(settings.baud, settings.pose_rate_hz, settings.report_period_ms)
    worst = max(budget.to_board_load, budget.to_pc_load)
    if worst > settings.max_link_load:
        raise LinkError(f"at {settings.baud} baud the frames need {worst:.0%} of the link "
                        f"(limit {settings.max_link_load:.0%}): raise the baud or lower "
                        "pose_rate_hz / raise report_period_ms")
    return budget


