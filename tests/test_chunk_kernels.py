"""The batch world's vectorised work between physics calls against the NumPy and
one-episode-at-a-time references of tests/naive.py: bit for bit, on random inputs that
cover the branches (blow-ups, inactive episodes, hysteresis band, obstacle contact), and
for the sensors and faults, on every fault model with the episodes' own streams."""

from __future__ import annotations

import naive
import numpy as np
import pytest

from hexgait.gait.sensors import (
    DistanceFaults,
    DistanceSensors,
    FaultProcess,
    FaultProcesses,
    PrefetchedDraws,
    SensorFaults,
    TouchFaults,
)
from hexgait.sim import chunk_kernels


def _chunk_inputs(rng, nsim=37, nu=12, nq=19, nsensor=15):
    qpos = rng.standard_normal((nsim, nq))
    qpos[3, 5] = np.nan
    qpos[8, 0] = np.inf
    warning = np.zeros((nsim, 7, 2), dtype=np.int32)
    warning[5, 1, 1] = 2  # a bad qvel
    warning[6, 4, 1] = 1  # not an instability warning
    active = rng.random(nsim) > 0.15
    active[[3, 5, 8]] = True
    sensordata = rng.standard_normal((nsim, nsensor)) * 0.6
    touch_adr = np.arange(6)
    on = 0.5 * (1 + 0.1 * rng.standard_normal((nsim, 6)))
    off = 0.2 * np.ones((nsim, 6))
    sensordata[:, 0] = 0.3  # inside the band: the switch keeps its state
    return dict(active=active, unstable=np.zeros(nsim, dtype=bool), qpos=qpos, warning=warning,
                instability_warnings=np.array([0, 1, 2, 3]),
                actuator_force=rng.standard_normal((nsim, nu)) * np.exp(
                    2 * rng.standard_normal((nsim, nu))),
                actuator_velocity=rng.standard_normal((nsim, nu)), chunk_s=0.01,
                work_j=rng.random(nsim), sensordata=sensordata, touch_adr=touch_adr,
                touch_on_n=on, touch_off_n=off, touch=rng.random((nsim, 6)) > 0.5,
                obstacle_adr=np.array([12, 14]), collided=np.zeros(nsim, dtype=bool))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_after_chunk_equals_the_numpy_reference_bit_for_bit(seed):
    fast, slow = _chunk_inputs(np.random.default_rng(seed)), None
    slow = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in fast.items()}
    stopped = chunk_kernels.after_chunk(**fast)
    assert stopped == naive.after_chunk(**slow)
    assert stopped == 3  # the nan, the inf and the bad qvel; the other warning is harmless
    for key in ("active", "unstable", "work_j", "touch", "collided"):
        np.testing.assert_array_equal(fast[key], slow[key], err_msg=key)
    assert fast["collided"].any() and not fast["collided"].all()


def _torso_sensordata(rng, nsim=41):
    sensordata = rng.standard_normal((nsim, 12))
    quat = rng.standard_normal((nsim, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    quat[:3] *= 1.3  # not unit: 1 - 2(x^2 + y^2) beyond [-1, 1], where the clip acts
    quat[4] = np.nan  # a blown-up simulation's readout stays nan
    sensordata[:, 5:9] = quat
    return sensordata


@pytest.mark.parametrize("seed", [0, 1])
def test_torso_poses_and_path_samples_equal_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    sensordata = _torso_sensordata(rng)
    nsim = sensordata.shape[0]
    want = naive.torso_poses(sensordata, 1, 5)
    got = np.empty((nsim, 5))
    chunk_kernels.torso_poses(sensordata, 1, 5, got)
    np.testing.assert_array_equal(got[:, :3], want[:, :3])
    # atan2 and acos: libm's, as NumPy's loops on this machine; an AVX-512 NumPy may use
    # its own SIMD versions, which may differ in the last place
    np.testing.assert_array_max_ulp(got[:, 3:], want[:, 3:], maxulp=1)
    assert np.isnan(got[4, 3:]).all() and not np.isnan(np.delete(got, 4, axis=0)).any()
    clipped = 1 - 2 * (sensordata[:3, 6] ** 2 + sensordata[:3, 7] ** 2)
    assert (np.abs(clipped) > 1).any()  # the case covers the clip

    active = rng.random(nsim) > 0.3
    fell_fast = rng.random(nsim) > 0.8
    fell_slow = fell_fast.copy()
    row = np.full((nsim, 3), -7.0)
    tilt = 0.6
    chunk_kernels.sample_torso(sensordata, 1, 5, active, tilt, row, fell_fast)
    np.testing.assert_array_max_ulp(row, naive.sample_torso(sensordata, 1, 5, active, tilt,
                                                            fell_slow), maxulp=1)
    np.testing.assert_array_equal(fell_fast, fell_slow)
    assert fell_fast.any() and not fell_fast.all()


def test_the_fused_after_chunk_and_path_sample_equal_the_two_kernels_in_order():
    rng = np.random.default_rng(3)
    fast = _chunk_inputs(rng)
    nsim = fast["active"].shape[0]
    fast["sensordata"] = np.concatenate([fast["sensordata"], _torso_sensordata(rng, nsim)],
                                        axis=1)
    pose = dict(position_adr=16, orientation_adr=20, fall_tilt=0.6)
    slow = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in fast.items()}
    fell_fast, fell_slow = np.zeros(nsim, dtype=bool), np.zeros(nsim, dtype=bool)
    lengths_fast, lengths_slow = np.full(nsim, 4), np.full(nsim, 4)
    row_fast, row_slow = np.zeros((nsim, 3)), np.zeros((nsim, 3))
    stopped = chunk_kernels.after_chunk_sampled(**fast, **pose, fell=fell_fast,
                                                path_row=row_fast, path_lengths=lengths_fast)
    assert stopped == chunk_kernels.after_chunk(**slow) == 3
    chunk_kernels.sample_torso(slow["sensordata"], pose["position_adr"],
                               pose["orientation_adr"], slow["active"], pose["fall_tilt"],
                               row_slow, fell_slow)
    lengths_slow += slow["active"]
    for key in ("active", "unstable", "work_j", "touch", "collided"):
        np.testing.assert_array_equal(fast[key], slow[key], err_msg=key)
    np.testing.assert_array_equal(row_fast, row_slow)
    np.testing.assert_array_equal(fell_fast, fell_slow)
    np.testing.assert_array_equal(lengths_fast, lengths_slow)
    # the stopped episodes were not counted, nor judged fallen
    assert (lengths_fast[[3, 5, 8]] == 4).all() and not fell_fast[[3, 5, 8]].any()


def test_slew_equals_the_numpy_reference_and_respects_the_speed_limit():
    rng = np.random.default_rng(4)
    ctrl = rng.standard_normal((20, 12))
    target = rng.standard_normal((20, 12))
    max_delta = np.abs(rng.standard_normal((20, 12))) * 0.3
    ids = np.array([0, 3, 4, 19])
    fast, slow = ctrl.copy(), ctrl.copy()
    chunk_kernels.slew_toward(fast, target, max_delta, ids)
    naive.slew_toward(slow, target, max_delta, ids)
    np.testing.assert_array_equal(fast, slow)
    moved = np.abs(fast - ctrl)
    assert (moved[ids] <= max_delta[ids] + 1e-12).all()  # (ctrl + step) - ctrl: an ulp off
    assert (moved[np.setdiff1d(np.arange(20), ids)] == 0).all()


def test_slew_works_on_the_batch_state_rows_view():
    """The world's ctrl is a strided view of mujoco.batch's state rows."""
    state = np.zeros((5, 40))
    ctrl = state[:, 10:22]
    target = np.ones((5, 12))
    chunk_kernels.slew_toward(ctrl, target, np.full((5, 12), 0.25), np.arange(5))
    assert (state[:, 10:22] == 0.25).all() and (state[:, :10] == 0).all()


def test_chunk_arrays_of_the_wrong_batch_size_are_refused():
    with pytest.raises(ValueError, match=r"work_j has shape \(4,\).*5 simulations"):
        chunk_kernels.check_chunk_arrays(5, 12, ctrl=np.zeros((5, 12)), work_j=np.zeros(4))
    with pytest.raises(ValueError, match="129 servos"):
        chunk_kernels.check_chunk_arrays(5, 129)


def test_prefetched_draws_equal_single_draws():
    streams = [np.random.default_rng([7, i]) for i in range(3)]
    singles = [np.random.default_rng([7, i]) for i in range(3)]
    draws = PrefetchedDraws(streams, "standard_normal", block=5)
    got = np.array([draws() for _ in range(12)])
    want = np.array([[r.standard_normal() for r in singles] for _ in range(12)])
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("hold_s", [0.0, 0.5])
def test_batched_distance_sensors_equal_one_sensor_each(hold_s):
    nsim = 6
    sensors = DistanceSensors(nsim, noise_v=0.05, period_s=0.038, hold_s=hold_s)
    noise = PrefetchedDraws([np.random.default_rng([3, i]) for i in range(nsim)],
                            "standard_normal")
    singles = [naive.DistanceSensor(noise_v=0.05, period_s=0.038, hold_s=hold_s)
               for _ in range(nsim)]
    rngs = [np.random.default_rng([3, i]) for i in range(nsim)]
    rng = np.random.default_rng(11)
    got, want = [], []
    for k in range(60):
        t = 0.013 * k
        ranges = rng.uniform(0.02, 1.2, nsim)
        ranges[k % nsim] = np.inf  # nothing seen
        got.append(sensors.read(t, ranges, noise))
        want.append([s.read(t, r, g) for s, r, g in zip(singles, ranges, rngs, strict=True)])
    np.testing.assert_array_equal(np.array(got), np.array(want))
    assert np.isinf(np.array(got)).any() and np.isfinite(np.array(got)).any()


FAULT_CASES = [
    SensorFaults(),
    SensorFaults(TouchFaults(2, 1)),
    SensorFaults(TouchFaults(1, 3)),
    SensorFaults(TouchFaults(3, 4, model="random")),
    SensorFaults(TouchFaults(2, 1, model="random")),
    SensorFaults(TouchFaults(2, 3, model="burst")),
    SensorFaults(TouchFaults(2, 2, model="stuck")),
    SensorFaults(TouchFaults(2, 3, legs=("L1", "R2"), model="stuck")),
    SensorFaults(TouchFaults(2, 2, legs=("L2", "R3"))),
    SensorFaults(TouchFaults(1, 2), DistanceFaults(0.2, 0.3, 0.12)),
    SensorFaults(distance=DistanceFaults(0.5, 0.0)),
]


def test_fault_processes_equal_one_process_each_in_a_mixed_batch():
    """Episodes of every fault model in one batch, each with its own stream, see what they
    would see alone (the old one-episode process), recall by recall."""
    rng = np.random.default_rng(2)
    batch = FaultProcesses(list(FAULT_CASES), [np.random.default_rng([9, i])
                                              for i in range(len(FAULT_CASES))])
    alone = [naive.FaultProcess(f, np.random.default_rng([9, i]))
             for i, f in enumerate(FAULT_CASES)]
    np.testing.assert_array_equal(batch.phase, [p.phase for p in alone])
    changed = 0
    for step in range(40):
        touch = rng.random((len(FAULT_CASES), 6)) > 0.5
        distance = rng.uniform(0.1, 0.8, len(FAULT_CASES))
        seen = batch.touch(step, touch)
        want = np.array([p.touch(step, t) for p, t in zip(alone, touch, strict=True)])
        np.testing.assert_array_equal(seen, want, err_msg=f"touch at step {step}")
        got_d = batch.distance(distance)
        want_d = [p.distance(float(d)) for p, d in zip(alone, distance, strict=True)]
        np.testing.assert_array_equal(got_d, want_d, err_msg=f"distance at step {step}")
        changed += int((seen != touch).any(axis=1)[1:].sum())
    assert changed > 40  # the faults did act


def test_one_fault_process_is_the_batch_of_one():
    faults = SensorFaults(TouchFaults(2, 3, model="stuck"), DistanceFaults(0.3, 0.3))
    one = FaultProcess(faults, np.random.default_rng(5))
    ref = naive.FaultProcess(faults, np.random.default_rng(5))
    assert one.phase == ref.phase
    rng = np.random.default_rng(6)
    for step in range(20):
        touch = rng.random(6) > 0.5
        np.testing.assert_array_equal(one.touch(step, touch), ref.touch(step, touch))
        assert one.distance(0.4) == ref.distance(0.4)


def test_path_log_keeps_each_episode_until_it_stops_and_holds_the_same_per_episode():
    from hexgait.sim.world import PathLog

    small, large = PathLog(3, capacity=4), PathLog(300, capacity=4)
    active = np.ones(3, dtype=bool)
    for k in range(11):  # grows twice: 4 -> 8 -> 16 samples
        if k == 5:
            active[1] = False  # episode 1 stops after its 5th sample
        values = np.full((3, 3), float(k)) + np.arange(3)[:, None]
        small.next_row(0.02 * k)[:] = values
        small.lengths += active
        large.next_row(0.02 * k)[:] = np.tile(values, (100, 1))
        large.lengths += np.tile(active, 100)
    path = small.episode(1)
    assert path.shape == (5, 4)
    np.testing.assert_array_equal(path[:, 0], 0.02 * np.arange(5))
    np.testing.assert_array_equal(path[:, 1], np.arange(5) + 1.0)
    assert small.episode(2).shape == (11, 4)
    assert small.values.shape[1] == 16
    # the memory held per episode does not depend on the batch's size
    per_small = (small.values.nbytes + small.lengths.nbytes) / 3
    per_large = (large.values.nbytes + large.lengths.nbytes) / 300
    assert per_small == per_large == 16 * 3 * 8 + 8


def test_episode_streams_are_the_episodes_own_made_when_asked_for():
    from hexgait.gait.sensors import EpisodeStreams, Stream, episode_rng

    streams = EpisodeStreams([3, (4, 1), 5], Stream.FAULT)
    assert len(streams) == 3 and streams._made == {}
    assert streams[1].random() == episode_rng((4, 1), Stream.FAULT).random()
    assert streams[-1] is streams[2] and sorted(streams._made) == [1, 2]
    assert [g.random() for g in streams[:1]] == [episode_rng(3, Stream.FAULT).random()]
