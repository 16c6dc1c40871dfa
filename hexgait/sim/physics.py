"""The seam between the batch world and the physics that steps it.

`BatchWorld` (hexgait.sim.world) talks to physics only through `PhysicsBackend`: B
simulations of one model, host arrays the world reads and writes between calls, and four
calls (reset to a keyframe, forward, step N, per-simulation model fields). `MujocoBatch`, on
`mujoco.batch.Batch`, is the one implementation. A GPU batch (MuJoCo Warp, MJX) fits behind
the same interface: keep device arrays, copy the host `qpos`/`ctrl` in before a call and the
readouts out after it. `hexgait.sim.backend_check.compare_backends` runs the same episodes on
a candidate backend and on `MujocoBatch` and reports, episode for episode, how far they
drift apart: the check any new backend must pass before its numbers are trusted
(docs/physics.md).

The contract, which `MujocoBatch` meets and tests/test_physics.py checks of a second
implementation (one `mujoco.MjData` per simulation, tests/naive.py):

- `qpos` (B, nq) and `ctrl` (B, nu) are the simulations' state: a write is the state at the
  next call;
- `sensordata`, `geom_xpos`, `actuator_force`, `actuator_velocity` are read-only readouts,
  current after each call at the state it left (position and velocity stages); a backend
  may make `geom_xpos`, the largest (ngeom x 3 a simulation) and needed only for obstacles
  and rough ground, current only once it has been read: the world reads it before its first
  call when it needs it, and not at all otherwise;
- `warning` (B, mjNWARNING, 2) holds MuJoCo's warning counters (number, last info): a
  simulation whose instability counters rise has blown up;
- `step(nstep, ids)` advances the simulations in `ids` (None: all) by `nstep` physics steps
  and returns the ids of those that raised (they keep their state from before the call);
- `model_field(name)` gives a model field per-simulation values, (B, ...), writable, before
  the first step;
- `state()` / `set_state(rows)`: the full integration state (mjSTATE_INTEGRATION) per
  simulation, to replay or compare from the same start."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import mujoco
import mujoco.batch
import numpy as np

#: The readouts every backend refreshes after each call, by MjData field name.
READOUTS = ("sensordata", "geom_xpos", "actuator_force", "actuator_velocity")
#: The state every backend keeps and accepts writes to between calls.
STATE = ("qpos", "ctrl")
#: The model fields the world varies per simulation (`randomization`).
MODEL_FIELDS = ("actuator_gainprm", "actuator_biasprm", "geom_friction")


@runtime_checkable
class PhysicsBackend(Protocol):
    """B simulations of one model (see the module's description for the contract)."""

    model: mujoco.MjModel
    qpos: np.ndarray
    ctrl: np.ndarray
    sensordata: np.ndarray
    geom_xpos: np.ndarray
    actuator_force: np.ndarray
    actuator_velocity: np.ndarray
    warning: np.ndarray

    @property
    def nsim(self) -> int: ...

    def reset(self, keyframe: int) -> None:
        """Every simulation to the model's keyframe, no forward stages (writes follow)."""

    def forward(self) -> None:
        """The position and velocity stages (and sensors) at the current state."""

    def step(self, nstep: int, ids: np.ndarray | None = None) -> np.ndarray:
        """`nstep` physics steps of the simulations `ids` (None: all); the ids that raised."""

    def model_field(self, name: str) -> np.ndarray:
        """(B, ...) writable per-simulation values of a model field (one of MODEL_FIELDS)."""

    def state(self) -> np.ndarray:
        """(B, nstate) a copy of every simulation's integration state."""

    def set_state(self, rows: np.ndarray) -> None:
        """Every simulation's integration state from `rows` (B, nstate)."""


#: Makes a backend: (model, simulations, threads) -> PhysicsBackend.
BackendFactory = Callable[[mujoco.MjModel, int, int], PhysicsBackend]


class MujocoBatch:
    """`PhysicsBackend` on `mujoco.batch.Batch`: the simulations stepped on a thread pool,
    one persistent MjData each, bit-identical to a loop over one MjData per simulation."""

    def __init__(self, model: mujoco.MjModel, nsim: int, nthread: int):
        self.model = model
        self.batch = mujoco.batch.Batch(model, nsim, min(nthread, nsim), persistent=True)
        self.qpos = self.batch.bind("qpos")
        self.ctrl = self.batch.bind("ctrl")
        self.sensordata = self.batch.bind("sensordata")
        self.actuator_force = self.batch.bind("actuator_force")
        self.actuator_velocity = self.batch.bind("actuator_velocity")
        self.warning = self.batch.warning

    @functools.cached_property
    def geom_xpos(self) -> np.ndarray:
        # bound when first read: a bound output is copied out of every simulation after
        # every call, ~1 KB a simulation a chunk here, which a world without obstacles or
        # rough ground never reads (docs/benchmarks.md: 0.912 -> 0.964 of the bare replay)
        return self.batch.bind("geom_xpos")

    @property
    def nsim(self) -> int:
        return self.batch.nsim

    def reset(self, keyframe: int) -> None:
        self.batch.reset(keyframe=keyframe, stage=mujoco.mjtStage.mjSTAGE_NONE)

    def forward(self) -> None:
        self.batch.forward()

    def step(self, nstep: int, ids: np.ndarray | None = None) -> np.ndarray:
        # mjSTAGE_VEL: sensors current at the new state; a persistent batch continues its
        # next step from those stages, so this costs nothing extra
        try:
            self.batch.step(ids=ids, nstep=nstep, stage=mujoco.mjtStage.mjSTAGE_VEL)
        except mujoco.batch.SimulationError as exc:
            return np.asarray(exc.ids, dtype=int)
        return np.zeros(0, dtype=int)

    def model_field(self, name: str) -> np.ndarray:
        return self.batch.expand(name)

    def state(self) -> np.ndarray:
        return self.batch.state.copy()

    def set_state(self, rows: np.ndarray) -> None:
        self.batch.state[:] = rows


def mujoco_batch(model: mujoco.MjModel, nsim: int, nthread: int) -> MujocoBatch:
    """The default `BackendFactory`."""
    return MujocoBatch(model, nsim, nthread)
