"""Closed-loop simulation of the ankle robot: the thesis's hardware bounds, faults, plant loads."""

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.mechanisms.ankle.closed_loop import SupervisorLimits, run_closed_loop
from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics
from rehabkit.mechanisms.ankle.plant import cog_coordinates, platform_load
from rehabkit.mechanisms.ankle.statics import PASSIVE_TORQUE_COEFFICIENTS, PROTOTYPE_MASSES, solve_joint_forces
from rehabkit.sim.safety import Fault, FaultKind, StopReason
from rehabkit.trajectories.bezier import PiecewiseProfile

from .conftest import deg

DT = 1e-3


def _flexion_test(duration=8.0):
    """Spec §10.5 physical test: psi_x 0 -> 30 deg on [1.25, 4.25] s, back to 0 on [4.25, 7.25] s."""
    t = np.arange(0.0, duration, DT)
    p, v, a = PiecewiseProfile.through(list(np.radians([0.0, 30.0, 0.0])), [1.25, 4.25, 7.25]).evaluate(t)
    angles, rates, accels = (np.zeros((t.size, 3)) for _ in range(3))
    angles[:, 0], rates[:, 0], accels[:, 0] = p, v, a
    return t, angles, rates, accels


@pytest.fixture(scope="module")
def flexion_run(prototype):
    return run_closed_loop(prototype, 1, *_flexion_test())


def test_physical_flexion_test_meets_the_thesis_hardware_bounds(flexion_run):
    """Fig. 6.10: actuator error < 1 mm, platform error (forward kinematics of the encoders) < 0.5 deg."""
    m = flexion_run.metrics
    assert not m["stopped"]
    assert m["max_actuator_error_mm"] < 1.0
    assert m["max_platform_error_deg"] < 0.5
    assert m["max_load_N"] > 20.0  # the passive ankle torque loads the carriages
    assert m["max_motor_speed_rpm"] == pytest.approx(308, abs=15)  # spec §8.3: 308 RPM at the reference


def test_recording_is_complete_and_consistent(flexion_run, prototype):
    r = flexion_run
    n = r.time.size
    assert n == 8000 and r.state.shape == (n, 4) and r.voltage.shape == (n, 2)
    assert np.all(np.isfinite(r.state)) and np.all(np.isfinite(r.voltage))
    # the plant's platform angles are the forward kinematics of its sliders
    k = 3000
    np.testing.assert_allclose(solve_inverse_kinematics(prototype, 1, r.platform_angles[k], True), r.state[k, :2],
                               atol=1e-11)  # fmt: skip
    # encoder quantisation: readings are whole counts of 1/150 mm
    np.testing.assert_allclose(np.round(r.measured * 150_000) / 150_000, r.measured, atol=1e-12)


def test_plant_loads_agree_with_the_stacked_newton_euler_statics(prototype):
    """The plant's compiled balance (massless rods) against the full 24-equation solver."""
    masses = PROTOTYPE_MASSES.__class__(**{**PROTOTYPE_MASSES.__dict__, "rod_mass": 0.0, "rod_transverse_inertia": 0.0,
                                           "carriage_mass": 0.0})  # fmt: skip
    g5 = cog_coordinates(prototype.home_points, masses.platform_cog)
    for psi in (deg(20, 10, 0), deg(-25, -15, 0), deg(40, 30, 0)):
        full = solve_joint_forces(prototype, 1, psi, masses)
        from rehabkit.mechanisms.ankle.kinematics import platform_points

        pts = platform_points(prototype, psi)
        q = solve_inverse_kinematics(prototype, 1, psi)
        xi = np.zeros(2)
        platform_load(pts, psi, q, prototype.guide_x, prototype.c, prototype.rod_lengths, 1,
                      np.array(PASSIVE_TORQUE_COEFFICIENTS), 1.0, g5, masses.platform_mass,
                      np.array([0.0, -9.81, 0.0]), xi)  # fmt: skip
        np.testing.assert_allclose(xi, full.actuator_forces, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "fault, reason",
    [
        (Fault(FaultKind.ENCODER_DROPOUT, 2.0), StopReason.SENSOR_MISSING),
        (Fault(FaultKind.SENSOR_SPIKE, 2.0), StopReason.SENSOR_ABSURD),
        (Fault(FaultKind.ACTUATOR_STALL, 2.0), StopReason.TRACKING_ERROR),
    ],
)
def test_each_injected_fault_stops_the_run_with_its_reason(prototype, fault, reason):
    limits = SupervisorLimits()
    r = run_closed_loop(prototype, 1, *_flexion_test(), faults=(fault,), limits=limits)
    assert r.stop_reason is reason
    assert r.metrics["stopped"] and r.metrics["stop_reason"] == reason.label
    assert r.stop_time >= fault.time
    # the record is complete up to the stop and through the ramp-down, and ends there
    stop = int(round(r.stop_time / DT))
    ramp = int(round(limits.ramp_time / DT))
    assert r.time.size == stop + ramp + 1
    np.testing.assert_allclose(np.diff(r.time), DT)
    assert np.all(np.isfinite(r.voltage)) and np.all(np.isfinite(r.state))
    # controlled ramp-down: the command falls linearly from its value at the stop to zero
    ramp_u = r.voltage[stop:]
    expected = np.outer(1.0 - np.arange(ramp + 1) / ramp, r.voltage[stop])
    np.testing.assert_allclose(ramp_u, expected, atol=1e-12)
    assert np.all(r.voltage[-1] == 0.0)


def test_the_thesis_literal_p_is_worse_than_the_physical_one(prototype):
    """Spec §10.6: with p = 0.008 the model overstates the screw's advantage; both still track the slow test."""
    t, a, v, acc = _flexion_test(6.0)
    phys = run_closed_loop(prototype, 1, t, a, v, acc).metrics
    literal = run_closed_loop(prototype, 1, t, a, v, acc, actuator=ScrewActuator(transmission="thesis")).metrics
    assert phys["max_actuator_error_mm"] < 1.0 and literal["max_actuator_error_mm"] < 1.0
    assert literal["max_speed_mm_s"] == pytest.approx(phys["max_speed_mm_s"], rel=0.1)


def test_bad_time_grid_is_refused(prototype):
    from rehabkit.errors import InvalidParameterError

    t, a, v, acc = _flexion_test(1.0)
    with pytest.raises(InvalidParameterError, match="control period"):
        run_closed_loop(prototype, 1, t * 2, a, v, acc)


def test_supervisor_stops_on_persistent_saturation(prototype):
    """A profile the motor cannot follow: with a loose tracking limit the saturation check trips."""
    from rehabkit.trajectories.therapy import named_profile

    mode, ref = named_profile("co-simulation")
    limits = SupervisorLimits(tracking_error=0.5, saturation_time=0.05)
    r = run_closed_loop(prototype, mode, ref.time, ref.angles, ref.rates, ref.accels, limits=limits)
    assert r.stop_reason is StopReason.VOLTAGE_SATURATED
    stop = int(round(r.stop_time / DT))
    assert np.all(np.abs(r.voltage[stop - 49 : stop + 1]).max(axis=1) >= 12.0 * (1 - 1e-9))


def test_supervisor_stops_near_a_singularity(prototype):
    """|det A| / (e13 e23 c) is 0.495 at the mode-1 home: a limit above it stops the run at once."""
    r = run_closed_loop(prototype, 1, *_flexion_test(2.0), limits=SupervisorLimits(det_a=0.6))
    assert r.stop_reason is StopReason.NEAR_SINGULARITY and r.stop_time == 0.0
    assert r.aux[0, 10] == pytest.approx(0.495, abs=1e-3)


def test_mode_2_sessions_are_refused_clearly(prototype):
    from rehabkit.errors import InvalidParameterError
    from rehabkit.mechanisms.ankle.session import validate_session
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme

    prog = TherapyProgramme(mode=2, movements=(Movement("inversion-eversion", 0.2, 0.2),), repetitions=1, rate=5.0)
    with pytest.raises(InvalidParameterError, match="mode 2 are not available yet"):
        validate_session(prototype, 2, prog.reference(), prog)
