"""The physics seam: the batch world runs on any `PhysicsBackend`, and `compare_backends`
tells, episode for episode, whether a candidate backend gives mujoco.batch's numbers. The
candidate here is tests/naive.py's loop over one MjData per simulation (mujoco.batch
promises bit-identical results to it), and the same loop with a 2 % longer timestep, which
the check must catch."""

from __future__ import annotations

import naive
import numpy as np
import pytest

from hexgait.config import default_config
from hexgait.gait.sensors import SensorFaults, TouchFaults
from hexgait.sim.backend_check import compare_backends
from hexgait.sim.model import build_model
from hexgait.sim.physics import MujocoBatch, PhysicsBackend
from hexgait.sim.world import BatchWorld, EpisodeSpec


@pytest.fixture(scope="module")
def setup():
    config = default_config()
    model = build_model(config)
    specs = [EpisodeSpec(seed=s, randomize=True,
                         faults=SensorFaults(TouchFaults(s % 3, 2)))
             for s in range(3)]
    return config, model, specs


def test_both_backends_meet_the_protocol(setup):
    _, model, _ = setup
    assert isinstance(MujocoBatch(model, 2, 1), PhysicsBackend)
    assert isinstance(naive.SerialMjData(model, 2), PhysicsBackend)


def test_a_loop_of_mjdata_gives_mujoco_batch_numbers_episode_for_episode(setup):
    config, model, specs = setup
    drifts = compare_backends(config, specs, naive.SerialMjData, steps=5, nthread=2,
                              model=model)
    assert [d.episode for d in drifts] == [0, 1, 2]
    for d in drifts:
        assert (d.path_m, d.heading_rad, d.pattern_steps, d.same_outcome) == (0.0, 0.0, 0, True)
        assert d.within(0.0, 0.0)


def test_a_backend_with_other_physics_is_caught(setup):
    config, model, specs = setup

    def longer_steps(m, nsim, nthread):
        return naive.SerialMjData(m, nsim, nthread, timestep_scale=1.02)

    drifts = compare_backends(config, specs, longer_steps, steps=5, model=model)
    assert all(d.path_m > 1e-4 for d in drifts)
    assert not any(d.within(1e-5, 1e-5) for d in drifts)


def test_world_state_round_trips_through_the_backend(setup):
    """state()/set_state(): a replay from a recorded start continues identically."""
    config, model, specs = setup
    world = BatchWorld(config, specs[:2], nthread=1, model=model)
    start = world.physics.state()
    world.wait(0.05)
    after = world.qpos.copy()
    world.physics.set_state(start)
    world.physics.forward()
    world.wait(0.05)
    np.testing.assert_array_equal(world.qpos, after)
