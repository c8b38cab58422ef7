"""The compiled IMU kernels against their readable forms: the MPU-6050 model, rigid-body kinematics, the filter."""

import math

import numpy as np
import pytest

from rehabkit.sensors import _imu_kernels as k
from rehabkit.sensors.attitude import ComplementaryFilter
from rehabkit.sensors.imu import STANDARD_GRAVITY, Mpu6050

DEG = math.pi / 180.0


def _registers(imu, omega, force, seed=1):
    out = np.empty((omega.shape[0], 6))
    k.imu_series(omega, force, imu.kernel_params(), np.full(6, np.nan), np.array([seed], dtype=np.uint64), out)
    return out


def test_the_registers_of_a_noiseless_series_are_the_python_models_bit_for_bit():
    imu = Mpu6050(sample_rate=200.0, dlpf_cfg=3, gyro_offset=np.radians([2.5, -1.8, 1.2]),
                  accel_offset=[0.25, -0.35, 0.45], noise=False)  # fmt: skip
    t = np.arange(400) / 200.0
    omega = np.stack([np.sin(3 * t), 0.5 * np.cos(2 * t), 5.0 * (t > 1)], axis=1)  # a step beyond full scale
    force = np.stack([np.sin(t), STANDARD_GRAVITY + 25.0 * (t > 1.5), np.cos(5 * t)], axis=1)
    ours = _registers(imu, omega, force)
    theirs = imu.counts_from_series(omega, force)
    np.testing.assert_array_equal(ours[:, :3], theirs.gyro)
    np.testing.assert_array_equal(ours[:, 3:], theirs.accel)
    assert ours[:, 2].max() == 32767 and ours[:, 4].max() == 32767  # saturated like the int16 registers


def test_the_kernels_noise_has_the_datasheets_density_and_no_bias():
    imu = Mpu6050(sample_rate=200.0, dlpf_cfg=3)
    n = 40_000
    out = _registers(imu, np.zeros((n, 3)), np.tile([0.0, STANDARD_GRAVITY, 0.0], (n, 1)), seed=12345)
    bandwidth = math.pi / 2 * 42.0  # the first-order filter's noise bandwidth at 42 Hz
    rate_std = np.std(out[:, :3] * imu.gyro_lsb, axis=0)
    accel_std = np.std(out[:, 3:] * imu.accel_lsb, axis=0)
    assert rate_std == pytest.approx(np.full(3, 0.005 * DEG * math.sqrt(bandwidth)), rel=0.03)
    assert accel_std == pytest.approx(np.full(3, 400e-6 * STANDARD_GRAVITY * math.sqrt(bandwidth)), rel=0.03)
    mean = out[:, :3].mean(axis=0) * imu.gyro_lsb
    assert np.all(np.abs(mean) < 4 * rate_std / math.sqrt(n))
    # the generator's streams: another seed gives other noise, the same seed the same bits
    again = _registers(imu, np.zeros((n, 3)), np.tile([0.0, STANDARD_GRAVITY, 0.0], (n, 1)), seed=12345)
    other = _registers(imu, np.zeros((n, 3)), np.tile([0.0, STANDARD_GRAVITY, 0.0], (n, 1)), seed=12346)
    np.testing.assert_array_equal(out, again)
    assert np.mean(out == other) < 0.2


def test_uniform_numbers_fill_the_open_unit_interval_evenly():
    state = np.array([7], dtype=np.uint64)
    u = np.array([k.uniform(state) for _ in range(20_000)])
    assert 0.0 < u.min() and u.max() < 1.0
    counts, _ = np.histogram(u, bins=10, range=(0.0, 1.0))
    assert np.all(np.abs(counts - 2000) < 5 * math.sqrt(2000))  # within five standard deviations per bin


def test_motion_from_poses_gives_the_rate_and_the_centripetal_force_of_a_steady_turn():
    """A body turning at 2 rad/s about world Z: a point 0.1 m out along body X feels w^2 r inward, and gravity."""
    w, h, r = 2.0, 1e-3, np.array([0.1, 0.0, 0.0])
    gravity = np.array([0.0, -9.81, 0.0])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])

    omega, force = np.zeros(3), np.zeros(3)
    a = 0.3
    k.motion_from_poses(rz(a), rz(a + w * h), rz(a + 2 * w * h), r, gravity, h, omega, force)
    np.testing.assert_allclose(omega, [0.0, 0.0, w], rtol=1e-6 * 1.01)  # sin(w h)/h: (w h)^2/6 = 6.7e-7 off
    expected = rz(a + 2 * w * h).T @ (-w * w * (rz(a + w * h) @ r) - gravity)  # the acceleration at the middle pose
    np.testing.assert_allclose(force, expected, atol=1e-6)


def test_rotation_into_is_the_modes_product_of_elementary_rotations():
    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    out = np.empty((3, 3))
    k.rotation_into(1, 0.3, -0.2, out)
    np.testing.assert_allclose(out, ry(-0.2) @ rx(0.3), atol=1e-15)
    k.rotation_into(2, 0.1, 0.25, out)
    np.testing.assert_allclose(out, ry(0.1) @ rz(0.25), atol=1e-15)
    k.pose_rotation_into(0.3, -0.2, 0.1, out)
    np.testing.assert_allclose(out, ry(-0.2) @ rx(0.3) @ rz(0.1), atol=1e-15)
    assert k.rotation_angle(ry(0.4), ry(0.4) @ rx(1e-9)) == pytest.approx(1e-9, rel=1e-6)  # accurate near zero
    assert k.rotation_angle(np.eye(3), rz(2.5)) == pytest.approx(2.5, rel=1e-12)


def test_the_filter_integrates_the_gyroscope_and_lets_gravity_correct_the_tilt():
    f = ComplementaryFilter(kp=1.0)
    n, h = 3000, 1e-3
    # a steady 30 deg/s turn about the vertical (Y): no tilt, so gravity does not correct: the integral exactly
    q = f.run(np.tile([0.0, 30 * DEG, 0.0], (n, 1)), np.tile([0.0, 9.81, 0.0], (n, 1)), h)
    assert 2 * math.degrees(math.atan2(q[-1, 2], q[-1, 0])) == pytest.approx(90.0, abs=1e-9)
    # started 5 deg off in tilt, at rest: the error decays as exp(-kp t)
    tilt = 5 * DEG
    q0 = np.array([math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0])
    q = f.run(np.zeros((n, 3)), np.tile([0.0, 9.81, 0.0], (n, 1)), h, q0=q0)
    left = 2 * np.arctan2(q[:, 1], q[:, 0])
    assert left[-1] == pytest.approx(tilt * math.exp(-1.0 * n * h), rel=0.02)
    # a force far from gravity (a shake) is gated out: the estimate keeps its tilt
    q = f.run(np.zeros((n, 3)), np.tile([0.0, 15.0, 0.0], (n, 1)), h, q0=q0)
    assert 2 * math.atan2(q[-1, 1], q[-1, 0]) == pytest.approx(tilt, rel=1e-12)


def test_the_filter_refuses_what_is_not_a_series():
    with pytest.raises(Exception, match="gyro and force must be"):
        ComplementaryFilter().run(np.zeros((3, 2)), np.zeros((3, 2)), 1e-3)
    with pytest.raises(Exception, match="gain kp"):
        ComplementaryFilter(kp=-1.0)
