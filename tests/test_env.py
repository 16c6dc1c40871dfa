"""hexgait.env: the Gymnasium environment (docs/gym.md): check_env, the controllers through it
give `hexgait simulate`'s numbers, seeding, the vector form against single envs, the reward."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from hexgait.config import load_config, with_overrides  # noqa: E402
from hexgait.env import ENV_ID, PATTERN_ENV_ID, HexapodEnv, HexapodVectorEnv  # noqa: E402
from hexgait.env.policies import ControllerPolicy  # noqa: E402
from hexgait.study.experiments.simulate import run_episode  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SHORT = {"simulation.recall_steps": 12}
#: obstacle, a turn, touch and distance faults and randomization: every stream of an episode
FAULTY = {"simulation.recall_steps": 40, "sensors.touch_faults.reversed": 1,
          "sensors.touch_faults.interval_steps": 3, "sensors.distance_faults.dropout_rate": 0.2,
          "randomization.in_simulate": True}


def _config(path: str | None, overrides: dict):
    return with_overrides(load_config(REPO / path if path else None), overrides)


def _through_env(config, policy_config=None):
    env = HexapodEnv(config)
    obs, info = env.reset(seed=config.seed)
    env.settle_work = env.world.work_j[0]  # the servos' work standing up: before step 0
    policy = ControllerPolicy(config)
    policy.reset(info)
    poses, rewards, ended = [info["pose"]], [], False
    while not ended:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        poses.append(info["pose"])
        rewards.append(reward)
        ended = terminated or truncated
    return env, policy, np.array(poses), np.array(rewards)


@pytest.mark.parametrize("path, overrides", [
    (None, SHORT), ("configs/controllers/tripod.yaml", SHORT),
    ("configs/controllers/cpg.yaml", SHORT), (None, FAULTY),
    ("configs/worlds/mixed_course.yaml", {"simulation.recall_steps": 20})],
    ids=["associatron", "tripod", "cpg", "associatron-faults-obstacle-randomized",
         "associatron-mixed-terrain"])
def test_the_controllers_through_the_env_walk_simulates_path(path, overrides):
    config = _config(path, overrides)
    result = run_episode(config)
    env, policy, poses, rewards = _through_env(config)
    steps = config.simulation.recall_steps
    assert len(rewards) == len(result.records) == steps
    records = np.array([[r.x, r.y, r.yaw] for r in result.records])
    # the same arithmetic in the same order: equal to the last bit, not within a tolerance
    np.testing.assert_array_equal(poses[:steps][:, [0, 1, 3]], records)
    np.testing.assert_array_equal(env.world.path(0), result.path)
    assert [policy.controller.pattern_name(c.nearest) for c in policy.completions] == [
        r.pattern for r in result.records]
    assert bool(env.world.collided[0]) == result.summary.collided
    # the reward's progress adds up to the walk along the start heading (180 deg: -x)
    start, end = poses[0], poses[-1]
    work = env.world.work_j[0] - env.settle_work
    assert work > 0
    assert sum(rewards) == pytest.approx(-(end[0] - start[0]) - 1e-3 * work, abs=1e-12)


def test_the_policy_on_the_vector_env_walks_each_seeds_simulate_path():
    config = _config(None, {**FAULTY, "simulation.recall_steps": 12})
    vec = HexapodVectorEnv(2, config)
    obs, info = vec.reset(seed=[7, 8])
    policy = ControllerPolicy(config)
    policy.reset(info)
    ended = np.zeros(2, dtype=bool)
    while not ended.all():
        obs, _, terminated, truncated, _ = vec.step(policy(obs))
        ended |= terminated | truncated
    for i, seed in enumerate((7, 8)):
        result = run_episode(with_overrides(config, {"seed": seed}))
        np.testing.assert_array_equal(vec.world.path(i), result.path)
    assert not np.array_equal(vec.world.path(0), vec.world.path(1))


def test_the_faulty_episode_turns_and_sees_nothing_beyond_range():
    config = _config(None, FAULTY)
    _env, policy, _poses, _ = _through_env(config)
    gaits = [policy.controller.gait_name(c.nearest) for c in policy.completions]
    assert "turn_left" in gaits and gaits[0] == "forward"


@pytest.mark.parametrize("env_id, pose", [(ENV_ID, False), (ENV_ID, True),
                                          (PATTERN_ENV_ID, False)])
def test_check_env_passes(env_id, pose):
    env = gym.make(env_id, config=_config(None, SHORT), pose=pose)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the advice about unbounded and unnormalised boxes
        check_env(env.unwrapped)
    assert env.observation_space.shape == ((19 + 5,) if pose else (19,))
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs) and np.isfinite(obs).all()
    assert obs[18] <= 0.80  # the distance capped at the sensor's window


def _episode(env, seed, actions_seed=11):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(actions_seed)
    out = [obs]
    for _ in range(6):
        obs, reward, *_ = env.step(env.action_space.sample())
        out.append(np.append(obs, reward))
    return out


def test_the_same_seed_gives_the_same_episode_and_reset_draws_from_np_random():
    env = HexapodEnv(_config(None, SHORT), randomize=True)
    a, b, c = _episode(env, 4), _episode(env, 4), _episode(env, 5)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])  # randomization and noise follow the seed
    env.reset(seed=9)
    first = [env.reset()[0] for _ in range(2)]
    env.reset(seed=9)
    again = [env.reset()[0] for _ in range(2)]
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first[0], first[1])


@pytest.mark.parametrize("discrete", [False, True])
def test_the_vector_env_is_the_single_envs_in_one_batch(discrete):
    config = _config(None, {"simulation.recall_steps": 5})
    vec = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                       config=config, randomize=True, discrete=discrete)
    assert isinstance(vec, HexapodVectorEnv) and vec.world is None
    single = HexapodEnv(config, randomize=True, discrete=discrete)
    vec.action_space.seed(2)
    actions = [vec.action_space.sample() for _ in range(5)]
    batch = [vec.reset(seed=20)[0]]
    flags = []
    for a in actions:
        obs, reward, _terminated, truncated, _ = vec.step(a)
        batch.append(np.column_stack([obs, reward]))
        flags.append(truncated)
    assert vec.world.nsim == 3
    assert flags[-1].all() and not np.any(flags[:-1])
    for i in range(3):
        rows = [single.reset(seed=20 + i)[0]]
        for a in actions:
            obs, reward, *_ = single.step(a[i])
            rows.append(np.append(obs, reward))
        for k, row in enumerate(rows):
            np.testing.assert_array_equal(batch[k][i], row)


def test_a_fall_terminates_with_its_penalty_and_the_energy_costs():
    config = _config(None, {"simulation.recall_steps": 5, "simulation.fall_tilt_deg": 0.01})
    env = HexapodEnv(config, weights=None)
    env.reset(seed=1)
    target = env.world.target[0].copy()
    _, reward, terminated, truncated, info = env.step(target)
    assert terminated and not truncated and info["fell"]
    assert reward == pytest.approx(info["progress_m"] - 1e-3 * info["work_j"] - 1.0)
    assert info["work_j"] > 0


def test_a_collision_can_end_the_episode():
    config = _config(None, {"simulation.recall_steps": 30,
                            "world.obstacles": [{"center": [-0.2, 0.0], "size": [0.1, 0.6]}]})
    env = HexapodEnv(config, terminate_on_collision=True)
    obs, info = env.reset(seed=1)
    policy = ControllerPolicy(config)
    policy.reset(info)
    rewards, ended, steps = [], False, 0
    while not ended:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(reward)
        ended, steps = terminated or truncated, steps + 1
    assert terminated and info["collided"] and steps < 30
    assert rewards[-1] < -0.9  # the collision's penalty of 1


def test_bad_actions_and_configs_are_one_line_errors():
    env = HexapodEnv(_config(None, SHORT), discrete=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: pattern index \[99\] outside 0..7"):
        env.step(99)
    box = HexapodEnv(_config(None, SHORT))
    box.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: expected 12 finite joint targets .* got "
                                         r"shape \(5,\)$"):
        box.step(np.zeros(5))
    with pytest.raises(ValueError, match="with an inf"):
        box.step(np.full(12, np.inf))
    with pytest.raises(RuntimeError, match=r"step: call reset\(\) first"):
        HexapodEnv(_config(None, SHORT)).step(np.zeros(12))
    with pytest.raises(TypeError, match="config: expected an ExperimentConfig"):
        HexapodEnv(config=3)
    with pytest.raises(ValueError, match="num_envs: 0 is not a positive integer"):
        HexapodVectorEnv(0)


def test_hexgait_imports_without_gymnasium_and_env_names_the_extra():
    code = ("import sys; sys.modules['gymnasium'] = None; import hexgait, hexgait.config\n"
            "try:\n    import hexgait.env\nexcept ImportError as e:\n    print(e)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)}, check=True)
    assert out.stdout.strip() == "hexgait.env needs Gymnasium: pip install 'hexgait[gym]'"


def test_the_gym_tour_runs_and_the_associatron_reproduces_run_episode():
    out = subprocess.run([sys.executable, str(REPO / "examples" / "gym_tour.py"), "40"],
                         capture_output=True, text=True, check=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    lines = out.stdout.splitlines()
    assert any(line.startswith("random policy: 40 steps") for line in lines)
    assert any(line.startswith("Associatron: 40 steps, collided: False") and
               line.endswith("the torso path equals run_episode's: True") for line in lines)
    assert any("in turn: 40 steps" in line and line.endswith("collided: True")
               for line in lines)


def test_a_vector_episode_that_ended_stays_ended_until_reset():
    config = _config(None, {"simulation.recall_steps": 5, "simulation.fall_tilt_deg": 0.01})
    vec = HexapodVectorEnv(2, config)
    vec.reset(seed=0)
    hold = vec.world.target.copy()
    first = vec.step(hold)
    second = vec.step(hold)
    assert first[2].all() and second[2].all()  # terminated: the fall
    np.testing.assert_array_equal(second[0], first[0])  # the observation frozen
    np.testing.assert_array_equal(second[1], [0.0, 0.0])  # no reward after the end
    with pytest.raises(ValueError, match="reset_mask: the batch restarts as a whole"):
        vec.reset(options={"reset_mask": np.array([True, False])})
    obs, _ = vec.reset(seed=0, options={"reset_mask": np.array([True, True])})
    assert not vec.core.done.any() and obs.shape == (2, 19)
