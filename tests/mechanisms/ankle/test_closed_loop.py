"""Closed-loop simulation of the ankle robot: the thesis's hardware bounds, faults, plant loads."""

import dataclasses

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.actuators.hbridge import IDEAL_BRIDGE, BridgeMode
from rehabkit.mechanisms.ankle import _loop_kernels
from rehabkit.mechanisms.ankle._kinematics_kernels import locked_slider_motion
from rehabkit.mechanisms.ankle.closed_loop import (
    STOP_CATEGORIES,
    TAIL_TIME,
    THESIS_GAINS,
    ClosedLoopOptions,
    SupervisorLimits,
    run_closed_loop,
)
from rehabkit.mechanisms.ankle.kinematics import platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.plant import carriage_loads, platform_load_params
from rehabkit.mechanisms.ankle.signals import Aux
from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES, solve_joint_forces
from rehabkit.sim.safety import Fault, FaultKind, StopCategory, StopReason
from rehabkit.trajectories.bezier import PiecewiseProfile
from rehabkit.trajectories.therapy import AngleReference

from .conftest import deg

DT = 1e-3


def _flexion_test(duration=8.0):
    """Spec §10.5 physical test: psi_x 0 -> 30 deg on [1.25, 4.25] s, back to 0 on [4.25, 7.25] s."""
    t = np.arange(0.0, duration, DT)
    p, v, a = PiecewiseProfile.through(list(np.radians([0.0, 30.0, 0.0])), [1.25, 4.25, 7.25]).evaluate(t)
    angles, rates, accels = (np.zeros((t.size, 3)) for _ in range(3))
    angles[:, 0], rates[:, 0], accels[:, 0] = p, v, a
    return AngleReference(t, angles, rates, accels)


@pytest.fixture(scope="module")
def flexion_run(prototype):
    return run_closed_loop(prototype, 1, _flexion_test())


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
    # the programme's 8000 ticks, then the tail in which the drive comes to rest (at most TAIL_TIME)
    assert r.record.end_tick == 8000 and 8000 < n <= 8000 + round(TAIL_TIME / DT)
    assert r.state.shape == (n, 6) and r.voltage.shape == (n, 2) and r.bridge_modes.shape == (n, 2)
    assert r.record.stop_category is StopCategory.COMPLETION
    assert np.all(r.bridge_modes[-1] == BridgeMode.BRAKE) and np.all(np.abs(r.state[-1, 2:4]) < 5e-4)
    assert np.all(np.isfinite(r.state)) and np.all(np.isfinite(r.voltage))
    # the plant's platform angles are the forward kinematics of its sliders
    k = 3000
    np.testing.assert_allclose(solve_inverse_kinematics(prototype, 1, r.platform_angles[k], True), r.state[k, :2],
                               atol=1e-11)  # fmt: skip
    # encoder quantisation: readings are whole counts of 1/150 mm
    np.testing.assert_allclose(np.round(r.encoders * 150_000) / 150_000, r.encoders, atol=1e-12)


def test_plant_loads_agree_with_the_stacked_newton_euler_statics(prototype):
    """The plant's compiled balance (massless rods) against the full 24-equation solver."""
    masses = PROTOTYPE_MASSES.__class__(**{**PROTOTYPE_MASSES.__dict__, "rod_mass": 0.0, "rod_transverse_inertia": 0.0,
                                           "carriage_mass": 0.0})  # fmt: skip
    load = platform_load_params(prototype, masses)
    for psi in (deg(20, 10, 0), deg(-25, -15, 0), deg(40, 30, 0)):
        full = solve_joint_forces(prototype, 1, psi, masses)
        pts = platform_points(prototype, psi)
        q = solve_inverse_kinematics(prototype, 1, psi)
        xi = np.zeros(2)
        det_a = _loop_kernels.platform_load(prototype.kinematic_params(1), load, pts, psi, q, xi, np.zeros(3))
        np.testing.assert_allclose(xi, full.actuator_forces, rtol=1e-9, atol=1e-9)
        # the readable NumPy form of the same balance gives the same loads and det A
        readable, readable_det = carriage_loads(prototype, 1, psi, masses)
        np.testing.assert_allclose(xi, readable, rtol=1e-12, atol=1e-12)
        assert det_a == pytest.approx(readable_det, rel=1e-12)


def _inversion_eversion(duration=8.0, amplitude_deg=15.0):
    """Mode 2 as built: psi_z 0 -> +A -> -A -> 0 in 2-s segments from 1 s."""
    t = np.arange(0.0, duration, DT)
    knots = list(np.radians([0.0, amplitude_deg, -amplitude_deg, 0.0]))
    p, v, a = PiecewiseProfile.through(knots, [1.0, 3.0, 5.0, 7.0]).evaluate(t)
    angles, rates, accels = (np.zeros((t.size, 3)) for _ in range(3))
    angles[:, 2], rates[:, 2], accels[:, 2] = p, v, a
    return AngleReference(t, angles, rates, accels)


@pytest.mark.parametrize("mode", [1, 2])
@pytest.mark.parametrize(
    "fault, reason",
    [
        (Fault(FaultKind.ENCODER_DROPOUT, 2.0), (StopReason.SENSOR_MISSING,) * 2),
        (Fault(FaultKind.SENSOR_SPIKE, 2.0), (StopReason.NONE,) * 2),
        (Fault(FaultKind.ACTUATOR_STALL, 2.0), (StopReason.ACTUATOR_STALLED,) * 2),
        (Fault(FaultKind.EMERGENCY_STOP, 2.0), (StopReason.EMERGENCY_STOP,) * 2),
    ],
)
def test_each_injected_fault_stops_the_run_with_its_reason(prototype, fault, reason, mode):
    """A dropped encoder stops the run (after the bridged gap of ``reject_time``); a single spike is rejected
    and the session completes; a seized actuator is detected as a stall. Each record ends with the drive
    at rest, the bridges braking."""
    profile = _flexion_test() if mode == 1 else _inversion_eversion()
    r = run_closed_loop(prototype, mode, profile, ClosedLoopOptions(faults=(fault,)))
    reason = reason[mode - 1]
    assert r.stop_reason is reason
    assert r.metrics["stopped"] == (reason is not StopReason.NONE)
    assert r.metrics["stop_reason"] == (None if reason is StopReason.NONE else reason.label)
    assert r.record.stop_category is STOP_CATEGORIES[reason]
    if reason is not StopReason.NONE:
        assert fault.time <= r.stop_time <= fault.time + 0.15
    else:  # the spike was rejected: one invalid reading at its tick, counted, not stopped on
        k = int(round(fault.time / DT))
        assert r.status[k] == 4 and np.isnan(r.measured[k, 0]) and np.count_nonzero(r.status) == 1
    np.testing.assert_allclose(np.diff(r.time), DT)
    assert np.all(np.isfinite(r.voltage)) and np.all(np.isfinite(r.state))
    assert np.all(r.bridge_modes[-1] == BridgeMode.BRAKE)
    assert np.all(np.abs(r.state[-1, 2:4]) < 5e-4)  # the true carriages at rest


def test_the_thesis_literal_p_is_worse_than_the_physical_one(prototype):
    """Spec §10.6: with p = 0.008 the model overstates the screw's advantage; both still track the slow test
    (on the thesis's ideal drive, (6.8), where the comparison is the thesis's)."""
    ref = _flexion_test(6.0)
    ideal = ScrewActuator().ideal()
    phys_run = run_closed_loop(prototype, 1, ref, ClosedLoopOptions(actuator=ideal, bridge=IDEAL_BRIDGE,
                                                                    gains=THESIS_GAINS))  # fmt: skip
    thesis_p = ClosedLoopOptions(actuator=ideal.with_(transmission="thesis"), bridge=IDEAL_BRIDGE, gains=THESIS_GAINS)
    literal_run = run_closed_loop(prototype, 1, ref, thesis_p)
    phys, literal = phys_run.metrics, literal_run.metrics
    assert phys["max_actuator_error_mm"] < 1.0 and literal["max_actuator_error_mm"] < 1.0
    n = phys_run.record.end_tick  # over the programme (after it, the frictionless literal screw sags braked)
    speeds = [np.abs(run.state[:n, 2:4]).max() for run in (phys_run, literal_run)]
    assert speeds[1] == pytest.approx(speeds[0], rel=0.1)


def test_bad_time_grid_is_refused(prototype):
    from rehabkit.errors import InvalidParameterError

    ref = _flexion_test(1.0)
    with pytest.raises(InvalidParameterError, match="control period"):
        run_closed_loop(prototype, 1, dataclasses.replace(ref, time=ref.time * 2))


def test_supervisor_stops_on_persistent_saturation(prototype):
    """A profile the motor cannot follow: with a loose tracking limit the saturation check trips."""
    from rehabkit.trajectories.therapy import named_profile

    mode, ref = named_profile("co-simulation")
    limits = SupervisorLimits(tracking_error=0.5, saturation_time=0.05)
    r = run_closed_loop(prototype, mode, ref, ClosedLoopOptions(limits=limits))
    assert r.stop_reason is StopReason.VOLTAGE_SATURATED
    stop = int(round(r.stop_time / DT))
    # 50 ticks at the limit up to the stop tick, whose command the stopper replaced in the record
    assert np.all(np.abs(r.voltage[stop - 49 : stop]).max(axis=1) >= 12.0 * (1 - 1e-9))


def test_supervisor_stops_near_a_singularity(prototype):
    """|det A| / (e13 e23 c) is 0.495 at the mode-1 home: a limit above it stops the run at once."""
    r = run_closed_loop(prototype, 1, _flexion_test(2.0), ClosedLoopOptions(limits=SupervisorLimits(det_a=0.6)))
    assert r.stop_reason is StopReason.NEAR_SINGULARITY and r.stop_time == 0.0
    assert r.record["det_a_estimated"][0] == pytest.approx(0.495, abs=1e-3)


@pytest.fixture(scope="module")
def locked_runs(prototype):
    profile = _inversion_eversion()
    return (run_closed_loop(prototype, 2, profile),
            run_closed_loop(prototype, 2, profile, ClosedLoopOptions(coordinate_locked=False)))  # fmt: skip


def test_mode_2_as_built_tracks_inversion_eversion_within_the_hardware_bounds(locked_runs, prototype):
    """psi_y locked (thesis §5.4): one DOF, two actuators; the sliders stay on q_i(psi_z) exactly."""
    r, _ = locked_runs
    m = r.metrics
    assert not m["stopped"]
    assert m["max_actuator_error_mm"] < 1.0 and m["max_platform_error_deg"] < 0.5
    assert np.all(r.platform_angles[:, :2] == 0.0)
    k = 4000
    np.testing.assert_allclose(solve_inverse_kinematics(prototype, 2, r.platform_angles[k], True), r.state[k, :2],
                               atol=1e-12)  # fmt: skip
    assert r.platform_angles[:, 2].max() == pytest.approx(np.radians(15.0), abs=np.radians(0.1))
    # the home pose is singular for the 2-DOF design (D10); the locked transmission is not
    assert r.aux[0, Aux.DET_A] == pytest.approx(1.0) and r.record["det_a_estimated"].min() > 0.9


def test_projecting_the_commands_stops_the_actuators_fighting_deviation_d21(prototype):
    """Independent control of two actuators on one DOF winds them up against each other through the lock
    (quantisation errors that no motion removes, integrated by the observers); the projection does not.
    On the thesis's ideal drive, (6.8), so that the loads are the fight's alone (with the drive train's
    friction each carriage's load also carries its own friction)."""
    profile = _inversion_eversion()
    ideal = {"actuator": ScrewActuator().ideal(), "bridge": IDEAL_BRIDGE}
    coordinated = run_closed_loop(prototype, 2, profile, ClosedLoopOptions(**ideal))
    independent = run_closed_loop(prototype, 2, profile, ClosedLoopOptions(coordinate_locked=False, **ideal))
    assert coordinated.metrics["max_load_N"] < 10.0
    assert independent.metrics["max_load_N"] > 10 * coordinated.metrics["max_load_N"]


def test_locked_plant_loads_balance_the_weight_moment(prototype):
    """Massless rods and platform: the carriages' loads satisfy sum_i (dq_i/dpsi_z) xi_i = -M_z (the
    power balance), here with the platform's centre of gravity moved off the Z axis."""
    cog = np.array([0.02, 0.03, 0.05])
    masses = PROTOTYPE_MASSES.__class__(**{**PROTOTYPE_MASSES.__dict__, "platform_cog": cog})
    r = run_closed_loop(prototype, 2, _inversion_eversion(4.0), ClosedLoopOptions(masses=masses))
    assert not r.metrics["stopped"]
    qs, d = np.zeros(6), np.zeros((6, 3))
    for k in (1500, 2100, 3300):
        theta = r.platform_angles[k - 1, 2]  # the loads at tick k act over the period from tick k - 1
        locked_slider_motion(prototype.kinematic_params(2), theta, d, qs)
        g5_x = np.cos(theta) * cog[0] - np.sin(theta) * cog[1]  # R_z(theta) cog; the weight is along -Y
        mz = masses.platform_mass * g5_x * -9.81
        assert qs[2:4] @ r.loads[k] == pytest.approx(-mz, rel=1e-9)
        assert abs(mz) > 0.01


def test_mode_2_sessions_refuse_abduction_adduction(prototype):
    from rehabkit.errors import InvalidParameterError
    from rehabkit.mechanisms.ankle.session import validate_session
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme

    prog = TherapyProgramme(
        mode=2,
        movements=(Movement("abduction-adduction", 0.2, 0.2),),
        repetitions=1,
        rate=5.0,
        allow_mode2_abduction=True,
    )
    with pytest.raises(InvalidParameterError, match="psi_y is locked in mode 2"):
        validate_session(prototype, 2, prog.reference(), programme=prog)
    prog = TherapyProgramme(mode=2, movements=(Movement("inversion-eversion", 0.2, 0.2),), repetitions=1, rate=5.0)
    # sized as built, through the singular home
    report = validate_session(prototype, 2, prog.reference(), programme=prog)
    assert report.ok


@pytest.mark.parametrize("session", ["default", "flexion-test"])
def test_the_default_gains_do_not_chatter_deviation_d23(prototype, session):
    """Must show: Table 6.1's gains chatter between the supply's limits (one encoder count is 18 V of command);
    the default gains keep the voltage implementable: at most 1 % of the time at the limit and 10 sign changes
    per second, with the flexion test within 1 mm and 0.5 deg."""
    from rehabkit.mechanisms.ankle.closed_loop import ControllerGains
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme, named_profile

    if session == "default":  # `rehabkit ankle therapy` without options
        programme = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", np.radians(30), np.radians(20)),),
                                     repetitions=3, rate=5.0)  # fmt: skip
        mode, ref = 1, programme.reference(DT)
    else:
        mode, ref = named_profile("flexion-test")
    thesis = run_closed_loop(prototype, mode, ref, ClosedLoopOptions(gains=THESIS_GAINS)).metrics
    new = run_closed_loop(prototype, mode, ref, ClosedLoopOptions(gains=ControllerGains())).metrics
    assert thesis["time_at_voltage_limit_pct"] > 10.0 and thesis["voltage_sign_changes_per_s"] > 100.0
    assert new["time_at_voltage_limit_pct"] <= 1.0 and new["voltage_sign_changes_per_s"] <= 10.0
    assert new["voltage_rms_above_50hz_V"] < 0.1 * thesis["voltage_rms_above_50hz_V"]
    assert new["copper_loss_J"] < thesis["copper_loss_J"]
    assert not new["stopped"] and new["max_actuator_error_mm"] < 1.0 and new["max_platform_error_deg"] < 0.5
