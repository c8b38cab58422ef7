"""The MPU-6050 model against the datasheet's figures, computed here independently of the model's properties."""

import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.sensors.imu import STANDARD_GRAVITY, Mpu6050

DEG = math.pi / 180.0


def test_counts_follow_the_datasheet_sensitivities_and_saturate_like_int16():
    imu = Mpu6050(noise=False)
    r = imu.counts_from_motion([10.0 * DEG, -250.0 * DEG, 300.0 * DEG], [0.0, -STANDARD_GRAVITY, 3 * STANDARD_GRAVITY])
    assert r.gyro.tolist() == [1310, -32750, 32767]  # 131 LSB per deg/s; 300 deg/s is beyond the full scale
    assert r.accel.tolist() == [0, -16384, 32767]  # 16384 LSB per g; 3 g is beyond +-2 g
    assert r.gyro.dtype == np.int16 and r.accel.dtype == np.int16
    back = imu.rates_from_counts(r.gyro)
    assert back[0] == pytest.approx(10.0 * DEG, abs=0.5 / 131 * DEG)


def test_noise_per_sample_is_the_density_over_the_filters_noise_bandwidth():
    rng = np.random.default_rng(7)
    imu = Mpu6050(dlpf_cfg=2)  # 98 Hz
    n = 40_000
    counts = imu.counts_from_series(np.zeros((n, 3)), np.tile([0.0, 0.0, STANDARD_GRAVITY], (n, 1)), rng=rng)
    rate_std = np.std(imu.rates_from_counts(counts.gyro), axis=0)
    accel_std = np.std(imu.specific_force_from_counts(counts.accel), axis=0)
    noise_bandwidth = math.pi / 2 * 98.0  # a first-order filter's equivalent noise bandwidth (Hz)
    expected_rate = 0.005 * DEG * math.sqrt(noise_bandwidth)  # 0.005 deg/s/sqrt(Hz)
    expected_accel = 400e-6 * STANDARD_GRAVITY * math.sqrt(noise_bandwidth)  # 400 ug/sqrt(Hz)
    assert rate_std == pytest.approx(np.full(3, expected_rate), rel=0.03)
    assert accel_std == pytest.approx(np.full(3, expected_accel), rel=0.03)


def test_offsets_are_the_mean_of_a_reading_at_rest():
    rng = np.random.default_rng(3)
    offset = np.array([20.0, -5.0, 1.0]) * DEG  # the datasheet's +-20 deg/s zero-rate tolerance
    imu = Mpu6050(gyro_offset=offset, accel_offset=[0.05 * STANDARD_GRAVITY, 0.0, 0.0])
    counts = imu.counts_from_series(np.zeros((20_000, 3)), np.tile([0.0, 0.0, STANDARD_GRAVITY], (20_000, 1)), rng=rng)
    assert imu.rates_from_counts(counts.gyro).mean(axis=0) == pytest.approx(offset, abs=0.01 * DEG)
    f = imu.specific_force_from_counts(counts.accel).mean(axis=0)
    assert f == pytest.approx([0.05 * STANDARD_GRAVITY, 0.0, STANDARD_GRAVITY], abs=2e-3)


@pytest.mark.parametrize("cfg, bandwidth", [(0, 256.0), (2, 98.0), (6, 5.0)])
def test_the_low_pass_step_response_is_first_order_at_the_configured_bandwidth(cfg, bandwidth):
    imu = Mpu6050(dlpf_cfg=cfg, noise=False)
    n = 400
    w = np.zeros((n, 3))
    w[1:, 0] = 200.0 * DEG
    counts = imu.counts_from_series(w, np.zeros((n, 3)))
    k = np.arange(1, n)
    expected = 200.0 * 131.0 * (1.0 - np.exp(-2.0 * math.pi * bandwidth * k / 1000.0))  # continuous-time response
    assert counts.gyro[1:, 0] == pytest.approx(np.rint(expected), abs=1.0)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"sample_rate": 0.0}, "IMU sample rate = 0 Hz is below"),
        ({"sample_rate": float("nan")}, "finite"),
        ({"dlpf_cfg": 7}, "dlpf_cfg must be one of"),
        ({"dlpf_cfg": True}, "dlpf_cfg must be one of"),
        ({"gyro_offset": [0.0, 1e308, 0.0]}, r"gyro_offset\[1\] = 1e\+308 rad/s is beyond"),
        ({"accel_offset": [0.0, 0.0]}, "3-vector"),
    ],
)
def test_bad_parameters_are_refused_in_one_line(kwargs, words):
    with pytest.raises(InvalidParameterError, match=words):
        Mpu6050(**kwargs)


def test_a_noisy_sensor_without_a_generator_is_refused():
    with pytest.raises(InvalidParameterError, match="random generator"):
        Mpu6050().counts_from_motion([0.0, 0.0, 0.0], [0.0, 0.0, STANDARD_GRAVITY])
