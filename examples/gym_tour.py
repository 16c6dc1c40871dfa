"""A worked example of `hexgait.env`, the Gymnasium environment (docs/gym.md). Run it as a
script: `python examples/gym_tour.py [RECALL_STEPS]` (needs the `gym` extra:
`pip install -e '.[gym]'`).

1. a random policy on `hexgait/Hexapod-v0`, 2. the Associatron as a policy through the same
environment (the walk of `hexgait simulate`, to the last bit), 3. a batch of episodes in one
physics batch (the vector form), 4. the discrete variant: a stored pattern a step."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np

import hexgait
import hexgait.env  # registers hexgait/Hexapod-v0 and hexgait/HexapodPattern-v0
from hexgait.env.policies import ControllerPolicy

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 40
config = hexgait.with_overrides(hexgait.default_config(), {"simulation.recall_steps": steps})


def episode(env, policy, seed):
    """One episode; returns the summed reward, the steps and the last info."""
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset(info)
    total, n, ended = 0.0, 0, False
    while not ended:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total, n, ended = total + reward, n + 1, terminated or truncated
    return total, n, info


# -- 1. a random policy ------------------------------------------------------------------------
env = gym.make("hexgait/Hexapod-v0", config=config)
print("observation:", env.observation_space)
print("action:", env.action_space)
env.action_space.seed(0)
total, n, info = episode(env, lambda _obs: env.action_space.sample(), seed=config.seed)
print(f"random policy: {n} steps, reward {total:.3f}, ended at x = {info['pose'][0]:.3f} m, "
      f"fell: {info['fell']}")

# -- 2. the Associatron as a policy: the numbers of `hexgait simulate` -------------------------
policy = ControllerPolicy(config)  # controller.kind: the memory here, tripod or cpg likewise
total, n, info = episode(env, policy, seed=config.seed)
result = hexgait.run_episode(config)
same = np.array_equal(env.unwrapped.world.path(0), result.path)
print(f"Associatron: {n} steps, collided: {info['collided']}"
      f", reward {total:.3f} (m along the heading, less the energy "
      f"cost), ended at x = {info['pose'][0]:.3f} m; the torso path equals run_episode's: "
      f"{same}")

# -- 3. the vector form: 4 episodes (seeds s .. s+3) in one batch of the physics ---------------
vec = gym.make_vec("hexgait/Hexapod-v0", num_envs=4, vectorization_mode="vector_entry_point",
                   config=config, randomize=True)
batch = ControllerPolicy(config)
obs, info = vec.reset(seed=100)
batch.reset(info)
totals, ended = np.zeros(4), np.zeros(4, dtype=bool)
while not ended.all():
    obs, reward, terminated, truncated, info = vec.step(batch(obs))
    totals += reward
    ended |= terminated | truncated
print("Associatron on 4 randomized robots, rewards:", np.round(totals, 3).tolist())

# -- 4. the discrete variant: the action is the index of a stored pattern ----------------------
pattern_env = gym.make("hexgait/HexapodPattern-v0", config=config)
names = pattern_env.unwrapped.core.patterns.names
cycle = iter(range(10**9))  # walk the forward gait's patterns in order: F1, F2, F3, F4, F1 ...
total, n, info = episode(pattern_env, lambda _obs: next(cycle) % 4, seed=config.seed)
# blind to the distance, it walks into the box the Associatron turns away from
print(f"patterns {list(names[:4])} in turn: {n} steps, reward {total:.3f}, collided: "
      f"{info['collided']}")
