"""Batched episodes give exactly what the same episodes give one at a time."""

import numpy as np

from hexgait.gait.controller import run_loop
from hexgait.gait.memory import GaitMemory
from hexgait.gait.sensors import TouchFaults
from hexgait.sim.robot import SimRobot
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import EpisodeSpec


def _alone(config, memory, spec, steps):
    robot = SimRobot(config, spec)
    records = run_loop(robot, memory, steps, config.simulation.phase_s, spec.faults,
                       robot.fault_rng)
    return records, robot.path


def test_batch_equals_one_at_a_time(config, memory):
    rng = np.random.default_rng(3)
    specs = [
        EpisodeSpec(seed=0),
        EpisodeSpec(seed=1, faults=TouchFaults(2, 1)),
        EpisodeSpec(seed=2, faults=TouchFaults(1, 3, ("R2",))),
        EpisodeSpec(seed=3, joint_angles=rng.uniform(-0.5, 0.5, 12), drop_m=0.02),
    ]
    steps = 12
    for threads in (1, 2):
        batch = run_episodes(config, specs, memory, steps=steps, nthread=threads)
        for i, spec in enumerate(specs):
            records, path = _alone(config, memory, spec, steps)
            assert [r.pattern for r in records] == [
                memory.pattern_name(int(s.patterns[i])) for s in batch.steps]
            np.testing.assert_array_equal([r.similarity for r in records],
                                          [s.similarity[i] for s in batch.steps])
            np.testing.assert_array_equal([r.x for r in records],
                                          [s.pose[i, 0] for s in batch.steps])
            np.testing.assert_array_equal(path, batch.world.path(i))


def test_faults_change_the_walk_but_not_the_noise(config):
    memory = GaitMemory.from_config(config)
    specs = [EpisodeSpec(seed=5), EpisodeSpec(seed=5, faults=TouchFaults(3, 1))]
    run = run_episodes(config, specs, memory, steps=10, nthread=1)
    reversed_counts = [int(s.reversed[1].sum()) for s in run.steps]
    assert reversed_counts == [3] * 10
    assert all(int(s.reversed[0].sum()) == 0 for s in run.steps)
    # the faulty episode sees touch states that differ from the healthy one's
    assert any((s.touch[0] != s.touch[1]).any() for s in run.steps)
