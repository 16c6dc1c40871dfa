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

import numpy as np

from hexgait.config import TouchFaultConfig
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
    _adc: int = field(default=0, repr=False)
    _have: bool = field(default=False, repr=False)

    def __post_init__(self) -> None:
        self._hold = NearestHold(self.hold_s)

    def measure(self, range_m: float, rng: np.random.Generator) -> int:
        volts = psd_voltage(range_m) + self.noise_v * rng.standard_normal()
        return int(np.clip(round(volts / self.vref * 1023.0), 0, 1023))

    def read_adc(self, t: float, range_m: float, rng: np.random.Generator) -> int:
        # A measurement is due at every multiple of the period; between them the output holds.
        if not self._have or t >= self._next_sample_t:
            self._adc = self.measure(range_m, rng)
            self._have = True
            periods = np.floor(t / self.period_s) + 1
            self._next_sample_t = float(periods * self.period_s)
        return self._adc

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
        if not self.off_n < self.on_n:
            raise ValueError(f"touch hysteresis: off_n ({self.off_n}) must be below on_n "
                             f"({self.on_n})")

    def update(self, forces_n: np.ndarray) -> np.ndarray:
        forces = np.asarray(forces_n, dtype=float)
        self.state = np.where(forces > self.on_n, True,
                              np.where(forces < self.off_n, False, self.state))
        return self.state.copy()


#: An episode's random streams, by the last word of their seed: sensor noise, faults.
NOISE_STREAM = 0
FAULT_STREAM = 1


def episode_rng(seed: int | tuple[int, ...], stream: int) -> np.random.Generator:
    """The generator of one of an episode's streams (NOISE_STREAM, FAULT_STREAM): each stream
    has its own, so adding faults does not change the noise. The one home of this seeding,
    for simulation, batches and the real robot alike."""
    words = (seed,) if isinstance(seed, int) else tuple(seed)
    return np.random.default_rng([*words, stream])


@dataclass(frozen=True)
class TouchFaults:
    """Reverse `reversed` touch sensors at every `interval_steps`-th recall step (paper section
    4.3). Which ones: `legs` when given (fixed sensors), otherwise drawn at random each time.
    The fields are named as in the config's `sensors.touch_faults`."""

    reversed: int = 0
    interval_steps: int = 1
    legs: tuple[str, ...] | None = None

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

    @classmethod
    def from_config(cls, faults: TouchFaultConfig) -> TouchFaults:
        """The faults of a config's `sensors.touch_faults`."""
        return cls(faults.reversed, faults.interval_steps, faults.legs)

    def reversed_at(self, step: int, rng: np.random.Generator) -> np.ndarray:
        """Mask of the sensors reversed at recall step `step` (0-based)."""
        mask = np.zeros(len(LEGS), dtype=bool)
        if self.reversed == 0 or step % self.interval_steps != 0:
            return mask
        if self.legs is not None:
            mask[[LEGS.index(leg) for leg in self.legs]] = True
        else:
            mask[rng.choice(len(LEGS), size=self.reversed, replace=False)] = True
        return mask

    def apply(self, touch: np.ndarray, step: int, rng: np.random.Generator) -> np.ndarray:
        return np.logical_xor(np.asarray(touch, dtype=bool), self.reversed_at(step, rng))
