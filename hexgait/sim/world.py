"""Many episodes of one world advancing in lockstep on a batch physics backend.

`BatchWorld` is the physics layer for B simulations at once: readouts by name, each a (B, ...)
array; servos that follow their targets at the configured speed, in chunks of
`simulation.control_substeps` physics steps; touch switches, collision and clearance checks
between chunks (numba kernels over the batch, `hexgait.sim.chunk_kernels`). It talks to
physics through `hexgait.sim.physics.PhysicsBackend`, `mujoco.batch` unless told otherwise.
`run_episodes` runs the paper's closed loop for all of them with one batched encode, recall
and decode per step. A single simulated robot (`hexgait.sim.SimRobot`) is a
world of one: both paths do the same arithmetic, so an episode gives the same numbers run
alone or in a batch of any size, on any thread count (tests/test_batch.py)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hexgait.config import ExperimentConfig, RandomizationConfig
from hexgait.gait.patterns import PatternCodec, start_joint_angles
from hexgait.gait.sensors import (
    DistanceSensors,
    EpisodeStreams,
    PrefetchedDraws,
    SensorFaults,
    Stream,
    TouchFaults,
    TouchSwitch,
    episode_rng,
)
from hexgait.names import DISTANCE_SENSOR, JOINTS, LEGS, ORIENTATION_SENSOR
from hexgait.reading import THREADS_ENV, thread_limit  # noqa: F401 (THREADS_ENV: re-exported)
from hexgait.sim import chunk_kernels
from hexgait.sim.chunk_kernels import (
    after_chunk,
    after_chunk_sampled,
    check_chunk_arrays,
    slew_toward,
)
from hexgait.sim.model import OBSTACLE_PREFIX, TERRAIN_GROUP, build_model
from hexgait.sim.physics import BackendFactory, mujoco_batch
from hexgait.sim.randomization import EpisodeVariation
from hexgait.sim.worlds import world_obstacles

POSITION_SENSOR = "torso_position"
TORSO_POSE_COLUMNS = ("x", "y", "z", "yaw", "tilt")
_INSTABILITY_WARNINGS = np.array([int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                                   mujoco.mjtWarning.mjWARN_BADQVEL,
                                                   mujoco.mjtWarning.mjWARN_BADQACC,
                                                   mujoco.mjtWarning.mjWARN_BADCTRL)])


#: The most threads the batch physics may use in this process, when set to a positive
#: integer. Dask workers run with it at 1 (hexgait.study.engine.executors): each worker is already
#: one of many processes, and more threads each would oversubscribe the cores.
def default_threads() -> int:
    """This machine's cores (the process's CPU affinity), at most HEXGAIT_THREADS."""
    cores = max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                else os.cpu_count() or 1)
    limit = thread_limit()
    return min(cores, limit) if limit else cores


@dataclass(frozen=True)
class EpisodeSpec:
    """What differs between the episodes of one batch."""

    seed: int | tuple[int, ...]  # sensor noise, faults and variations draw from streams of it
    faults: SensorFaults | TouchFaults = field(default_factory=SensorFaults)
    #: Start joint angles (rad, names.JOINTS order); None: the config's start pose.
    joint_angles: np.ndarray | None = None
    #: Extra height (m) the robot is dropped from, above the standing height.
    drop_m: float = 0.0
    label: str = ""
    #: Draw the config's `randomization` for this episode (start jitter, servo, friction,
    #: touch thresholds); False: the nominal robot.
    randomize: bool = False

    def variation(self, randomization: RandomizationConfig) -> EpisodeVariation:
        """This episode's draws of the config's `randomization` (nominal unless
        `randomize`)."""
        return (EpisodeVariation.draw(self.seed, randomization) if self.randomize
                else EpisodeVariation.nominal())


class BatchWorld:
    """B simulations of the config's world, with the robot's sensors and servos. The
    constructor cuts the parts it keeps from the config (servo and timing settings, sensor
    models, obstacles, start pose); nothing holds the config itself."""

    def __init__(self, config: ExperimentConfig, episodes: Sequence[EpisodeSpec],
                 nthread: int | None = None, model: mujoco.MjModel | None = None,
                 keep_motion: bool = False, backend: BackendFactory | None = None):
        self.episodes = list(episodes)
        self.nsim = len(self.episodes)
        if self.nsim == 0:
            raise ValueError("episodes: need at least one")
        m = model if model is not None else build_model(config)
        self.model = m
        # the cap holds for explicit thread counts too (a config's experiments.threads)
        self.nthread = min(nthread or default_threads(), thread_limit() or 1 << 30)
        self.physics = (backend or mujoco_batch)(m, self.nsim, self.nthread)
        actuators = [m.actuator(i).name for i in range(m.nu)]
        if actuators != list(JOINTS):
            raise ValueError(f"model actuators {actuators} do not follow names.JOINTS")
        self.joint_qpos = np.array([m.joint(j).qposadr[0] for j in JOINTS])
        self.joint_range = np.array([m.joint(j).range for j in JOINTS])
        self.touch_adr = np.array([m.sensor(f"{leg}_touch").adr[0] for leg in LEGS])
        self.range_adr = int(m.sensor(DISTANCE_SENSOR).adr[0])
        # -1: the ray hit nothing; >= cutoff: the hit is beyond it (MuJoCo 4.0)
        self.range_cutoff = float(m.sensor_cutoff[m.sensor(DISTANCE_SENSOR).id]) or np.inf
        self.position_adr = int(m.sensor(POSITION_SENSOR).adr[0])
        self.orientation_adr = int(m.sensor(ORIENTATION_SENSOR).adr[0])
        self.obstacle_touch_adr = np.array(
            [m.sensor(i).adr[0] for i in range(m.nsensor)
             if (m.sensor(i).name or "").startswith(OBSTACLE_PREFIX)], dtype=int)
        torso = m.body("torso").id
        self.robot_geoms = np.array([g for g in range(m.ngeom)
                                     if m.body_rootid[m.geom_bodyid[g]] == torso], dtype=int)
        self.robot_geom_radius = m.geom_rbound[self.robot_geoms]
        # the built boxes, generated ones too
        self.obstacles = world_obstacles(config.world, config.start, config.seed,
                                         config.experiments.grid)

        sim = config.simulation
        self.dt = float(m.opt.timestep)
        self.substeps = sim.control_substeps
        self.variations = [e.variation(config.randomization) for e in self.episodes]
        # per episode and servo (B, 12): the speed limit as a step per control chunk
        self.max_delta = (math.radians(sim.servo_speed_deg_s) * self.dt * self.substeps
                          * np.array([v.servo_speed_factor for v in self.variations]))
        self.path_every = max(1, round(sim.path_every_s / (self.dt * self.substeps)))
        self.fall_tilt = math.radians(sim.fall_tilt_deg)
        s = config.sensors
        thresholds = np.array([v.touch_threshold_factor for v in self.variations])
        # the touch switches' thresholds (B, 6); TouchSwitch checks the hysteresis is one
        switch = TouchSwitch(s.touch.on_n * thresholds, s.touch.off_n * thresholds)
        self.touch_on_n = np.ascontiguousarray(switch.on_n, dtype=float)
        self.touch_off_n = np.ascontiguousarray(switch.off_n, dtype=float)
        self.distance = DistanceSensors(self.nsim, s.distance.noise_v, s.distance.period_s,
                                        window_m=tuple(s.distance.window_m),
                                        hold_s=s.distance.hold_s)
        # one stream for sensor noise, one for faults, per episode; the noise stream serves
        # the distance sensor alone, so its draws can be taken a block at a time
        self.distance_noise = PrefetchedDraws(
            [episode_rng(e.seed, Stream.NOISE) for e in self.episodes], "standard_normal")
        self.fault_rng = EpisodeStreams([e.seed for e in self.episodes], Stream.FAULT)

        physics = self.physics
        self.qpos = physics.qpos
        self.ctrl = physics.ctrl
        self.sensordata = physics.sensordata
        # geom positions: for the clearance to obstacles and the spawn on rough ground only
        # (a backend may copy them out of every simulation at every call once read)
        needs_geoms = bool(self.obstacles) or config.world.terrain.kind != "flat"
        self.geom_xpos = physics.geom_xpos if needs_geoms else None
        # mechanical power of the servos, for the cost of transport (`work_j`)
        self.actuator_force = physics.actuator_force
        self.actuator_velocity = physics.actuator_velocity
        #: kg: the robot's mass (everything under the torso), for the cost of transport
        self.robot_mass = float(m.body_subtreemass[torso])
        self.gravity = float(np.linalg.norm(m.opt.gravity))

        self.active = np.ones(self.nsim, dtype=bool)
        #: every entry of `active` still set (only the world clears them; it keeps this)
        self._all_active = True
        self.unstable = np.zeros(self.nsim, dtype=bool)
        self.fell = np.zeros(self.nsim, dtype=bool)
        self.collided = np.zeros(self.nsim, dtype=bool)
        self.min_clearance = np.full(self.nsim, np.inf)
        #: (B,) J: sum over the servos of |actuator force x velocity| x dt, sampled once per
        #: control chunk (the power at its end times its length: a cheap, not exact, integral)
        self.work_j = np.zeros(self.nsim)
        self.touch = np.zeros((self.nsim, len(LEGS)), dtype=bool)
        self.physics_steps = 0
        self.chunks = 0
        self.paths = PathLog(self.nsim)
        #: with keep_motion, per episode at each path sample: the time, the full qpos, the
        #: touch switches and the servo targets (replay and video); batches keep only paths
        self.motion: list[list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]] | None = (
            [[] for _ in self.episodes] if keep_motion else None)

        # start: keyframe, then position, heading, joint angles, drop height
        physics.reset(m.keyframe("home").id)
        default_angles = start_joint_angles(config.start.pose, config.gaits,
                                            PatternCodec.from_layout(config.layout))
        if any(e.randomize for e in self.episodes):
            self._vary_model(m)
        for i, (e, v) in enumerate(zip(self.episodes, self.variations, strict=True)):
            heading = math.radians(config.start.heading_deg) + v.heading_offset_rad
            self.qpos[i, 0:2] = np.asarray(config.start.position) + v.start_offset_m
            self.qpos[i, 3:7] = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
            angles = default_angles if e.joint_angles is None else np.asarray(e.joint_angles)
            angles = angles + v.joint_noise_rad
            self.qpos[i, self.joint_qpos] = np.clip(angles, self.joint_range[:, 0],
                                                    self.joint_range[:, 1])
            self.qpos[i, 2] += e.drop_m
        if config.world.terrain.kind != "flat":
            self._spawn_above_ground(m)
        self.target = self.qpos[:, self.joint_qpos].copy()
        self.ctrl[:] = self.target
        self._all_ids = np.arange(self.nsim)
        self._chunk_s = self.substeps * self.dt
        # the arrays `after_chunk` works on, bound once: the Python between two physics calls
        # runs on cold caches, where each attribute load counts
        self._after_chunk_args = (
            self.active, self.unstable, self.qpos, physics.warning, _INSTABILITY_WARNINGS,
            self.actuator_force, self.actuator_velocity, self._chunk_s, self.work_j,
            self.sensordata, self.touch_adr, self.touch_on_n, self.touch_off_n, self.touch,
            self.obstacle_touch_adr, self.collided)
        check_chunk_arrays(self.nsim, m.nu, ctrl=self.ctrl, target=self.target,
                           max_delta=self.max_delta, qpos=self.qpos, warning=physics.warning,
                           sensordata=self.sensordata, actuator_force=self.actuator_force,
                           actuator_velocity=self.actuator_velocity,
                           touch_on_n=self.touch_on_n, touch_off_n=self.touch_off_n)
        physics.forward()
        self.t0 = config.simulation.settle_s  # the run's clock starts after settling
        self.touch[:] = switch.update(self.foot_forces())  # from all off, as every switch
        self._sample_path()
        if config.simulation.settle_s > 0:
            self.wait(config.simulation.settle_s)

    def _spawn_above_ground(self, m: mujoco.MjModel) -> None:
        """Shift each robot up (or down) by the highest ground under its feet (rays straight
        down at each foot's centre and 8 points of its rim, on the terrain's geoms only), so
        that it starts as it would on a flat floor at that height and no foot starts inside
        the ground. The flat floor skips this: its robot starts exactly where it always has."""
        self.physics.forward()
        static = mujoco.MjData(m)
        mujoco.mj_kinematics(m, static)
        feet = np.array([m.geom(f"{leg}_foot").id for leg in LEGS])
        angles = np.linspace(0, 2 * math.pi, 8, endpoint=False)
        rim = np.vstack([[0.0, 0.0], np.column_stack([np.cos(angles), np.sin(angles)])])
        group = np.zeros(6, dtype=np.uint8)
        group[TERRAIN_GROUP] = 1
        down = np.array([0.0, 0.0, -1.0])
        hit = np.zeros(1, dtype=np.int32)
        for i in range(self.nsim):
            ground = []
            for f in feet:
                x, y, z = self.geom_xpos[i, f]
                top = z + 0.5
                for dx, dy in rim * m.geom_size[f, 0]:
                    dist = mujoco.mj_ray(m, static, np.array([x + dx, y + dy, top]), down,
                                         group, 1, -1, hit)
                    if dist >= 0:
                        ground.append(top - dist)
            if ground:
                self.qpos[i, 2] += max(ground)

    def _vary_model(self, m: mujoco.MjModel) -> None:
        """Per-simulation servo gains (the position loop's kp: gain and bias together) and
        the feet's sliding friction (the feet's friction wins over the floor's)."""
        gain = self.physics.model_field("actuator_gainprm")
        bias = self.physics.model_field("actuator_biasprm")
        friction = self.physics.model_field("geom_friction")
        feet = np.array([m.geom(f"{leg}_foot").id for leg in LEGS])
        for i, v in enumerate(self.variations):
            gain[i, :, 0] *= v.servo_gain_factor
            bias[i, :, 1] *= v.servo_gain_factor
            friction[i, feet, 0] *= v.friction_factor

    # -- readouts -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.chunks * self.substeps * self.dt - self.t0

    def joint_angles(self) -> np.ndarray:
        return self.qpos[:, self.joint_qpos].copy()

    def foot_forces(self) -> np.ndarray:
        return self.sensordata[:, self.touch_adr].copy()

    def range_ahead(self) -> np.ndarray:
        values = self.sensordata[:, self.range_adr].copy()
        return np.where((values >= 0) & (values < self.range_cutoff), values, np.inf)

    def torso_poses(self) -> np.ndarray:
        """(B, 5): the torso's pose, columns TORSO_POSE_COLUMNS (x, y, z in m; yaw and tilt
        in rad)."""
        out = np.empty((self.nsim, 5))
        chunk_kernels.torso_poses(self.sensordata, self.position_adr, self.orientation_adr,
                                  out)
        return out

    def clearance(self) -> np.ndarray:
        """(B,) a lower bound of the distance (m) between the robot and the nearest obstacle:
        each robot geom as its bounding sphere against each box; inf without obstacles."""
        best = np.full(self.nsim, np.inf)
        centres = self.geom_xpos[:, self.robot_geoms, :2]  # (B, G, 2)
        for ob in self.obstacles:
            yaw = math.radians(ob.yaw_deg)
            c, s = math.cos(yaw), math.sin(yaw)
            rel = centres - np.asarray(ob.center)
            local = np.stack([rel[..., 0] * c + rel[..., 1] * s,
                              -rel[..., 0] * s + rel[..., 1] * c], axis=-1)
            outside = np.abs(local) - np.asarray(ob.size) / 2
            dist = np.linalg.norm(np.maximum(outside, 0.0), axis=-1)
            dist = np.where((outside < 0).all(axis=-1), outside.max(axis=-1), dist)
            best = np.minimum(best, (dist - self.robot_geom_radius).min(axis=1))
        return best

    # -- the robot's side -------------------------------------------------------------------------
    def sense_distance(self) -> np.ndarray:
        """(B,) the distance each robot computes now (its sensor's model and its own noise)."""
        return self.distance.read(self.time, self.range_ahead(), self.distance_noise)

    def distance_adc(self) -> np.ndarray:
        """(B,) the distance sensors' 10-bit readings now (the same model, noise stream and
        38 ms update as `sense_distance`, before the robot's conversion to metres)."""
        return self.distance.read_adc(self.time, self.range_ahead(), self.distance_noise)

    def distance_volts(self) -> np.ndarray:
        """(B,) the distance sensors' output voltages now (before the ADC)."""
        return self.distance.read_volts(self.time, self.range_ahead(), self.distance_noise)

    def command(self, targets: np.ndarray, ids: np.ndarray | None = None) -> None:
        """New joint targets (B, 12) rad, nan: hold; clamped to the joint limits."""
        ids = np.arange(self.nsim) if ids is None else ids
        targets = np.where(np.isnan(targets), self.target[ids], targets)
        self.target[ids] = np.clip(targets, self.joint_range[:, 0], self.joint_range[:, 1])

    def wait(self, seconds: float) -> None:
        """Let the servos move for `seconds` (rounded to whole chunks)."""
        for _ in range(round(seconds / (self.dt * self.substeps))):
            self._chunk()

    def _chunk(self) -> None:
        if self._all_active:
            ids = None  # the common case: no index arrays
            slew_toward(self.ctrl, self.target, self.max_delta, self._all_ids)
        else:
            ids = np.flatnonzero(self.active)
            if ids.size == 0:
                return
            slew_toward(self.ctrl, self.target, self.max_delta, ids)
        raised = self.physics.step(self.substeps, ids)
        if raised.size:
            self._mark_unstable(raised)
        self.physics_steps += self.substeps
        self.chunks += 1
        # MuJoCo resets a simulation whose state blows up and counts a warning: such an
        # episode is over, recorded as unstable; one that just blew up adds no work
        if self.chunks % self.path_every == 0:
            stopped = after_chunk_sampled(*self._after_chunk_args, self.position_adr,
                                          self.orientation_adr, self.fall_tilt, self.fell,
                                          self.paths.next_row(self.time), self.paths.lengths)
            self._record_sample()
        else:
            stopped = after_chunk(*self._after_chunk_args)
        if stopped:
            self._all_active = False

    def _mark_unstable(self, ids: np.ndarray) -> None:
        self.unstable[ids] = True
        self.active[ids] = False
        self._all_active = False

    def _sample_path(self) -> None:
        """The start's path sample, before any chunk (a chunk samples in `after_chunk_sampled`):
        x, y, yaw into the path log's next row and the fall check, in one pass."""
        chunk_kernels.sample_torso(self.sensordata, self.position_adr, self.orientation_adr,
                                   self.active, self.fall_tilt, self.paths.next_row(self.time),
                                   self.fell)
        self.paths.lengths += self.active
        self._record_sample()

    def _record_sample(self) -> None:
        """What a path sample keeps beyond the path: each active episode's full state
        (`keep_motion`) and its nearest approach to an obstacle."""
        if self.motion is not None:
            t = self.time
            for i in np.flatnonzero(self.active):
                self.motion[i].append((t, self.qpos[i].copy(), self.touch[i].copy(),
                                       self.target[i].copy()))
        if self.obstacles:
            self._track_clearance()

    def _track_clearance(self) -> None:
        """At a path sample: each active episode's nearest approach to an obstacle (without
        obstacles the clearance stays inf and this is not called)."""
        self.min_clearance = np.where(self.active,
                                      np.minimum(self.min_clearance, self.clearance()),
                                      self.min_clearance)

    def path(self, i: int) -> np.ndarray:
        """(n, 4) episode i's torso path: t (s), x, y (m), yaw (rad) at each sample it was
        active for."""
        return self.paths.episode(i)

    def motion_arrays(self, i: int) -> dict[str, np.ndarray] | None:
        """Episode i's motion at the path samples (`keep_motion`): `t` (n,), `qpos` (n, nq),
        `contact` (n, 6) touch switches (names.LEGS), `target` (n, 12) servo targets (rad,
        names.JOINTS); None when not kept."""
        if self.motion is None:
            return None
        rows = self.motion[i]
        nq = self.model.nq
        return {"t": np.array([r[0] for r in rows], dtype=float),
                "qpos": np.array([r[1] for r in rows], dtype=float).reshape(-1, nq),
                "contact": np.array([r[2] for r in rows], dtype=bool).reshape(-1, len(LEGS)),
                "target": np.array([r[3] for r in rows], dtype=float).reshape(-1, len(JOINTS))}




class PathLog:
    """The torso path of every episode, sampled at the world's shared times: one (B, n, 3)
    array (x, y, yaw) that doubles when full, so a sample costs one row write and an episode
    holds 24 bytes a sample, whatever the batch's size. Episodes stop being sampled when
    they stop (never to resume), so episode i's samples are the first `lengths[i]`."""

    def __init__(self, nsim: int, capacity: int = 64):
        self.times = np.zeros(capacity)
        self.values = np.zeros((nsim, capacity, 3))
        self.lengths = np.zeros(nsim, dtype=int)
        self.count = 0

    def next_row(self, t: float) -> np.ndarray:
        """A sample at time `t`: the (B, 3) view to write it to. The caller adds one to the
        `lengths` of the episodes it samples (the fused kernel does, after its checks)."""
        if self.count == self.times.shape[0]:
            grown = 2 * self.count
            self.times = np.concatenate([self.times, np.zeros(grown - self.count)])
            self.values = np.concatenate(
                [self.values, np.zeros((self.values.shape[0], grown - self.count, 3))], axis=1)
        self.times[self.count] = t
        self.count += 1
        return self.values[:, self.count - 1]

    def episode(self, i: int) -> np.ndarray:
        n = int(self.lengths[i])
        return np.column_stack([self.times[:n], self.values[i, :n]])

    @property
    def nbytes(self) -> int:
        return self.times.nbytes + self.values.nbytes + self.lengths.nbytes
