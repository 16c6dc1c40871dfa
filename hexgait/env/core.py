"""The episodes behind `hexgait.env`: B episodes of one config on one `BatchWorld`, stepped one
recall period at a time, with the loop of `hexgait simulate` cut at the controller: sense and
fault (the observation), then command and wait (the action). No Gymnasium here: the single
and the vector environment both wrap this, so that they give the same numbers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexgait.config import ExperimentConfig, load_config
from hexgait.gait.patterns import PatternCodec, build_patterns
from hexgait.gait.sensors import FaultProcesses, SensorFaults
from hexgait.names import JOINTS, LEGS
from hexgait.sim.model import build_model
from hexgait.sim.world import TORSO_POSE_COLUMNS, BatchWorld, EpisodeSpec

#: The observation's layout: 12 joint angles (rad), 6 touch switches (0/1), the distance
#: reading (m); with `pose`, the torso's x, y, z (m), yaw and tilt (rad) after them.
N_SENSED = len(JOINTS) + len(LEGS) + 1
N_POSE = len(TORSO_POSE_COLUMNS)


@dataclass(frozen=True)
class RewardWeights:
    """The reward of one step: `progress` x the metres walked along the start heading, minus
    `energy` x the servos' work of the step (J, `BatchWorld.work_j`), minus `fall` once when
    the torso tilts past `simulation.fall_tilt_deg` (or the physics goes unstable), minus
    `collision` once at the first contact with an obstacle."""

    progress: float = 1.0
    energy: float = 1e-3
    fall: float = 1.0
    collision: float = 1.0


def as_config(config: ExperimentConfig | str | Path | None) -> ExperimentConfig:
    """An ExperimentConfig, a config file's path (laid over the embedded default) or None (the
    embedded default)."""
    if isinstance(config, ExperimentConfig):
        return config
    if config is None or isinstance(config, str | Path):
        return load_config(config)
    raise TypeError(f"config: expected an ExperimentConfig, a path or None, got "
                    f"{type(config).__name__}")


class Episodes:
    """B episodes of the config in lockstep. `start(seeds)` builds the world (each episode's
    sensor noise, faults and randomization drawn from its seed, as `hexgait simulate` draws
    them from `config.seed`); `step(targets)` commands (B, 12) joint targets (nan: hold, as
    the controllers' commands) and lets the servos move for one recall period."""

    def __init__(self, config: ExperimentConfig, *, pose: bool = False,
                 randomize: bool | None = None, weights: RewardWeights | None = None,
                 terminate_on_collision: bool = False, nthread: int | None = None):
        self.config = config
        self.pose = pose
        self.randomize = config.randomization.in_simulate if randomize is None else randomize
        self.weights = weights or RewardWeights()
        self.terminate_on_collision = terminate_on_collision
        self.nthread = nthread
        self.model = build_model(config)  # once: every reset reuses it
        self.faults = SensorFaults.from_config(config.sensors)
        self.codec = PatternCodec.from_layout(config.layout)
        self.patterns = build_patterns(config.gaits, self.codec)
        #: (P, 12) the next angles each stored pattern commands (nan: hold)
        self.pattern_targets = self.codec.decode_next(self.patterns.matrix.astype(float))
        self.range_m = float(config.sensors.distance.window_m[1])
        heading = math.radians(config.start.heading_deg)
        self.heading = np.array([math.cos(heading), math.sin(heading)])
        self.steps = config.simulation.recall_steps
        self.phase_s = config.simulation.phase_s
        self.world: BatchWorld | None = None

    @property
    def joint_range(self) -> np.ndarray:
        """(12, 2) rad: each joint's limits in the model (what `BatchWorld.command` clamps to)."""
        m = self.model
        return np.array([m.joint(j).range for j in JOINTS])

    def start(self, seeds: Sequence[int]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        specs = [EpisodeSpec(seed=int(s), randomize=self.randomize) for s in seeds]
        w = BatchWorld(self.config, specs, nthread=self.nthread, model=self.model)
        self.world = w
        # the faults draw from each episode's own stream, as in `run_loop`
        self.processes = FaultProcesses([self.faults] * w.nsim, w.fault_rng)
        self.k = 0
        self.done = np.zeros(w.nsim, dtype=bool)
        self.last_xy = w.torso_poses()[:, :2].copy()
        self.last_work = w.work_j.copy()
        # a fall or contact while settling counts at the first step
        self.fell = np.zeros(w.nsim, dtype=bool)
        self.collided = np.zeros(w.nsim, dtype=bool)
        obs, info = self._sense()
        self.frozen_obs = obs.copy()
        return obs, info

    def _sense(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """What the controllers see at recall k: `control_step_batch`'s order of the noise
        and fault draws (the distance read, then each episode's touch and distance faults)."""
        w = self.world
        sensed = w.sense_distance()
        touch = self.processes.touch(self.k, w.touch)
        distance = self.processes.distance(sensed)
        pose = w.torso_poses()
        parts = [w.joint_angles(), touch.astype(float),
                 np.minimum(distance, self.range_m)[:, None]]  # inf: nothing within range
        if self.pose:
            parts.append(pose)
        obs = np.concatenate(parts, axis=1)
        info = {"step": np.full(w.nsim, self.k), "pose": pose, "distance_m": distance,
                "touch_reversed": np.logical_xor(touch, w.touch), "target": w.target.copy()}
        return obs, info

    def step(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray, dict[str, np.ndarray]]:
        w = self.world
        ids = np.flatnonzero(~self.done & w.active)
        w.command(np.asarray(targets, dtype=float)[ids], ids)
        w.wait(self.phase_s)
        self.k += 1
        obs, info = self._sense()
        xy = info["pose"][:, :2]
        # MuJoCo resets a world that blew up: its last sensed state stands, with no progress
        blown = w.unstable & ~self.done
        progress = np.where(blown, 0.0, (xy - self.last_xy) @ self.heading)
        work = w.work_j - self.last_work
        fell_now = (w.fell | w.unstable) & ~self.fell
        hit_now = w.collided & ~self.collided
        q = self.weights
        reward = (q.progress * progress - q.energy * work - q.fall * fell_now
                  - q.collision * hit_now)
        terminated = w.fell | w.unstable
        if self.terminate_on_collision:
            terminated = terminated | w.collided
        truncated = np.full(w.nsim, self.k >= self.steps) & ~terminated
        # an episode that ended stays where it ended: no reward, the same observation
        reward = np.where(self.done, 0.0, reward)
        obs = np.where((self.done | blown)[:, None], self.frozen_obs, obs)
        self.frozen_obs = obs.copy()
        self.last_xy, self.last_work = xy.copy(), w.work_j.copy()
        self.fell, self.collided = w.fell | w.unstable, w.collided.copy()
        info.update(progress_m=progress, work_j=work, fell=w.fell.copy(),
                    collided=w.collided.copy(), unstable=w.unstable.copy())
        self.done |= terminated | truncated
        return obs, reward, terminated, truncated, info
