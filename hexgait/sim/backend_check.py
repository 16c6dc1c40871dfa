"""Checking a physics backend against `mujoco.batch`, episode for episode (docs/physics.md):
the same episodes with the same closed loop on `MujocoBatch` and on a candidate
`PhysicsBackend`, and how far each episode drifted between the two."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.sim.model import build_model
from hexgait.sim.physics import BackendFactory, mujoco_batch
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec


@dataclass(frozen=True)
class EpisodeDrift:
    """How far one episode on a candidate backend drifted from the same episode on
    `MujocoBatch`: the largest torso-path gap (m, over the path samples both have), the
    largest heading gap (rad), how many recalls completed a different pattern, and whether
    both ended the same way (fell, collided, unstable and the number of path samples)."""

    episode: int
    path_m: float
    heading_rad: float
    pattern_steps: int
    same_outcome: bool

    def within(self, path_m: float, heading_rad: float, pattern_steps: int = 0) -> bool:
        return (self.same_outcome and self.path_m <= path_m
                and self.heading_rad <= heading_rad and self.pattern_steps <= pattern_steps)


def compare_backends(config: ExperimentConfig, episodes: Sequence[EpisodeSpec],
                     candidate: BackendFactory, *,
                     steps: int | None = None, nthread: int | None = None,
                     model: mujoco.MjModel | None = None) -> list[EpisodeDrift]:
    """Run `episodes` (EpisodeSpec) of `config` with the closed loop on `MujocoBatch` and on
    `candidate`, and measure each episode's drift between the two (EpisodeDrift). A CPU
    backend doing MuJoCo's arithmetic drifts by exactly 0; a GPU one (float32, another
    solver) by what its `within` tolerances must then be argued for."""
    model = model if model is not None else build_model(config)
    runs = [run_episodes(config, episodes, steps=steps, nthread=nthread, model=model,
                         backend=backend) for backend in (mujoco_batch, candidate)]
    reference, other = (r.world for r in runs)
    drifts = []
    for i in range(len(episodes)):
        a, b = reference.path(i), other.path(i)
        n = min(len(a), len(b))
        gap = float(np.abs(a[:n, 1:3] - b[:n, 1:3]).max(initial=0.0))
        heading = np.angle(np.exp(1j * (a[:n, 3] - b[:n, 3])))
        patterns = sum(int(sa.patterns[i] != sb.patterns[i])
                       for sa, sb in zip(runs[0].steps, runs[1].steps, strict=False))
        outcome = all(bool(getattr(reference, k)[i]) == bool(getattr(other, k)[i])
                      for k in ("fell", "collided", "unstable")) and len(a) == len(b)
        drifts.append(EpisodeDrift(i, gap, float(np.abs(heading).max(initial=0.0)), patterns,
                                   outcome))
    return drifts
