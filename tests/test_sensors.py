"""Sensor models: the GP2Y0A21YK chain, the touch switch, touch faults."""

import numpy as np
import pytest

from hexgait.gait.sensors import (
    CURVE_CM,
    CURVE_V,
    DistanceFaults,
    DistanceSensor,
    SensorFaults,
    TouchFaults,
    TouchSwitch,
    psd_distance_from_adc,
    psd_voltage,
)


def test_voltage_follows_the_datasheet_table():
    for cm, volts in [(10, 2.25), (20, 1.30), (30, 0.90), (80, 0.40)]:
        assert psd_voltage(cm / 100) == pytest.approx(volts)
    assert psd_voltage(float("inf")) == pytest.approx(CURVE_V[-1])


def test_near_objects_are_ambiguous():
    # an object at 3 cm gives the same voltage as one at about 16 cm: it reads far
    v3 = psd_voltage(0.03)
    assert psd_voltage(0.065) > v3
    adc = round(v3 / 5 * 1023)
    assert psd_distance_from_adc(adc) > 0.12


@pytest.mark.parametrize("cm", [10, 15, 20, 30, 40, 50, 60, 70, 79])
def test_noise_free_estimate_is_within_the_sensor_band(cm):
    """The robot's distance from the ADC matches the geometric one within the band of the
    power fit over 10-80 cm (15 % of the distance). At 80.0 cm the fit reads 80.5 cm, just
    beyond the window, which the robot treats as clear."""
    sensor = DistanceSensor(noise_v=0.0)
    est = sensor.read(0.0, cm / 100, np.random.default_rng(0))
    assert est == pytest.approx(cm / 100, rel=0.15)


def test_outside_the_window():
    assert psd_distance_from_adc(round(psd_voltage(1.5) / 5 * 1023)) == float("inf")
    assert psd_distance_from_adc(round(3.2 / 5 * 1023)) == pytest.approx(0.10)


def test_new_reading_only_every_period():
    sensor = DistanceSensor(noise_v=0.05, period_s=0.038)
    rng = np.random.default_rng(1)
    first = sensor.read_adc(0.0, 0.3, rng)
    assert sensor.read_adc(0.037, 0.6, rng) == first  # still holding
    later = sensor.read_adc(0.038, 0.6, rng)
    assert later < first  # farther object, lower voltage


def test_noise_is_seeded():
    a = [DistanceSensor(noise_v=0.05).measure(0.3, np.random.default_rng(5)) for _ in range(2)]
    assert a[0] == a[1]
    rng = np.random.default_rng(5)
    readings = {DistanceSensor(noise_v=0.05).measure(0.3, rng) for _ in range(50)}
    assert len(readings) > 3


def test_touch_hysteresis():
    switch = TouchSwitch(on_n=0.5, off_n=0.2)
    seq = [0.0, 0.4, 0.6, 0.3, 0.21, 0.19, 0.4]
    states = [bool(switch.update(np.full(6, f))[0]) for f in seq]
    assert states == [False, False, True, True, True, False, False]


def _faulty_steps(faults, steps, seed=0, touch=None):
    process = SensorFaults.of(faults).start(np.random.default_rng(seed))
    touch = np.array([True, True, True, False, False, False]) if touch is None else touch
    seen = [process.touch(k, touch) for k in range(steps)]
    return process, [k for k, s in enumerate(seen) if not np.array_equal(s, touch)], seen


def test_periodic_faults_every_nth_step_from_a_phase_per_episode():
    faults = TouchFaults(reversed=2, interval_steps=3, model="periodic")
    phases = set()
    for seed in range(20):
        process, steps, seen = _faulty_steps(faults, 12, seed)
        assert steps == [k for k in range(12) if (k + process.phase) % 3 == 0]
        assert all(int((s != [True, True, True, False, False, False]).sum()) == 2
                   for k, s in enumerate(seen) if k in steps)
        phases.add(process.phase)
    assert phases == {0, 1, 2}
    # n = 1: every step, the legs drawn as the stream gives them (no phase draw)
    _, steps, _ = _faulty_steps(TouchFaults(reversed=2, interval_steps=1), 5)
    assert steps == [0, 1, 2, 3, 4]


def test_random_faults_hit_each_step_with_probability_one_in_n():
    _, steps, _ = _faulty_steps(TouchFaults(reversed=1, interval_steps=4, model="random"), 4000)
    assert abs(len(steps) / 4000 - 0.25) < 0.03
    gaps = np.diff(steps)
    assert len(set(gaps.tolist())) > 5  # not periodic


def test_burst_faults_n_on_then_n_off():
    process, steps, _ = _faulty_steps(TouchFaults(reversed=2, interval_steps=3, model="burst"),
                                      18, seed=4)
    assert steps == [k for k in range(18) if ((k + process.phase) // 3) % 2 == 0]
    assert len(steps) == 9


def test_stuck_sensors_hold_their_last_reading():
    faults = TouchFaults(reversed=1, interval_steps=2, legs=("L1",), model="stuck")
    for seed in range(4):
        process = SensorFaults.of(faults).start(np.random.default_rng(seed))
        truth = [bool(b) for b in (1, 0, 1, 0, 1, 1, 0, 0, 1, 0)]
        seen = [bool(process.touch(k, np.array([b, 0, 0, 0, 0, 0], dtype=bool))[0])
                for k, b in enumerate(truth)]
        expected, held = [], None
        for k, b in enumerate(truth):
            if ((k + process.phase) // 2) % 2 == 0:  # stuck
                if held is None:
                    held = truth[k - 1] if k > 0 else b  # the last reading before it stuck
                expected.append(held)
            else:
                held = None
                expected.append(b)
        assert seen == expected
        assert seen != truth
    # n = 1 still bites: every other recall repeats the previous one's reading
    process, steps, _ = _faulty_steps(TouchFaults(reversed=6, interval_steps=1, model="stuck"),
                                      8, touch=None)
    assert steps == []  # a constant truth: holding the previous reading changes nothing
    process = SensorFaults.of(TouchFaults(reversed=6, interval_steps=1, model="stuck")).start(
        np.random.default_rng(0))
    alternating = [np.full(6, k % 2 == 0) for k in range(8)]
    changed = [k for k, t in enumerate(alternating)
               if not np.array_equal(process.touch(k, t), t)]
    assert changed == [k for k in range(1, 8) if (k + process.phase) % 2 == 0]


def test_fixed_legs_and_bounds():
    fixed = TouchFaults(reversed=2, interval_steps=1, legs=("L1", "R3"))
    touch = np.array([True, True, True, False, False, False])
    flipped = SensorFaults.of(fixed).start(np.random.default_rng(0)).touch(0, touch)
    np.testing.assert_array_equal(flipped, [False, True, True, False, False, True])
    with pytest.raises(ValueError):
        TouchFaults(reversed=7)
    with pytest.raises(ValueError):
        TouchFaults(reversed=1, model="sometimes")
    assert len(CURVE_CM) == len(CURVE_V)


def test_distance_faults_rates_and_their_own_stream():
    faults = SensorFaults(distance=DistanceFaults(dropout_rate=0.2, spurious_rate=0.1,
                                                  spurious_m=0.12))
    process = faults.start(np.random.default_rng(3))
    seen = np.array([process.distance(0.5) for _ in range(5000)])
    assert abs(np.isinf(seen).mean() - 0.2) < 0.02
    assert abs((seen == 0.12).mean() - 0.1) < 0.015
    assert ((seen == 0.5) | (seen == 0.12) | np.isinf(seen)).all()
    # the touch faults' leg draws do not move when distance faults are switched on
    touch = TouchFaults(reversed=2, interval_steps=1)
    plain = SensorFaults(touch=touch).start(np.random.default_rng(9))
    both = SensorFaults(touch=touch, distance=faults.distance).start(np.random.default_rng(9))
    base = np.array([True] * 3 + [False] * 3)
    for k in range(20):
        both.distance(0.5)
        np.testing.assert_array_equal(plain.touch(k, base), both.touch(k, base))
