"""The config's controllers as policies of `hexgait.env`: the Associatron's `GaitMemory` or a
baseline (`controller.kind`, `build_controller`) completing the observation into the action
it would command, so that an episode through the environment is the episode of `hexgait
simulate` (tests/test_env.py)."""

from __future__ import annotations

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.env.core import as_config
from hexgait.gait.baselines import build_controller
from hexgait.gait.controller import GaitController
from hexgait.gait.patterns import RobotState
from hexgait.names import JOINTS, LEGS


class ControllerPolicy:
    """`policy(obs)` -> the 12 joint targets the controller commands for that observation
    (one, or a batch (B, n) of the vector env). `reset(info)` at each episode's start, with
    reset's info: the controller's state starts over and the held targets are the world's
    (a controller's nan means hold, which a Box action cannot say: the policy fills it with
    the target it holds, which is what the robot's clamp does with a nan)."""

    def __init__(self, config: ExperimentConfig | str | None = None,
                 controller: GaitController | None = None):
        config = as_config(config)
        self.controller = controller or build_controller(config)
        self.range_m = float(config.sensors.distance.window_m[1])
        self.held: np.ndarray | None = None
        self.completions: list = []  # each step's Completion(s): pattern, similarity, ...

    def reset(self, info: dict) -> None:
        target = np.asarray(info["target"], dtype=float)
        self.controller.reset(1 if target.ndim == 1 else len(target))
        self.held = target.copy()
        self.completions = []

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.held is None:
            raise RuntimeError("policy: call reset(info) with the env's reset info first")
        obs = np.asarray(obs, dtype=float)
        n, legs = len(JOINTS), len(LEGS)
        angles, touch = obs[..., :n], obs[..., n:n + legs] > 0.5
        # the observation caps "nothing within range" at the range; the controller reads inf
        distance = obs[..., n + legs]
        distance = np.where(distance >= self.range_m, np.inf, distance)
        c = self.controller
        if obs.ndim == 1:
            done = c.complete(RobotState(angles, touch, float(distance)))
        else:
            done = c.complete_batch(angles, touch, distance)
        self.completions.append(done)
        command = done.command(c.codec)
        # the world clamps to the joint limits: so do the held targets
        self.held = np.where(np.isnan(command), self.held, command)
        return self.held.copy()
