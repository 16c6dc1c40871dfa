"""Sensor models between the physics readouts and what the robot's software sees.

- Touch: the foot's contact force (N) -> on/off with a threshold and hysteresis.
- Distance: the Sharp GP2Y0A21YK infrared sensor (REFERENCE section 4): geometric range ->
  output voltage on the datasheet curve -> noise -> 10-bit ADC -> a new reading every 38 ms ->
  the distance the robot computes from the ADC value (power fit) -> the 10-80 cm window.
- Faults: the paper's reversed touch sensors (section 4.3), applied to the touch states.

All randomness comes from a `numpy.random.Generator` passed in by the caller (the task), so
the same seed gives the same readings."""

from __future__ import annotations

import functools
from collections.abc import Sequence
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


def psd_voltages(ranges_m: np.ndarray) -> np.ndarray:
    """Noise-free output voltages for objects at `ranges_m` (inf, nan or negative: nothing
    seen, the curve's floor)."""
    ranges = np.asarray(ranges_m, dtype=float)
    seen = np.isfinite(ranges) & (ranges >= 0)
    return np.where(seen, np.interp(np.where(seen, ranges, 0.0) * 100.0, CURVE_CM, CURVE_V),
                    CURVE_V[-1])


def psd_voltage(range_m: float) -> float:
    """Noise-free output voltage for an object at `range_m` (inf or nan: nothing seen)."""
    return float(psd_voltages(np.array([range_m], dtype=float))[0])


def adc_values(volts: np.ndarray, vref: float = 5.0) -> np.ndarray:
    """The 10-bit ADC values of output voltages (rounded half to even, clipped to 0-1023)."""
    return np.clip(np.rint(np.asarray(volts, dtype=float) / vref * 1023.0), 0, 1023
                   ).astype(np.int64)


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


@functools.lru_cache(maxsize=8)
def adc_distance_table(vref: float, window_m: tuple[float, float]) -> np.ndarray:
    """(1024,) the distance `psd_distance_from_adc` computes from each ADC value: how a batch
    of sensors converts readings, one lookup each (read-only; made once per sensor model)."""
    table = np.array([psd_distance_from_adc(a, vref, window_m) for a in range(1024)])
    table.flags.writeable = False
    return table


@dataclass
class NearestHold:
    """The nearest finite distance of the last `hold_s` seconds (0: no hold). The single
    narrow beam loses an obstacle at its edge while the body is still in line with it; the
    robot's software holds the nearest recent reading (simulation and hardware alike).
    Call it with one distance or with an array of them (a batch of robots read at the same
    times): it holds each element separately."""

    hold_s: float = 0.0
    _recent: list[tuple[float, np.ndarray]] = field(default_factory=list, repr=False)

    def __call__(self, t: float, distance):
        if self.hold_s <= 0:
            return distance
        d = np.asarray(distance, dtype=float)
        self._recent = [(tr, v) for tr, v in self._recent if t - tr < self.hold_s]
        # a lost reading (inf) holds nothing: it is never the nearest while a finite one is
        self._recent.append((t, np.where(np.isfinite(d), d, np.inf)))
        held = self._recent[0][1]
        for _, v in self._recent[1:]:  # a few readings: cheaper than stacking them
            held = np.minimum(held, v)
        return float(held) if d.ndim == 0 else held


class PrefetchedDraws:
    """One draw a call from each of B generators, taken from them `block` at a time: the
    same numbers, in the same order, as a call to each generator every time (numpy's
    generators give an array of draws exactly as the same number of single draws), at one
    Python call per generator per `block` calls instead of one per call. The generators
    must serve nothing else. `kind`: the Generator method, "standard_normal" or "random"."""

    def __init__(self, rngs: list[np.random.Generator], kind: str, block: int = 64):
        if kind not in ("standard_normal", "random"):
            raise ValueError(f"PrefetchedDraws: kind must be standard_normal or random, "
                             f"got {kind!r}")
        self.rngs = list(rngs)
        self.kind = kind
        self.block = block
        self._buffer = np.zeros((len(self.rngs), 0))
        self._next = 0

    def __call__(self) -> np.ndarray:
        """(B,) the next draw of every generator."""
        if self._next == self._buffer.shape[1]:
            self._buffer = (np.array([getattr(r, self.kind)(self.block) for r in self.rngs])
                            .reshape(len(self.rngs), self.block))
            self._next = 0
        self._next += 1
        return self._buffer[:, self._next - 1]


@dataclass
class DistanceSensors:
    """B GP2Y0A21YK sensors as their robots see them, read at the same times (a batch in
    lockstep). Each takes a new measurement every `period_s` and holds it in between; the
    noise of a measurement is `noise_v` x the next draw `noise()` gives (B,), so each robot's
    noise comes from its own stream."""

    nsim: int
    noise_v: float = 0.02
    period_s: float = 0.038
    vref: float = 5.0
    window_m: tuple[float, float] = (0.10, 0.80)
    hold_s: float = 0.0
    _hold: NearestHold = field(init=False, repr=False)
    _distances: np.ndarray = field(init=False, repr=False)
    _next_sample_t: float = field(default=0.0, repr=False)
    _volts: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._hold = NearestHold(self.hold_s)
        self._distances = adc_distance_table(self.vref, tuple(self.window_m))

    def measure_volts(self, ranges_m: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """One measurement each: the sensors' output voltages, with their noise."""
        return psd_voltages(ranges_m) + self.noise_v * noise

    def read_volts(self, t: float, ranges_m: np.ndarray, noise) -> np.ndarray:
        """(B,) the output voltages at time t (the board's ADC pin; the firmware-in-the-loop
        board puts it there). `noise()`: the next noise draw of each sensor, (B,)."""
        # A measurement is due at every multiple of the period; between them the output holds.
        if self._volts is None or t >= self._next_sample_t:
            self._volts = self.measure_volts(ranges_m, noise())
            periods = np.floor(t / self.period_s) + 1
            self._next_sample_t = float(periods * self.period_s)
        return self._volts.copy()

    def read_adc(self, t: float, ranges_m: np.ndarray, noise) -> np.ndarray:
        return adc_values(self.read_volts(t, ranges_m, noise), self.vref)

    def read(self, t: float, ranges_m: np.ndarray, noise) -> np.ndarray:
        """(B,) the distances (m) the robots compute at time t; inf beyond the window. With
        `hold_s` > 0 each reports the nearest reading of its last `hold_s` seconds: the
        single narrow ray loses an obstacle as soon as it passes the obstacle's edge, while
        the robot's body is still in line with it."""
        return self._hold(t, self._distances[self.read_adc(t, ranges_m, noise)])


class DistanceSensor:
    """One GP2Y0A21YK (a batch of one `DistanceSensors`), its noise drawn from the generator
    passed to each call. Call `read(t, range_m, rng)` at any rate; the sensor takes a new
    measurement every `period_s` and holds it in between."""

    def __init__(self, noise_v: float = 0.02, period_s: float = 0.038, vref: float = 5.0,
                 window_m: tuple[float, float] = (0.10, 0.80), hold_s: float = 0.0):
        self.sensors = DistanceSensors(1, noise_v, period_s, vref, tuple(window_m), hold_s)

    @staticmethod
    def _noise(rng: np.random.Generator):
        return lambda: np.array([rng.standard_normal()])

    def measure_volts(self, range_m: float, rng: np.random.Generator) -> float:
        """One measurement: the sensor's output voltage, with its noise."""
        return float(self.sensors.measure_volts(np.array([range_m]), self._noise(rng)())[0])

    def adc_of(self, volts: float) -> int:
        """The 10-bit ADC value of an output voltage (rounded, clipped to 0-1023)."""
        return int(adc_values(np.array([volts]), self.sensors.vref)[0])

    def measure(self, range_m: float, rng: np.random.Generator) -> int:
        return self.adc_of(self.measure_volts(range_m, rng))

    def read_volts(self, t: float, range_m: float, rng: np.random.Generator) -> float:
        return float(self.sensors.read_volts(t, np.array([range_m]), self._noise(rng))[0])

    def read_adc(self, t: float, range_m: float, rng: np.random.Generator) -> int:
        return int(self.sensors.read_adc(t, np.array([range_m]), self._noise(rng))[0])

    def read(self, t: float, range_m: float, rng: np.random.Generator) -> float:
        """Distance (m) the robot computes at time t; inf when beyond the window (see
        `DistanceSensors.read`)."""
        return float(self.sensors.read(t, np.array([range_m]), self._noise(rng))[0])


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
    # default_rng's generator, built directly: the same stream at half default_rng's cost,
    # which a batch of thousands of episodes pays several times each
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([*words, int(stream)])))


class EpisodeStreams(Sequence):
    """One of each episode's streams (`Stream`), made when first asked for: a batch of
    thousands of episodes, most without faults, does not seed a generator each for nothing."""

    def __init__(self, seeds: Sequence[int | tuple[int, ...]], stream: int):
        self.seeds = list(seeds)
        self.stream = stream
        self._made: dict[int, np.random.Generator] = {}

    def __len__(self) -> int:
        return len(self.seeds)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = range(len(self))[i]
        if i not in self._made:
            self._made[i] = episode_rng(self.seeds[i], self.stream)
        return self._made[i]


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


_MODEL_CODES = {name: code for code, name in enumerate(FAULT_MODELS)}


class FaultProcesses:
    """The sensor faults of B episodes as they unfold, each with its own `SensorFaults` and
    fault stream, for the whole batch at once: each episode's model phase and stuck state
    are arrays over the batch, and the arithmetic (which recalls are faulty, the flips, the
    stuck holds, the distance faults) is vectorised. An episode draws exactly what it would
    alone: leg draws (and the `random` model's coin) come from its stream itself, one
    `Generator` call per faulty episode, since numpy cannot draw a choice for many
    generators at once; the phase and the distance faults from child streams of it, so they
    shift no leg draw (and `periodic` with n = 1 draws exactly as before phases existed).
    The distance faults' child stream serves nothing else, so its draws are taken a block
    at a time (`PrefetchedDraws`)."""

    def __init__(self, faults: Sequence[SensorFaults],
                 rngs: Sequence[np.random.Generator]) -> None:
        if len(faults) != len(rngs):
            raise ValueError(f"FaultProcesses: {len(faults)} fault specs for {len(rngs)} "
                             "streams")
        self.faults = list(faults)
        self.rngs = rngs  # indexed only for the episodes that draw
        nsim, nlegs = len(faults), len(LEGS)
        touch = [f.touch for f in faults]
        self.reversed = np.array([t.reversed for t in touch], dtype=int)
        self.interval = np.array([t.interval_steps for t in touch], dtype=int)
        self.model = np.array([_MODEL_CODES[t.model] for t in touch], dtype=int)
        self.fixed = np.zeros((nsim, nlegs), dtype=bool)
        self.has_fixed = np.array([t.legs is not None for t in touch], dtype=bool)
        self.phase = np.zeros(nsim, dtype=int)
        distance_rngs: dict[int, np.random.Generator] = {}
        for i, f in enumerate(faults):
            t = f.touch
            n = t.interval_steps
            phased = t.reversed > 0 and t.model != "random" and n > 1
            # an episode without faults draws nothing, so its stream is not even split
            # (spawning leaves the parent's own draws as they are)
            if phased or f.distance.active:
                phase_rng, distance_rngs[i] = rngs[i].spawn(2)
                if phased:
                    self.phase[i] = int(phase_rng.integers(n))
            if t.legs is not None:
                self.fixed[i, [LEGS.index(g) for g in t.legs]] = True
        # stuck: whether each episode's sensors are stuck now, which ones, at what readings
        self.stuck = np.zeros(nsim, dtype=bool)
        self.stuck_mask = np.zeros((nsim, nlegs), dtype=bool)
        self.stuck_held = np.zeros((nsim, nlegs), dtype=bool)
        self.last = np.zeros((nsim, nlegs), dtype=bool)  # the previous recall's true states
        self.has_last = np.zeros(nsim, dtype=bool)
        d = [f.distance for f in faults]
        self.dropout = np.array([x.dropout_rate for x in d])
        self.spurious = np.array([x.spurious_rate for x in d])
        self.spurious_m = np.array([x.spurious_m for x in d])
        self.distance_ids = np.flatnonzero([x.active for x in d])
        self._distance_draws = PrefetchedDraws([distance_rngs[i] for i in self.distance_ids],
                                               "random")

    def _legs(self, i: int) -> np.ndarray:
        """Episode i's faulty legs now: its fixed ones, or a draw from its stream."""
        if self.has_fixed[i]:
            return self.fixed[i].copy()
        mask = np.zeros(len(LEGS), dtype=bool)
        mask[self.rngs[i].choice(len(LEGS), size=int(self.reversed[i]), replace=False)] = True
        return mask

    def _faulty(self, step: int, hit: np.ndarray) -> np.ndarray:
        """(B,) which of the episodes `hit` (those with faults) are faulty at recall `step`."""
        n, k = self.interval, step + self.phase
        model = self.model
        faulty = np.where(model == _MODEL_CODES["periodic"], k % n == 0, (k // n) % 2 == 0)
        random = hit & (model == _MODEL_CODES["random"])
        faulty[random] = n[random] == 1
        for i in np.flatnonzero(random & (n > 1)):
            faulty[i] = bool(self.rngs[i].random() < 1.0 / n[i])
        return faulty & hit

    def touch(self, step: int, touch: np.ndarray) -> np.ndarray:
        """(B, 6) the touch states (L1..R3) the memory sees at recall `step` (0-based), from
        the true ones `touch` (B, 6)."""
        touch = np.asarray(touch, dtype=bool)
        seen = touch.copy()
        hit = self.reversed > 0
        if not hit.any():
            return seen
        faulty = self._faulty(step, hit)
        stuck_model = self.model == _MODEL_CODES["stuck"]
        for i in np.flatnonzero(faulty & ~stuck_model):
            seen[i] ^= self._legs(i)
        stuck = hit & stuck_model
        if stuck.any():
            last, had_last = self.last.copy(), self.has_last.copy()
            self.last[stuck] = touch[stuck]
            self.has_last[stuck] = True
            self.stuck[stuck & ~faulty] = False
            for i in np.flatnonzero(stuck & faulty & ~self.stuck):
                self.stuck_mask[i] = self._legs(i)
                self.stuck_held[i] = last[i] if had_last[i] else touch[i]
                self.stuck[i] = True
            held = stuck & faulty
            seen[held] = np.where(self.stuck_mask[held], self.stuck_held[held], touch[held])
        return seen

    def distance(self, distance_m: np.ndarray) -> np.ndarray:
        """(B,) the distances (m) the memory sees, from the sensed ones."""
        seen = np.array(distance_m, dtype=float)
        ids = self.distance_ids
        if ids.size == 0:
            return seen
        u = self._distance_draws()
        dropout, spurious = self.dropout[ids], self.spurious[ids]
        seen[ids] = np.where(u < dropout, np.inf,
                             np.where(u < dropout + spurious, self.spurious_m[ids], seen[ids]))
        return seen


class FaultProcess:
    """The sensor faults of one episode as they unfold (a batch of one `FaultProcesses`)."""

    def __init__(self, faults: SensorFaults, rng: np.random.Generator) -> None:
        self.faults = faults
        self.rng = rng
        self.batch = FaultProcesses([faults], [rng])

    @property
    def phase(self) -> int:
        return int(self.batch.phase[0])

    def touch(self, step: int, touch: np.ndarray) -> np.ndarray:
        """The touch states (L1..R3) the memory sees at recall `step` (0-based)."""
        return self.batch.touch(step, np.asarray(touch, dtype=bool)[None])[0]

    def distance(self, distance_m: float) -> float:
        """The distance (m) the memory sees."""
        return float(self.batch.distance(np.array([distance_m], dtype=float))[0])
