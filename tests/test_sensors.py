"""Sensor models: the GP2Y0A21YK chain, the touch switch, touch faults."""

import numpy as np
import pytest

from hexgait.gait.sensors import (
    CURVE_CM,
    CURVE_V,
    DistanceSensor,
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


def test_touch_faults_random_and_fixed():
    rng = np.random.default_rng(0)
    faults = TouchFaults(reversed=2, interval_steps=3)
    masks = [faults.reversed_at(step, rng) for step in range(9)]
    assert [int(m.sum()) for m in masks] == [2, 0, 0, 2, 0, 0, 2, 0, 0]
    fixed = TouchFaults(reversed=2, interval_steps=1, legs=("L1", "R3"))
    touch = np.array([True, True, True, False, False, False])
    flipped = fixed.apply(touch, 0, rng)
    np.testing.assert_array_equal(flipped, [False, True, True, False, False, True])
    with pytest.raises(ValueError):
        TouchFaults(reversed=7)
    assert len(CURVE_CM) == len(CURVE_V)
