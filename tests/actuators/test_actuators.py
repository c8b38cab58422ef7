"""Lead screw (5.1), the actuator model (6.1)-(6.9) and the Pololu 37D numbers: spec V23, V24, V27."""

import math

import numpy as np
import pytest

from rehabkit.actuators.catalog import POLOLU_37D_19
from rehabkit.actuators.dc_motor import TABLE_6_1, ScrewActuator, encoder_counts_per_metre
from rehabkit.actuators.lead_screw import ACME_8MM, LeadScrew
from rehabkit.errors import InvalidParameterError


@pytest.mark.parametrize("force, torque", [(70, 0.1347), (100, 0.1924), (157, 0.3021), (315, 0.6060)])
def test_v27_shigley_torque(force, torque):
    assert float(ACME_8MM.torque_to_move(force)) == pytest.approx(torque, abs=1e-4)


def test_torque_with_other_friction_and_the_lead_constant():
    for f, expected in ((0.10, 0.535), (0.20, 0.680)):
        screw = LeadScrew(8e-3, 7e-3, f, math.radians(14.5))
        assert float(screw.torque_to_move(315)) == pytest.approx(expected, abs=1e-3)
    assert ACME_8MM.radius_per_radian == pytest.approx(1.27324e-3, rel=1e-5)
    # frictionless screw: torque = F L / 2 pi, efficiency 1
    ideal = LeadScrew(8e-3, 7e-3, 0.0, math.radians(14.5))
    assert float(ideal.torque_to_move(100)) == pytest.approx(100 * 8e-3 / (2 * math.pi))
    assert ideal.efficiency() == pytest.approx(1.0)


def test_speed_conversion_deviation_d15():
    """(5.2) divides by p n_h and calls it rad/s; q'/L is rev/s. 41.1 mm/s -> 308 RPM, 372.8 mm/s -> 2796 RPM."""
    assert float(ACME_8MM.rpm_from_speed(41.10e-3)) == pytest.approx(308.25, abs=0.01)
    assert float(ACME_8MM.rpm_from_speed(372.84e-3)) == pytest.approx(2796.3, abs=0.1)
    assert float(ACME_8MM.angular_speed_from_speed(8e-3)) == pytest.approx(2 * math.pi)
    printed_rad_s = 41.10e-3 / (2e-3 * 4)  # (5.2) as printed
    assert float(ACME_8MM.angular_speed_from_speed(41.10e-3)) == pytest.approx(2 * math.pi * printed_rad_s)


def test_v23_motor_model_with_the_literal_p():
    assert TABLE_6_1.j_eq == pytest.approx(0.0647595797, abs=1e-9)
    assert TABLE_6_1.beta == pytest.approx(0.0494166667, abs=1e-9)
    assert TABLE_6_1.input_gain == pytest.approx(0.76307887, abs=1e-8)
    assert TABLE_6_1.alpha == pytest.approx(0.732602, abs=1e-6)


def test_motor_model_with_the_physical_p_deviation_d14():
    act = ScrewActuator(back_emf=0.1186)
    assert act.p == pytest.approx(1.27324e-3, rel=1e-5)
    assert act.j_eq == pytest.approx(0.3930587050, rel=1e-9)
    assert act.input_gain == pytest.approx(0.12572337, rel=1e-7)
    assert act.alpha == pytest.approx(4.603075, rel=1e-6)
    # the literal p overstates the screw's mechanical advantage by 2 pi
    assert TABLE_6_1.p / act.p == pytest.approx(2 * math.pi)


def test_model_equations_are_consistent():
    act = ScrewActuator(motor_friction=1e-4, guide_friction=2.0)
    v, a, xi = 0.03, 0.4, 80.0
    u = act.voltage_for(v, a, xi)
    assert float(act.acceleration(v, u, xi)) == pytest.approx(a)
    # (6.32): the shaft torque drives the carriage: tau_L = p F_q with F_q = m q'' + b_q q' + xi
    tau = act.shaft_torque(v, a, u)
    assert float(tau) == pytest.approx(act.p * (act.carriage_mass * a + act.guide_friction * v + xi))


def test_default_motor_respects_the_datasheet_free_speed():
    act = ScrewActuator()
    # free running at 12 V with no load: q' = beta u / alpha, i.e. k_e theta' = u (friction-free)
    speed = act.beta * 12.0 / act.alpha
    # k_e = 0.2154 is the free-running point rounded to 4 digits
    assert speed * 60 / act.lead == pytest.approx(POLOLU_37D_19.free_speed_rpm * 12.0 / (12.0 - 0.3 * 2.4), rel=1e-3)


def test_v24_encoder_scaling_and_pololu_consistency():
    assert encoder_counts_per_metre(ScrewActuator()) == pytest.approx(150_000.0)
    assert POLOLU_37D_19.counts_per_output_rev == pytest.approx(1200.0)
    assert POLOLU_37D_19.armature_resistance == pytest.approx(2.4)  # Table 6.1 R_a
    assert POLOLU_37D_19.torque_constant == pytest.approx(0.1186)  # Table 6.1 k_m
    assert POLOLU_37D_19.back_emf_constant == pytest.approx(0.2154, abs=1e-4)  # spec I25 alternative
    assert POLOLU_37D_19.free_speed_rpm == pytest.approx(500.0)


def test_bad_actuator_parameters():
    with pytest.raises(InvalidParameterError, match="carriage_mass"):
        ScrewActuator(carriage_mass=-1.0)
    with pytest.raises(InvalidParameterError, match="transmission"):
        ScrewActuator(transmission="magic")
    with pytest.raises(InvalidParameterError, match="friction coefficient"):
        LeadScrew(8e-3, 7e-3, 1.5, 0.2)
    with pytest.raises(InvalidParameterError, match="motor_friction"):
        ScrewActuator(motor_friction=np.nan)


def test_a_gear_motor_is_checked_against_its_datasheet_bounds():
    import dataclasses

    assert POLOLU_37D_19.encoder_counts_per_motor_rev == 64 and isinstance(
        POLOLU_37D_19.encoder_counts_per_motor_rev, int
    )
    for field, value, words in [
        ("stall_torque", float("nan"), "finite"),
        ("nominal_voltage", 1e308, "limit <= 1000 V"),
        ("gear_ratio", 0.5, "limit >= 1"),
        ("free_current", 6.0, "below its stall_current"),
    ]:
        with pytest.raises(InvalidParameterError, match=words):
            dataclasses.replace(POLOLU_37D_19, **{field: value})
