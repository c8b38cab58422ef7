"""The patient's torque estimated without a force sensor, against the simulated patient's true torque, and the
patient's interaction-torque limit, a supervised limit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle import _loop_kernels, load_ankle
from rehabkit.mechanisms.ankle.closed_loop import (
    STANDSTILL_SPEED,
    ClosedLoopOptions,
    SupervisorLimits,
    interaction_torque_limits,
    run_closed_loop,
)
from rehabkit.mechanisms.ankle.interaction import (
    carriage_loads_from_observer,
    estimate_accuracy,
    make_estimator,
    patient_torque_from_loads,
)
from rehabkit.mechanisms.ankle.kinematics import platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.plant import platform_load_params
from rehabkit.mechanisms.ankle.signals import Aux
from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES
from rehabkit.patient import Effort, load_patient, patient_params
from rehabkit.sim.safety import SoftLimit, StopCategory, StopReason
from rehabkit.trajectories.therapy import Movement, TherapyProgramme

DT = 1e-3


@pytest.fixture(scope="module")
def prototype():
    return load_ankle("prototype")


def test_the_balance_with_a_patient_torque_gives_that_torque_back_by_virtual_work(prototype):
    """The plant's compiled moment balance, loaded by a patient's generalised torques, and the readable virtual
    work of the estimate are two routes through the same statics: the loads of the one give back the torques."""
    load = platform_load_params(prototype, PROTOTYPE_MASSES, patient=patient_params(load_patient("normal")))
    rng = np.random.default_rng(3)
    for _ in range(20):
        psi = np.array([rng.uniform(-0.4, 0.6), rng.uniform(-0.4, 0.4), 0.0])
        tau = np.array([rng.uniform(-20, 20), rng.uniform(-10, 10), 0.0])
        xi = np.zeros(2)
        q = solve_inverse_kinematics(prototype, 1, psi)
        _loop_kernels.platform_load(prototype.kinematic_params(1), load, platform_points(prototype, psi), psi, q, xi,
                                    tau)  # fmt: skip
        back = patient_torque_from_loads(prototype, 1, psi, xi, PROTOTYPE_MASSES)
        np.testing.assert_allclose(back, tau, atol=1e-9)


def test_the_compiled_load_estimate_is_the_readable_one(prototype):
    est = make_estimator(prototype, ScrewActuator(), PROTOTYPE_MASSES)
    rng = np.random.default_rng(11)
    n = 3000
    speed = np.repeat(rng.normal(0.0, 0.004, n // 100), 100)
    readings = np.cumsum(speed) * DT
    readings = np.round(readings / est.trail_travel * 2) * est.trail_travel / 2  # encoder counts
    eta1 = rng.normal(0.0, 0.2, n)
    readable = carriage_loads_from_observer(eta1, speed, readings, est)
    held = np.array([[np.nan, 0.0], [np.nan, 0.0]])
    trail = np.zeros((2, 21))
    z = np.zeros((2, 4))
    compiled = np.empty(n)
    for k in range(n):
        z[0, 1], z[0, 2] = speed[k], eta1[k]
        d0, _ = _loop_kernels._trail_moves(np.array([readings[k], 0.0]), trail, est)
        compiled[k] = _loop_kernels.carriage_load_estimate(z, 0, est, held, d0)
    np.testing.assert_allclose(compiled, readable, rtol=1e-12, atol=1e-12)
    assert len(set(np.sign(np.diff(readings)))) == 3  # the sequence moved both ways and stuck


def _session(mode, patient, plant=None, actuator=None, reps=2):
    movement = Movement("flexion-extension", math.radians(20), math.radians(12)) if mode == 1 else \
        Movement("inversion-eversion", math.radians(15), math.radians(12))  # fmt: skip
    prog = TherapyProgramme(mode=mode, movements=(movement,), repetitions=reps, rate=3.0)
    opts = ClosedLoopOptions(patient=patient, actuator=ScrewActuator() if actuator is None else actuator)
    return prog, run_closed_loop(load_ankle("prototype"), mode, prog.reference(), opts, plant=plant)


def spastic_with_effort():
    """The spastic patient, pushing along with the programme (4 N m), without its limits."""
    p = load_patient("spastic").with_effort(Effort("flexion-extension", "follow", 4.0),
                                            Effort("inversion-eversion", "follow", 3.0))
    return dataclasses.replace(p, interaction_torque=None, soft_interaction_torque=None)


def accuracy(prog, result, axis):
    n = len(prog.reference().time)
    sl = slice(int(1.0 / DT), n)  # from the programme's start, past the observers' first second
    return estimate_accuracy(result.aux[sl, Aux.PATIENT_X + axis], result.aux[sl, Aux.PATIENT_X_ESTIMATED + axis], DT)


def test_the_estimate_follows_the_patients_true_torque_on_the_model_plant():
    """Mode 1, a session with voluntary effort (pushing along with the programme) and spasticity (the reflex
    fires on each dorsiflexion): RMS error within 10 % of the peak, lag within 50 ms."""
    prog, r = _session(1, spastic_with_effort())
    assert r.stop_reason is StopReason.NONE
    m = accuracy(prog, r, 0)
    assert m["peak_Nm"] > 8.0
    assert m["relative_rms"] <= 0.10, m
    assert m["lag_s"] <= 0.05, m
    assert np.abs(r.aux[:, Aux.PATIENT_Y]).max() == 0.0  # no abduction torque, and none estimated
    assert np.abs(r.aux[:, Aux.PATIENT_Y_ESTIMATED]).max() < 0.05 * m["peak_Nm"]


def test_in_mode_2_the_estimate_is_as_accurate_and_the_static_friction_delays_it():
    """Mode 2 (psi_y locked), inversion-eversion with effort: RMS within 10 %. The estimate's delay there is the
    drives' static friction: the patient's push turns with the programme while the carriages stand, and the
    motors feel none of it until they move (with the ideal drive the delay is the observer's alone)."""
    prog, r = _session(2, spastic_with_effort())
    m = accuracy(prog, r, 2)
    assert m["peak_Nm"] > 4.0 and m["relative_rms"] <= 0.10, m
    prog, ideal = _session(2, spastic_with_effort(), actuator=ScrewActuator().ideal())
    mi = accuracy(prog, ideal, 2)
    assert mi["relative_rms"] < 0.05 and mi["lag_s"] <= 0.05, mi
    assert m["lag_s"] > mi["lag_s"]


def test_without_the_drives_friction_the_estimate_is_exact_but_for_its_delay():
    """With the thesis's ideal drive (no Coulomb or thread friction) the only error is the observer's delay: the
    static friction's band is what costs the estimate its accuracy on the built drive."""
    prog, r = _session(1, spastic_with_effort(), actuator=ScrewActuator().ideal())
    m = accuracy(prog, r, 0)
    assert m["relative_rms"] < 0.05, m
    prog, real = _session(1, spastic_with_effort())
    assert m["rms_error_Nm"] < accuracy(prog, real, 0)["rms_error_Nm"]


def test_the_patients_limit_tightens_the_robots():
    spastic = load_patient("spastic")
    assert interaction_torque_limits(ClosedLoopOptions(patient=spastic)) == (25.0, 20.0)
    assert interaction_torque_limits(ClosedLoopOptions()) == (math.inf, None)  # no limit of the robot's own
    tighter = ClosedLoopOptions(patient=spastic, limits=SupervisorLimits(interaction_torque=15.0))
    with pytest.raises(InvalidParameterError, match="soft interaction-torque limit = 20 N m is not inside its hard"):
        interaction_torque_limits(tighter)


@pytest.mark.parametrize("mode", [1, 2])
def test_the_interaction_torque_limit_stops_the_session_in_category_1(mode):
    """A patient who pushes with 12 N m, limited to 6 N m: the session stops on the estimate and decelerates under
    control; on the true plant state the true torque was at the limit when it stopped, and the platform ends at
    rest: braked, or, where the patient's push back-drives the shorted motors through the screws, held under
    control where the brake let it go (``docs/safety.md``)."""
    axis = 0 if mode == 1 else 2
    patient = dataclasses.replace(load_patient("normal"), interaction_torque=6.0, soft_interaction_torque=None)
    patient = patient.with_effort(Effort(axis, "constant", 12.0, start=2.0))
    prog, r = _session(mode, patient, reps=1)
    assert r.stop_reason is StopReason.INTERACTION_TORQUE
    assert r.metrics["stop_category"] == StopCategory.STOP_1.label
    k = r.record.stop_tick
    assert 2.0 <= r.stop_time < 2.2  # within the observer's delay of the push
    assert abs(r.aux[k, Aux.PATIENT_X_ESTIMATED + axis]) > 6.0
    assert abs(r.aux[k, Aux.PATIENT_X + axis]) > 5.0  # the true torque: there, not a false alarm
    assert np.abs(r.state[-1, 2:4]).max() < STANDSTILL_SPEED  # the true carriages at rest at the end
    assert np.ptp(r.state[-5:, 0:2], axis=0).max() < 1e-6  # and not creeping


def test_inside_the_soft_band_the_programme_slows_and_warns():
    patient = dataclasses.replace(load_patient("normal"), interaction_torque=12.0, soft_interaction_torque=5.0)
    patient = patient.with_effort(Effort("flexion-extension", "constant", 7.0, start=2.0, stop=6.0))
    prog, r = _session(1, patient, reps=1)
    assert r.stop_reason is StopReason.NONE
    assert SoftLimit.INTERACTION_TORQUE.label in {w["limit"] for w in r.metrics["soft_limit_warnings"]}
    assert r.aux[:, Aux.REFERENCE_RATE].min() < 1.0


def test_the_lag_found_for_all_lags_at_once_is_the_lag_found_one_by_one():
    """``estimate_accuracy`` scores every lag at once (running sums and an FFT): the same lag, and the same error
    there, as scoring each lag by its own mean, on noisy delayed sines of many lengths."""
    rng = np.random.default_rng(3)
    for _ in range(12):
        n = int(rng.integers(50, 8000))
        t = np.arange(n) * DT
        w = rng.uniform(0.5, 6.0)
        true = 5.0 * np.sin(w * t) + rng.normal(0.0, 0.3, n)
        estimated = 5.0 * np.sin(w * (t - rng.uniform(0.0, 0.15))) + rng.normal(0.0, 0.3, n)
        m = estimate_accuracy(true, estimated, DT)
        scores = [np.mean((estimated[k:] - true[: n - k]) ** 2) for k in range(0, min(200, n - 2) + 1)]
        best = int(np.argmin(scores))
        k = int(round(m["lag_s"] / DT))
        assert k == best or scores[k] - scores[best] < 1e-9
        assert m["rms_error_at_lag_Nm"] == pytest.approx(math.sqrt(scores[best]), rel=1e-9)
