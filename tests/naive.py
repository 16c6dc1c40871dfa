"""Plain NumPy and Python versions of what the batch world does between physics calls, the
references the vectorised and numba versions are checked against bit for bit (as stumpy
keeps its `naive.py`). They are the code the world ran before it was vectorised: one
episode at a time where it went one at a time, NumPy calls where it made them."""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from hexgait.gait.sensors import CURVE_CM, CURVE_V, psd_distance_from_adc
from hexgait.names import LEGS

# -- per chunk (hexgait.sim.chunk_kernels) --------------------------------------------------------

def slew_toward(ctrl, target, max_delta, ids):
    ctrl[ids] += np.clip(target[ids] - ctrl[ids], -max_delta[ids], max_delta[ids])


def after_chunk(active, unstable, qpos, warning, instability_warnings, actuator_force,
                actuator_velocity, chunk_s, work_j, sensordata, touch_adr, touch_on_n,
                touch_off_n, touch, obstacle_adr, collided):
    blown = (warning[:, instability_warnings, 1] > 0).any(axis=1)
    bad = (blown | ~np.isfinite(qpos).all(axis=1)) & active
    unstable[bad] = True
    active[bad] = False
    power = np.abs(actuator_force * actuator_velocity).sum(axis=1)
    work_j += np.where(active, power, 0.0) * chunk_s
    forces = sensordata[:, touch_adr]
    touch[:] = np.where(forces > touch_on_n, True, np.where(forces < touch_off_n, False, touch))
    if obstacle_adr.size:
        collided |= (sensordata[:, obstacle_adr] > 0).any(axis=1) & active
    return int(bad.sum())


def torso_poses(sensordata, position_adr, orientation_adr):
    """(B, 5) x, y, z, yaw, tilt: the world's torso readout as NumPy calls."""
    pos = sensordata[:, position_adr:position_adr + 3]
    w, x, y, z = sensordata[:, orientation_adr:orientation_adr + 4].T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    up_z = np.clip(1 - 2 * (x * x + y * y), -1.0, 1.0)
    return np.column_stack([pos, yaw, np.arccos(up_z)])


def sample_torso(sensordata, position_adr, orientation_adr, active, fall_tilt, fell):
    """(B, 3) x, y, yaw of a path sample; `fell` updated in place."""
    pose = torso_poses(sensordata, position_adr, orientation_adr)
    fell |= (pose[:, 4] > fall_tilt) & active
    return pose[:, [0, 1, 3]]


# -- the distance sensor, one episode at a time --------------------------------------------------

class DistanceSensor:
    """The GP2Y0A21YK of one robot as the world modelled it before its batch version."""

    def __init__(self, noise_v=0.02, period_s=0.038, vref=5.0, window_m=(0.10, 0.80),
                 hold_s=0.0):
        self.noise_v, self.period_s, self.vref = noise_v, period_s, vref
        self.window_m, self.hold_s = tuple(window_m), hold_s
        self._recent: list[tuple[float, float]] = []
        self._next_sample_t, self._volts, self._have = 0.0, 0.0, False

    def read(self, t, range_m, rng):
        if not self._have or t >= self._next_sample_t:
            if not np.isfinite(range_m) or range_m < 0:
                clean = float(CURVE_V[-1])
            else:
                clean = float(np.interp(range_m * 100.0, CURVE_CM, CURVE_V))
            self._volts = clean + self.noise_v * rng.standard_normal()
            self._have = True
            self._next_sample_t = float((np.floor(t / self.period_s) + 1) * self.period_s)
        adc = int(np.clip(round(self._volts / self.vref * 1023.0), 0, 1023))
        distance = psd_distance_from_adc(adc, self.vref, self.window_m)
        if self.hold_s <= 0:
            return distance
        self._recent = [(tr, d) for tr, d in self._recent if t - tr < self.hold_s]
        if np.isfinite(distance):
            self._recent.append((t, distance))
        return min((d for _, d in self._recent), default=distance)


# -- the sensor faults, one episode at a time ----------------------------------------------------

class FaultProcess:
    """One episode's sensor faults as the world drew them before `FaultProcesses`."""

    def __init__(self, faults, rng):
        self.faults, self.rng = faults, rng
        phase_rng, self.distance_rng = rng.spawn(2)
        touch = faults.touch
        n = touch.interval_steps
        self.phase = int(phase_rng.integers(n)) if touch.model != "random" and n > 1 else 0
        self._fixed = (None if touch.legs is None
                       else np.isin(np.arange(len(LEGS)), [LEGS.index(g) for g in touch.legs]))
        self._stuck = None
        self._last = None

    def _faulty(self, step):
        touch = self.faults.touch
        n, k = touch.interval_steps, step + self.phase
        if touch.model == "periodic":
            return k % n == 0
        if touch.model == "random":
            return n == 1 or bool(self.rng.random() < 1.0 / n)
        return (k // n) % 2 == 0

    def _legs(self):
        if self._fixed is not None:
            return self._fixed.copy()
        mask = np.zeros(len(LEGS), dtype=bool)
        mask[self.rng.choice(len(LEGS), size=self.faults.touch.reversed, replace=False)] = True
        return mask

    def touch(self, step, touch):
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

    def distance(self, distance_m):
        d = self.faults.distance
        if not d.active:
            return distance_m
        u = float(self.distance_rng.random())
        if u < d.dropout_rate:
            return float("inf")
        if u < d.dropout_rate + d.spurious_rate:
            return d.spurious_m
        return distance_m


# -- a second physics backend: one MjData per simulation -----------------------------------------

class SerialMjData:
    """`hexgait.sim.physics.PhysicsBackend` as a plain loop over one `mujoco.MjData` per
    simulation: what `mujoco.batch` promises to equal bit for bit, and the shape a GPU
    backend takes (its own state, host arrays copied in before a call and out after it)."""

    def __init__(self, model, nsim, nthread=1, timestep_scale=1.0):
        self.model = model
        self.models = [copy.copy(model) for _ in range(nsim)]
        for m in self.models:
            m.opt.timestep *= timestep_scale
        self.datas = [mujoco.MjData(m) for m in self.models]
        self.qpos = np.zeros((nsim, model.nq))
        self.ctrl = np.zeros((nsim, model.nu))
        self.sensordata = np.zeros((nsim, model.nsensordata))
        self.geom_xpos = np.zeros((nsim, model.ngeom, 3))
        self.actuator_force = np.zeros((nsim, model.nu))
        self.actuator_velocity = np.zeros((nsim, model.nu))
        self.warning = np.zeros((nsim, len(self.datas[0].warning), 2), dtype=np.int32)
        self._spec = mujoco.mjtState.mjSTATE_INTEGRATION

    @property
    def nsim(self):
        return len(self.datas)

    def _load(self, i):
        d = self.datas[i]
        d.qpos[:] = self.qpos[i]
        d.ctrl[:] = self.ctrl[i]

    def _save(self, i):
        d = self.datas[i]
        self.qpos[i] = d.qpos
        self.ctrl[i] = d.ctrl
        self.sensordata[i] = d.sensordata
        self.geom_xpos[i] = d.geom_xpos
        self.actuator_force[i] = d.actuator_force
        self.actuator_velocity[i] = d.actuator_velocity
        self.warning[i] = [(w.number, w.lastinfo) for w in d.warning]

    def reset(self, keyframe):
        for i, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            mujoco.mj_resetDataKeyframe(m, d, keyframe)
            self._save(i)

    def forward(self):
        for i, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            self._load(i)
            mujoco.mj_forward(m, d)
            self._save(i)

    def step(self, nstep, ids=None):
        for i in range(self.nsim) if ids is None else ids:
            m, d = self.models[i], self.datas[i]
            self._load(i)
            for _ in range(nstep):
                mujoco.mj_step(m, d)
            mujoco.mj_step1(m, d)  # the batch's mjSTAGE_VEL: sensors at the new state
            self._save(i)
        return np.zeros(0, dtype=int)

    def model_field(self, name):
        return _FieldView(self.models, name)

    def state(self):
        size = mujoco.mj_stateSize(self.model, self._spec)
        rows = np.zeros((self.nsim, size))
        for i, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            mujoco.mj_getState(m, d, rows[i], self._spec)
        return rows

    def set_state(self, rows):
        for i, (m, d) in enumerate(zip(self.models, self.datas, strict=True)):
            mujoco.mj_setState(m, d, rows[i], self._spec)
            self._save(i)


class _FieldView:
    """(B, ...) per-simulation values of a model field over separate models: indexing row i
    gives model i's own array, which writes go to."""

    def __init__(self, models, name):
        self.models, self.name = models, name

    def __getitem__(self, key):
        i, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        field = getattr(self.models[i], self.name)
        return field[rest] if rest else field

    def __setitem__(self, key, value):
        i, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        getattr(self.models[i], self.name)[rest] = value
