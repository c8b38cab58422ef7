"""The active therapy modes in closed loop with a simulated patient: the spring the patient feels, assistance that
falls as the patient contributes, a patient-driven platform held at its range's edges, and the interaction-torque
limit stopping each mode."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.control.admittance import InteractionSettings
from rehabkit.mechanisms.ankle import load_ankle
from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, run_closed_loop
from rehabkit.patient import Effort, load_patient
from rehabkit.sim.safety import StopReason
from rehabkit.trajectories.therapy import Movement, TherapyProgramme


@pytest.fixture(scope="module")
def prototype():
    return load_ankle("prototype")


def _run(geometry, prog, patient, settings):
    options = ClosedLoopOptions(patient=patient, interaction=settings, repetition=prog.cycle())
    return run_closed_loop(geometry, prog.mode, prog.reference(), options)


def _hold(mode=1, movement="flexion-extension"):
    """A programme that barely moves: the resistive spring's anchor at home."""
    return TherapyProgramme(mode=mode, movements=(Movement(movement, math.radians(1.0), math.radians(1.0)),),
                            repetitions=1, rate=2.0, duration=40.0)  # fmt: skip


@pytest.mark.parametrize("stiffness", [20.0, 40.0, 80.0])
def test_the_spring_the_patient_feels_is_the_one_set(prototype, stiffness):
    pushing = load_patient("normal").with_effort(Effort("flexion-extension", "sine", 8.0, frequency=0.2))
    r = _run(prototype, _hold(), pushing, InteractionSettings("resistive", stiffness=stiffness))
    assert r.stop_reason is StopReason.NONE
    felt = r.metrics["psi_x_felt_stiffness_Nm_per_rad"]
    assert felt == pytest.approx(stiffness, rel=0.10)
    assert r.metrics["psi_x_deviation_max_deg"] > math.degrees(0.5 * 8.0 / stiffness)  # it did yield


def test_in_mode_2_the_patient_feels_the_spring_on_inversion_softened_by_the_static_friction(prototype):
    """Mode 2's carriages stick at each reversal of a slow push: the estimate, held within the static friction's
    band there, lags the torque by about 125 ms, and the spring the patient feels is 10-15 % softer; on a drive
    without friction it is the one set."""
    pushing = load_patient("normal").with_effort(Effort("inversion-eversion", "sine", 5.0, frequency=0.2))
    settings = InteractionSettings("resistive", stiffness=40.0)
    r = _run(prototype, _hold(2, "inversion-eversion"), pushing, settings)
    assert r.stop_reason is StopReason.NONE
    assert r.metrics["psi_z_felt_stiffness_Nm_per_rad"] == pytest.approx(40.0 * 0.875, rel=0.05)
    ideal = run_closed_loop(prototype, 2, _hold(2, "inversion-eversion").reference(),
                            ClosedLoopOptions(actuator=ScrewActuator().ideal(), patient=pushing, interaction=settings))
    assert ideal.metrics["psi_z_felt_stiffness_Nm_per_rad"] == pytest.approx(40.0, rel=0.05)


def test_the_assistance_falls_as_the_patient_moves_on_their_own(prototype):
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(15), math.radians(10)),),
                            repetitions=8, rate=6.0)  # fmt: skip
    stiff = load_patient("stiff")
    torque, assistance, lag = [], [], []
    for fraction in (0.0, 0.5, 1.0):
        patient = stiff.with_effort(Effort("flexion-extension", "compensate", fraction=fraction))
        r = _run(prototype, prog, patient, InteractionSettings("assistive"))
        assert r.stop_reason is StopReason.NONE
        torque.append(r.metrics["psi_x_robot_torque_mean_Nm"])
        assistance.append(r.metrics["psi_x_assistance_mean_Nm"])
        lag.append(r.metrics["psi_x_deviation_rms_deg"])
    assert torque[0] > torque[1] > torque[2] and torque[2] < 0.1 * torque[0]
    assert assistance[0] > assistance[1] > assistance[2] and assistance[2] < 0.1 * assistance[0]
    assert assistance[0] > 1.0 and lag[0] > lag[1] > lag[2]


def test_the_assistance_learnt_over_the_repetitions_reduces_the_lag(prototype):
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(15), math.radians(10)),),
                            repetitions=8, rate=6.0)  # fmt: skip
    r = _run(prototype, prog, load_patient("stiff"), InteractionSettings("assistive"))
    lag = r.platform_angles[:, 0] - r.reference[:, 6]
    start, cycle = (int(c) for c in prog.cycle())
    first = np.sqrt(np.mean(lag[start : start + cycle] ** 2))
    last = np.sqrt(np.mean(lag[start + 7 * cycle : start + 8 * cycle] ** 2))
    assert last < 0.7 * first


def test_a_patient_drives_the_platform_and_meets_the_edges_of_the_programmes_range(prototype):
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(10), math.radians(10)),),
                            repetitions=1, rate=4.0)  # fmt: skip
    patient = load_patient("normal").with_effort(
        Effort("flexion-extension", "compensate", fraction=1.0),
        Effort("flexion-extension", "constant", 4.0, start=2.0, stop=6.0),
    )
    settings = InteractionSettings("active")
    r = _run(prototype, prog, patient, settings)
    assert r.stop_reason is StopReason.NONE
    psi = np.degrees(r.platform_angles[:, 0])
    pushed = (r.time > 4.0) & (r.time < 6.0)
    edge = 10.0 + math.degrees(4.0 / settings.edge_stiffness)
    assert psi[pushed].max() > 10.0 and psi[pushed].max() < edge + 0.5  # held past the edge by its spring
    assert abs(psi[-1] - np.degrees(r.reference[-1, 6])) < 0.5  # at the end it returned to the programme's pose


@pytest.mark.parametrize("mode", ["assistive", "resistive", "active"])
def test_the_interaction_torque_limit_stops_each_mode(prototype, mode):
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(10), math.radians(10)),),
                            repetitions=2, rate=6.0)  # fmt: skip
    limited = dataclasses.replace(load_patient("normal"), interaction_torque=6.0, soft_interaction_torque=None)
    patient = limited.with_effort(Effort("flexion-extension", "constant", -14.0, start=3.0))
    r = _run(prototype, prog, patient, InteractionSettings(mode, stiffness=150.0))
    assert r.stop_reason is StopReason.INTERACTION_TORQUE
    assert r.metrics["stop_category"] == "category 1"
    assert np.abs(r.state[-1, 2:4]).max() < 1e-4  # the drive at rest (braked, or held if the patient back-drives it)
    k = int(round(r.stop_time / 1e-3))
    assert abs(r.aux[k, 18]) > 5.0  # the true torque was at the limit: the estimate saw it
    assert r.stop_time > 3.0


def test_the_passive_mode_is_the_programme_itself(prototype):
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(10)),), repetitions=1,
                            rate=10.0)  # fmt: skip
    a = run_closed_loop(prototype, 1, prog.reference(), ClosedLoopOptions(patient=load_patient("normal")))
    b = _run(prototype, prog, load_patient("normal"), InteractionSettings("passive"))
    np.testing.assert_array_equal(a.record.state, b.record.state)
    np.testing.assert_array_equal(a.aux[:, 24:27], a.reference[:, 6:9])  # commanded: the programme
    assert b.metrics["therapy_mode"] == "passive"
