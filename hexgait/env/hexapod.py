"""`HexapodEnv` (`hexgait/Hexapod-v0`, `hexgait/HexapodPattern-v0`) and `HexapodVectorEnv`, its
batch on one `BatchWorld`: the Gymnasium faces of `hexgait.env.core.Episodes` (docs/gym.md)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hexgait.config import ExperimentConfig
from hexgait.env.core import N_POSE, Episodes, RewardWeights, as_config
from hexgait.names import JOINTS, LEGS

_SEED_LIMIT = 2**31  # the episode seeds drawn from np_random: any int a config's seed takes


def _episodes(config: ExperimentConfig | str | Path | None, pose: bool, randomize: bool | None,
              weights: RewardWeights | None, terminate_on_collision: bool,
              nthread: int | None) -> Episodes:
    return Episodes(as_config(config), pose=pose, randomize=randomize, weights=weights,
                    terminate_on_collision=terminate_on_collision, nthread=nthread)


def _spaces(core: Episodes, discrete: bool) -> tuple[spaces.Box, spaces.Space]:
    """The observation (float64, so the controllers see the physics' own numbers) and the
    action: the 12 joint targets within the model's limits, or a stored pattern's index."""
    n, legs = len(JOINTS), len(LEGS)
    low = [np.full(n, -math.pi), np.zeros(legs), [0.0]]
    high = [np.full(n, math.pi), np.ones(legs), [core.range_m]]
    if core.pose:
        low.append([-np.inf, -np.inf, -np.inf, -math.pi, 0.0])
        high.append([np.inf, np.inf, np.inf, math.pi, math.pi])
    observation = spaces.Box(np.concatenate(low), np.concatenate(high), dtype=np.float64)
    assert observation.shape[0] == len(JOINTS) + len(LEGS) + 1 + (N_POSE if core.pose else 0)
    if discrete:
        return observation, spaces.Discrete(len(core.patterns.names))
    r = core.joint_range
    return observation, spaces.Box(r[:, 0], r[:, 1], dtype=np.float64)


def _targets(core: Episodes, action: Any, discrete: bool) -> np.ndarray:
    """(B, 12) joint targets of a batch of actions (a pattern's next angles; nan: hold)."""
    if discrete:
        index = np.asarray(action, dtype=int).reshape(-1)
        if ((index < 0) | (index >= len(core.patterns.names))).any():
            raise ValueError(f"action: pattern index {index.tolist()} outside 0.."
                             f"{len(core.patterns.names) - 1}")
        return core.pattern_targets[index]
    targets = np.asarray(action, dtype=float)
    if targets.shape[-1:] != (len(JOINTS),) or targets.ndim > 2 or np.isinf(targets).any():
        raise ValueError(f"action: expected {len(JOINTS)} finite joint targets (rad; nan: "
                         f"hold) per episode, got shape {targets.shape}"
                         + (" with an inf" if np.isinf(targets).any() else ""))
    return targets.reshape(-1, len(JOINTS))


class HexapodEnv(gym.Env):
    """One episode of a hexgait config, one recall period a step (docs/gym.md).

    `config`: an ExperimentConfig, a config file or None (the embedded default); `pose`: the
    torso's pose after the sensed values; `discrete`: the action is a stored pattern's index;
    `randomize`: draw the config's `randomization` per episode (None: as `hexgait simulate`,
    `randomization.in_simulate`); `weights`: the reward's (`RewardWeights`);
    `terminate_on_collision`: end the episode at the first contact with an obstacle."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Gymnasium's attribute)

    def __init__(self, config: ExperimentConfig | str | Path | None = None, *,
                 pose: bool = False, discrete: bool = False, randomize: bool | None = None,
                 weights: RewardWeights | None = None, terminate_on_collision: bool = False,
                 nthread: int | None = 1):
        self.core = _episodes(config, pose, randomize, weights, terminate_on_collision,
                              nthread)
        self.discrete = discrete
        self.observation_space, self.action_space = _spaces(self.core, discrete)
        self.metadata = {"render_modes": [], "render_fps": 1.0 / self.core.phase_s}

    @property
    def world(self):
        """The episode's `BatchWorld` (of one): its path, motion and records."""
        return self.core.world

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """`seed`: the episode's (the one `hexgait simulate` runs with `config.seed` = seed);
        None: drawn from `np_random`."""
        super().reset(seed=seed)
        episode = seed if seed is not None else int(self.np_random.integers(_SEED_LIMIT))
        obs, info = self.core.start([episode])
        return obs[0], _first(info)

    def step(self, action):
        if self.core.world is None:
            raise RuntimeError("step: call reset() first")
        obs, reward, terminated, truncated, info = self.core.step(
            _targets(self.core, action, self.discrete))
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), _first(info)


def _first(info: dict[str, np.ndarray]) -> dict[str, Any]:
    return {k: (v[0].copy() if np.ndim(v) > 1 else v[0].item()) for k, v in info.items()}


class HexapodVectorEnv(VectorEnv):
    """`num_envs` episodes of one config in one batch of the physics (`BatchWorld`), each the
    episode of `HexapodEnv` with the same seed. The batch runs in lockstep: an episode that
    ends stays ended (its observation frozen, reward 0) until `reset()`, which starts all of
    them (autoreset_mode DISABLED). `reset(seed=s)`: the episodes' seeds are s, s+1, ...;
    a list gives each its own."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.DISABLED}  # noqa: RUF012

    def __init__(self, num_envs: int, config: ExperimentConfig | str | Path | None = None, *,
                 pose: bool = False, discrete: bool = False, randomize: bool | None = None,
                 weights: RewardWeights | None = None, terminate_on_collision: bool = False,
                 nthread: int | None = None):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: {num_envs!r} is not a positive integer")
        self.num_envs = num_envs
        self.core = _episodes(config, pose, randomize, weights, terminate_on_collision,
                              nthread)
        self.discrete = discrete
        self.single_observation_space, self.single_action_space = _spaces(self.core, discrete)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = {"autoreset_mode": AutoresetMode.DISABLED, "render_modes": []}

    @property
    def world(self):
        return self.core.world

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        mask = (options or {}).get("reset_mask")
        if mask is not None and not np.all(mask):
            raise ValueError("options.reset_mask: the batch restarts as a whole; pass no "
                             "mask or all True")
        if isinstance(seed, int) or seed is None:
            super().reset(seed=seed)
            seeds = ([seed + i for i in range(self.num_envs)] if seed is not None
                     else [None] * self.num_envs)
        else:
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: {len(seed)} seeds for {self.num_envs} envs")
            super().reset(seed=seed[0])
            seeds = list(seed)
        seeds = [s if s is not None else int(self.np_random.integers(_SEED_LIMIT))
                 for s in seeds]
        return self.core.start(seeds)

    def step(self, actions):
        if self.core.world is None:
            raise RuntimeError("step: call reset() first")
        return self.core.step(_targets(self.core, actions, self.discrete))
