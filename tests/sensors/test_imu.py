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
        ({"accel_offset": [0.0, 0.0]}, r"accel_offset must have 3 components, got shape \(2,\)"),
        ({"gyro_offset": ["a", 0.0, 0.0]}, r"gyro_offset must be a vector of numbers, got \[.a., 0.0, 0.0\]"),
    ],
)
def test_bad_parameters_are_refused_in_one_line(kwargs, words):
    with pytest.raises(InvalidParameterError, match=words):
        Mpu6050(**kwargs)


def test_a_noisy_sensor_without_a_generator_is_refused():
    with pytest.raises(InvalidParameterError, match="random generator"):
        Mpu6050().counts_from_motion([0.0, 0.0, 0.0], [0.0, 0.0, STANDARD_GRAVITY])


# -- the registers, pinned against the code they were first computed by ---------------------------------------------
# The two functions below are copies of ``Mpu6050.counts_from_motion`` and ``counts_from_series`` as first written
# (each with its own offset, noise and rounding steps); the model must give the same registers, bit for bit, from the
# same generator state, and leave the generator in the same state.


def _int16_reference(x):
    return np.clip(np.rint(x), -32768, 32767).astype(np.int16)


def _motion_reference(imu, angular_velocity, specific_force, rng=None):
    w = np.asarray(angular_velocity, dtype=float) + imu.gyro_offset
    f = np.asarray(specific_force, dtype=float) + imu.accel_offset
    if imu.noise:
        w = w + rng.normal(0.0, imu.gyro_noise_std, 3)
        f = f + rng.normal(0.0, imu.accel_noise_std, 3)
    return _int16_reference(w / imu.gyro_lsb), _int16_reference(f / imu.accel_lsb)


def _series_reference(imu, angular_velocity, specific_force, rng=None):
    w = np.asarray(angular_velocity, dtype=float) + imu.gyro_offset
    f = np.asarray(specific_force, dtype=float) + imu.accel_offset
    a = imu.filter_coefficient
    wf, ff = np.empty_like(w), np.empty_like(f)
    wf[0], ff[0] = w[0], f[0]
    for k in range(1, w.shape[0]):
        wf[k] = wf[k - 1] + a * (w[k] - wf[k - 1])
        ff[k] = ff[k - 1] + a * (f[k] - ff[k - 1])
    if imu.noise:
        wf = wf + rng.normal(0.0, imu.gyro_noise_std, wf.shape)
        ff = ff + rng.normal(0.0, imu.accel_noise_std, ff.shape)
    return _int16_reference(wf / imu.gyro_lsb), _int16_reference(ff / imu.accel_lsb)


_SENSORS = [
    dict(),
    dict(noise=False),
    dict(dlpf_cfg=0, sample_rate=8000.0, gyro_offset=[0.3, -0.2, 0.1], accel_offset=[0.5, -0.4, 0.78]),
    dict(dlpf_cfg=6, sample_rate=50.0, gyro_offset=[-0.34, 0.0, 0.34], noise=False),
]


@pytest.mark.parametrize("kwargs", _SENSORS)
@pytest.mark.parametrize("seed", [0, 11, 2024])
def test_a_sample_of_the_registers_is_the_first_codes_bit_for_bit(kwargs, seed):
    imu = Mpu6050(**kwargs)
    motion = np.random.default_rng(seed + 1)
    for _ in range(20):  # rates and forces up to beyond the full scales, so that some registers saturate
        w, f = motion.uniform(-6.0, 6.0, 3), motion.uniform(-30.0, 30.0, 3)
        rng, ref_rng = np.random.default_rng(seed), np.random.default_rng(seed)
        got = imu.counts_from_motion(w, f, rng=rng)
        gyro, accel = _motion_reference(imu, w, f, ref_rng)
        assert got.gyro.dtype == np.int16 and got.accel.dtype == np.int16
        assert np.array_equal(got.gyro, gyro) and np.array_equal(got.accel, accel)
        assert rng.bit_generator.state == ref_rng.bit_generator.state  # the same draws, no more


@pytest.mark.parametrize("kwargs", _SENSORS)
@pytest.mark.parametrize("seed", [0, 11, 2024])
def test_a_series_of_the_registers_is_the_first_codes_bit_for_bit(kwargs, seed):
    imu = Mpu6050(**kwargs)
    motion = np.random.default_rng(seed + 1)
    n = 300
    w = np.cumsum(motion.normal(0.0, 0.3, (n, 3)), axis=0)  # wandering rates, beyond the full scale at times
    f = np.cumsum(motion.normal(0.0, 1.5, (n, 3)), axis=0) + [0.0, 0.0, STANDARD_GRAVITY]
    rng, ref_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    got = imu.counts_from_series(w, f, rng=rng)
    gyro, accel = _series_reference(imu, w, f, ref_rng)
    assert got.gyro.shape == (n, 3) and got.gyro.dtype == np.int16 and got.accel.dtype == np.int16
    assert np.array_equal(got.gyro, gyro) and np.array_equal(got.accel, accel)
    assert rng.bit_generator.state == ref_rng.bit_generator.state


def test_the_references_saturate_and_draw_noise_so_the_pins_pin_something():
    imu = Mpu6050(dlpf_cfg=0, sample_rate=8000.0, gyro_offset=[0.3, -0.2, 0.1])
    quiet = Mpu6050(dlpf_cfg=0, sample_rate=8000.0, gyro_offset=[0.3, -0.2, 0.1], noise=False)
    w, f = np.array([6.0, 0.1, -0.1]), np.array([25.0, 0.0, -25.0])
    noisy = imu.counts_from_motion(w, f, rng=np.random.default_rng(0))
    assert noisy.gyro[0] == 32767 and noisy.accel[0] == 32767 and noisy.accel[2] == -32768
    assert not np.array_equal(noisy.gyro[1:], quiet.counts_from_motion(w, f).gyro[1:])


def test_a_series_names_its_shapes_and_a_noisy_one_needs_a_generator():
    imu = Mpu6050()
    with pytest.raises(InvalidParameterError) as err:
        imu.counts_from_series(np.zeros((4, 3)), np.zeros((5, 3)), rng=np.random.default_rng(0))
    assert str(err.value) == "motion series must be (n, 3) each, got (4, 3) and (5, 3)"
    with pytest.raises(InvalidParameterError) as err:  # checked before the offsets are added (no broadcast error)
        imu.counts_from_series(np.zeros((4, 3)), np.zeros((4, 2)), rng=np.random.default_rng(0))
    assert str(err.value) == "motion series must be (n, 3) each, got (4, 3) and (4, 2)"
    with pytest.raises(InvalidParameterError, match=r"got \(3,\) and \(3,\)"):
        imu.counts_from_series(np.zeros(3), np.zeros(3), rng=np.random.default_rng(0))
    with pytest.raises(InvalidParameterError) as err:
        imu.counts_from_series(np.zeros((4, 3)), np.zeros((4, 3)))
    assert str(err.value) == "a noisy IMU needs a random generator (rng), so that runs reproduce"
    with pytest.raises(InvalidParameterError) as err:
        imu.counts_from_motion(np.zeros(3), np.zeros(3))
    assert str(err.value) == "a noisy IMU needs a random generator (rng), so that runs reproduce"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"gyro_offset": [0.0, 1e308, 0.0]},
            "gyro_offset[1] = 1e+308 rad/s is beyond its physical bound (limit <= 4.36332 rad/s)",
        ),
        (
            {"accel_offset": [-100.0, 0.0, 0.0]},
            "accel_offset[0] = -100 m/s^2 is below its physical bound (limit >= -19.6133 m/s^2)",
        ),
        ({"gyro_offset": [np.nan, 0.0, 0.0]}, "gyro_offset[0] must be a finite number, got nan rad/s"),
        ({"accel_offset": [0.0, 0.0, -np.inf]}, "accel_offset[2] must be a finite number, got -inf m/s^2"),
    ],
)
def test_an_offset_beyond_its_bound_names_the_element_its_value_and_the_limit(kwargs, message):
    with pytest.raises(InvalidParameterError) as err:
        Mpu6050(**kwargs)
    assert str(err.value) == message


def test_the_offsets_are_kept_as_given():
    imu = Mpu6050(gyro_offset=[0.1, -0.2, 0.3], accel_offset=(0.0, 0.5, -0.5))
    assert imu.gyro_offset.dtype == float and imu.gyro_offset.tolist() == [0.1, -0.2, 0.3]
    assert imu.accel_offset.tolist() == [0.0, 0.5, -0.5]
