"""hexgait.env: B episodes as one HexapodVectorEnv batch against B single HexapodEnv episodes,
each step holding the servos' targets (docs/gym.md).
`HEXGAIT_THREADS=1 python benchmarks/bench_env.py`."""

import time

import numpy as np

import hexgait
from hexgait.env import HexapodEnv, HexapodVectorEnv

B, STEPS = 16, 40
config = hexgait.with_overrides(hexgait.default_config(), {"simulation.recall_steps": STEPS})
vec = HexapodVectorEnv(B, config, nthread=1)
single = HexapodEnv(config)

started = time.perf_counter()
vec.reset(seed=0)
for _ in range(STEPS):
    vec.step(np.tile(vec.world.target[0], (B, 1)))
batched = time.perf_counter() - started

started = time.perf_counter()
for i in range(B):
    single.reset(seed=i)
    for _ in range(STEPS):
        single.step(single.world.target[0])
alone = time.perf_counter() - started
print(f"{B} episodes x {STEPS} steps: vector {batched:.2f} s, single envs {alone:.2f} s")
