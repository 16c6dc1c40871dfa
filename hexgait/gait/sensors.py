"""Sensor models between the physics readouts and what the robot's software sees.

- Touch: the foot's contact force (N) -> on/off with a threshold and hysteresis.
- Distance: the Sharp GP2Y0A21YK infrared sensor (REFERENCE section 4): geometric range ->
  output voltage on the datasheet curve -> noise -> 10-bit ADC -> a new reading every 38 ms ->
  the distance the robot computes from the ADC value (power fit) -> the 10-80 cm window.
- Faults: the paper's reversed touch sensors (section 4.3), applied to the touch states.

All randomness comes from a `numpy.random.Generator` passed in by the caller (the task), so
the same seed gives the same readings."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from hexgait.config import FAULT_MODELS, SensorsConfig, TouchFaultConfig
from hexgait.names import LEGS

# Typical output of the GP2Y0A21YK (REFERENCE section 4, read off the datasheet curve).
# Below 10 cm the output rises to its peak near 8 cm and falls again under about 6.5 cm,
# so very near objects read as farther ones (the ambiguity the datasheet warns of). Beyond
# 80 cm the curve flattens towards the sensor's floor.
CURVE_CM = np.array([0.0, 3.0, 6.5, 8.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0,
                     100.0, 150.0])
CURVE_V = np.array([0.30, 1.60, 2.90, 3.20, 2.25, 1.30, 0.90, 0.75, 0.60, 0.50, 0.45, 0.40,
                    0.35, 0.30])
#: Least-squares power fit of the 10-80 cm table: d [cm] = FIT_A * V ** FIT_B.
FIT_A, FIT_B = 26.93, -1.197


def psd_voltage(range_m: float) -> float:
    """Noise-free output voltage for an object at `range_m` (inf or nan: nothing seen)."""
    if not np.isfinite(range_m) or range_m < 0:
        return float(CURVE_V[-1])
    return float(np.interp(range_m * 100.0, CURVE_CM, CURVE_V))


def psd_distance_from_adc(adc: int, vref: float = 5.0, window_m: tuple[float, float] = (0.10,
                                                                                         0.80)
                          ) -> float:
    """The distance (m) the robot computes from a raw 10-bit ADC value: the power fit, then the
    sensor's window: below it the reading is clamped to the near limit, beyond it inf."""
    volts = max(adc, 1) * vref / 1023.0
    distance = FIT_A * volts**FIT_B / 100.0
    near, far = window_m
    if distance > far:
        return float("inf")
    return max(distance, near)


@dataclass
class NearestHold:
    """The nearest finite distance of the last `hold_s` seconds (0: no hold). The single
    narrow beam loses an obstacle at its edge while the body is still in line with it; the
    robot's software holds the nearest recent reading (simulation and hardware alike)."""

    hold_s: float = 0.0
    _recent: list[tuple[float, float]] = field(default_factory=list, repr=False)

    def __call__(self, t: float, distance: float) -> float:
        if self.hold_s <= 0:
            return distance
        self._recent = [(tr, d) for tr, d in self._recent if t - tr < self.hold_s]
        if np.isfinite(distance):
            self._recent.append((t, distance))
        return min((d for _, d in self._recent), default=distance)


@dataclass
class DistanceSensor:
    """GP2Y0A21YK as the robot sees it. Call `read(t, range_m, rng)` at any rate; the sensor
    takes a new measurement every `period_s` and holds it in between."""

    noise_v: float = 0.02
    period_s: float = 0.038
    vref: float = 5.0
    window_m: tuple[float, float] = (0.10, 0.80)
    hold_s: float = 0.0
    _hold: NearestHold = field(init=False, repr=False)
    _next_sample_t: float = field(default=0.0, repr=False)
    _volts: float = field(default=0.0, repr=False)
    _have: bool = field(default=False, repr=False)

    def __post_init__(self) -> None:
        self._hold = NearestHold(self.hold_s)

    def measure_volts(self, range_m: float, rng: np.random.Generator) -> float:
        """One measurement: the sensor's output voltage, with its noise."""
        return psd_voltage(range_m) + self.noise_v * rng.standard_normal()

    def adc_of(self, volts: float) -> int:
        """The 10-bit ADC value of an output voltage (rounded, clipped to 0-1023)."""
        return int(np.clip(round(volts / self.vref * 1023.0), 0, 1023))

    def measure(self, range_m: float, rng: np.random.Generator) -> int:
        return self.adc_of(self.measure_volts(range_m, rng))

    def read_volts(self, t: float, range_m: float, rng: np.random.Generator) -> float:
        """The output voltage at time t (the board's ADC pin; the firmware-in-the-loop
        board puts it there)."""
        # A measurement is due at every multiple of the period; between them the output holds.
        if not self._have or t >= self._next_sample_t:
            self._volts = self.measure_volts(range_m, rng)
            self._have = True
            periods = np.floor(t / self.period_s) + 1
            self._next_sample_t = float(periods * self.period_s)
        return self._volts

    def read_adc(self, t: float, range_m: float, rng: np.random.Generator) -> int:
        return self.adc_of(self.read_volts(t, range_m, rng))

    def read(self, t: float, range_m: float, rng: np.random.Generator) -> float:
        """Distance (m) the robot computes at time t; inf when beyond the window. With
        `hold_s` > 0 it reports the nearest reading of the last `hold_s` seconds: the single
        narrow ray loses an obstacle as soon as it passes the obstacle's edge, while the
        robot's body is still in line with it."""
        distance = psd_distance_from_adc(self.read_adc(t, range_m, rng), self.vref,
                                         self.window_m)
        return self._hold(t, distance)


@dataclass
class TouchSwitch:
    """Contact force (N) -> touch state, on above `on_n`, off below `off_n`, else unchanged."""

    on_n: float = 0.5
    off_n: float = 0.2
    state: np.ndarray = field(default_factory=lambda: np.zeros(len(LEGS), dtype=bool))

    def __post_init__(self) -> None:
        if not np.all(np.asarray(self.off_n) < np.asarray(self.on_n)):
            raise ValueError(f"touch hysteresis: off_n ({self.off_n}) must be below on_n "
                             f"({self.on_n})")

    def update(self, forces_n: np.ndarray) -> np.ndarray:
        forces = np.asarray(forces_n, dtype=float)
        self.state = np.where(forces > self.on_n, True,
                              np.where(forces < self.off_n, False, self.state))
        return self.state.copy()


class Stream(IntEnum):
    """An episode's random streams, by the last word of their seed. Each quantity draws from
    its own, so adding faults or one more randomized quantity shifts no other draw."""

    NOISE = 0  # the distance sensor's noise
    FAULT = 1  # sensor faults (which legs; phases and distance faults in child streams)
    START = 2  # start position and heading jitter
    JOINTS = 3  # start joint-angle noise
    SERVO_SPEED = 4
    SERVO_GAIN = 5
    FRICTION = 6
    TOUCH_THRESHOLD = 7


def episode_rng(seed: int | tuple[int, ...], stream: int) -> np.random.Generator:
    """The generator of one of an episode's streams (`Stream`). The one home of this seeding,
    for simulation, batches and the real robot alike."""
    words = (seed,) if isinstance(seed, int) else tuple(seed)
    return np.random.default_rng([*words, int(stream)])


# -- sensor faults -------------------------------------------------------------------------------

@dataclass(frozen=True)
class TouchFaults:
    """Touch-sensor faults (paper section 4.3) of `reversed` sensors, timed by `model` with
    period `interval_steps` = n (docs/experiments.md):

    - periodic: reversed at every n-th recall, from a phase drawn per episode;
    - random: reversed at each recall with probability 1/n;
    - burst: reversed for n consecutive recalls, then n clean (phase drawn per episode);
    - stuck: the sensors hold their last reading from before they stuck (the previous
      recall's), for n recalls, then n free (phase drawn per episode).

    Which sensors: `legs` when given (fixed), otherwise drawn at random at each faulty recall
    (for `stuck`, at the start of each stuck period). The fields are named as in the config's
    `sensors.touch_faults`."""

    reversed: int = 0
    interval_steps: int = 1
    legs: tuple[str, ...] | None = None
    model: str = "periodic"

    def __post_init__(self) -> None:
        if not 0 <= self.reversed <= len(LEGS):
            raise ValueError(f"touch faults: reversed must be 0..{len(LEGS)}, "
                             f"got {self.reversed}")
        if self.interval_steps < 1:
            raise ValueError(f"touch faults: interval_steps must be >= 1, "
                             f"got {self.interval_steps}")
        if self.legs is not None and len(self.legs) != self.reversed:
            raise ValueError(f"touch faults: {len(self.legs)} fixed legs given for reversed "
                             f"{self.reversed}")
        if self.model not in FAULT_MODELS:
            raise ValueError(f"touch faults: model must be one of {', '.join(FAULT_MODELS)}, "
                             f"got {self.model!r}")

    @classmethod
    def from_config(cls, faults: TouchFaultConfig) -> TouchFaults:
        """The faults of a config's `sensors.touch_faults`."""
        return cls(faults.reversed, faults.interval_steps, faults.legs, faults.model)


@dataclass(frozen=True)
class DistanceFaults:
    """Distance-sensor faults per recall: the reading lost (nothing in range, inf) with
    probability `dropout_rate`, or a spurious near reading `spurious_m` with probability
    `spurious_rate`."""

    dropout_rate: float = 0.0
    spurious_rate: float = 0.0
    spurious_m: float = 0.15

    def __post_init__(self) -> None:
        for name in ("dropout_rate", "spurious_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"distance faults: {name} must be in [0, 1], "
                                 f"got {getattr(self, name)}")

    @property
    def active(self) -> bool:
        return self.dropout_rate > 0 or self.spurious_rate > 0


@dataclass(frozen=True)
class SensorFaults:
    """All of a run's sensor faults; `start(rng)` makes the process of one episode."""

    touch: TouchFaults = field(default_factory=TouchFaults)
    distance: DistanceFaults = field(default_factory=DistanceFaults)

    @classmethod
    def from_config(cls, sensors: SensorsConfig) -> SensorFaults:
        d = sensors.distance_faults
        return cls(TouchFaults.from_config(sensors.touch_faults),
                   DistanceFaults(d.dropout_rate, d.spurious_rate, d.spurious_m))

    @classmethod
    def of(cls, faults: SensorFaults | TouchFaults) -> SensorFaults:
        return faults if isinstance(faults, SensorFaults) else cls(touch=faults)

    def start(self, rng: np.random.Generator) -> FaultProcess:
        return FaultProcess(self, rng)


class FaultProcess:
    """The sensor faults of one episode as they unfold: the model's phase and stuck state, and
    the episode's fault stream. Leg draws come from the stream itself (so `periodic` with
    n = 1 draws exactly as before phases existed); the phase and the distance faults from
    child streams of it, so they shift no leg draw."""

    def __init__(self, faults: SensorFaults, rng: np.random.Generator) -> None:
        self.faults = faults
        self.rng = rng
        phase_rng, self.distance_rng = rng.spawn(2)
        touch = faults.touch
        n = touch.interval_steps
        self.phase = int(phase_rng.integers(n)) if touch.model != "random" and n > 1 else 0
        self._fixed = (None if touch.legs is None
                       else np.isin(np.arange(len(LEGS)), [LEGS.index(g) for g in touch.legs]))
        self._stuck: tuple[np.ndarray, np.ndarray] | None = None  # (mask, held readings)
        self._last: np.ndarray | None = None  # the previous recall's true touch states

    def _faulty(self, step: int) -> bool:
        touch = self.faults.touch
        n, k = touch.interval_steps, step + self.phase
        if touch.model == "periodic":
            return k % n == 0
        if touch.model == "random":
            return n == 1 or bool(self.rng.random() < 1.0 / n)
        return (k // n) % 2 == 0  # burst, stuck: n on, n off

    def _legs(self) -> np.ndarray:
        if self._fixed is not None:
            return self._fixed.copy()
        mask = np.zeros(len(LEGS), dtype=bool)
        mask[self.rng.choice(len(LEGS), size=self.faults.touch.reversed, replace=False)] = True
        return mask

    def touch(self, step: int, touch: np.ndarray) -> np.ndarray:
        """The touch states (L1..R3) the memory sees at recall `step` (0-based)."""
        touch = np.asarray(touch, dtype=bool)
        faults = self.faults.touch
        if faults.reversed == 0:
            return touch.copy()
        faulty = self._faulty(step)
        if faults.model == "stuck":
            last, self._last = self._last, touch.copy()
            if not faulty:
                self._stuck = None
                return touch.copy()
            if self._stuck is None:
                mask = self._legs()
                self._stuck = (mask, (touch if last is None else last)[mask].copy())
            seen = touch.copy()
            seen[self._stuck[0]] = self._stuck[1]
            return seen
        return np.logical_xor(touch, self._legs()) if faulty else touch.copy()

    def distance(self, distance_m: float) -> float:
        """The distance (m) the memory sees."""
        d = self.faults.distance
        if not d.active:
            return distance_m
        u = float(self.distance_rng.random())
        if u < d.dropout_rate:
            return float("inf")
        if u < d.dropout_rate + d.spurious_rate:
            return d.spurious_m
        return distance_m
