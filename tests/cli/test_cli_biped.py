"""``rehabkit biped``: dynamics, gait, simulate, a person's legs, and bad input."""

import numpy as np
import pytest

from .test_cli import run, run_json


def test_dynamics_json(capsys):
    p = run_json(capsys, "biped", "dynamics", "--q", "0.17,-0.52,0.3,0,0,0", "--qd", "0.5,-1,0.8,0,0,0")
    assert set(p) >= {"M_kg_m2", "C_qd_Nm", "g_Nm"}
    M = np.array(p["M_kg_m2"])
    assert M.shape == (6, 6) and np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
    assert np.allclose(M[:3, 3:], 0.0)  # the legs are coupled only through the fixed hip
    assert len(p["C_qd_Nm"]) == 6 and len(p["g_Nm"]) == 6
    assert p["g_Nm"][3:] == pytest.approx([0, 0, 0], abs=1e-12)
    assert p["C_qd_Nm"][3:] == pytest.approx([0, 0, 0], abs=1e-12)
    printed = run_json(capsys, "biped", "dynamics", "--q", "0.17,-0.52,0.3,0,0,0", "--qd", "0.5,-1,0.8,0,0,0",
                       "--variant", "printed")  # fmt: skip
    assert not np.allclose(printed["C_qd_Nm"], p["C_qd_Nm"])  # the printed C lacks a term (spec §12.2 item 9)


def test_gait_at_percent_reproduces_table_4_7(capsys):
    p = run_json(capsys, "biped", "gait", "--at-percent", "10")
    # right leg at 10 %: hip 22.683, knee 21 (robot sign -1), ankle 1; left leg at 60 %: -5.136, -53.037, -16
    assert p["q_deg"] == pytest.approx([22.683, -21.0, 1.0, -5.136, -53.037, -16.0], abs=1e-3)


def test_simulate_position_and_gait_with_outputs(capsys, tmp_path):
    p = run_json(capsys, "biped", "simulate", "--experiment", "position", "--duration", "4")
    assert p["settling_time_s"]["right_hip"] == pytest.approx(0.39, abs=0.015)
    assert not p["stopped"] and p["law"] == "4.3"  # the law as the user names it: its equation number
    assert run_json(capsys, "biped", "simulate", "--experiment", "position", "--duration", "0.1", "--law", "2.79")[
        "law"] == "2.79"  # fmt: skip
    out = tmp_path / "gait"
    p = run_json(capsys, "biped", "simulate", "--experiment", "gait", "--cycles", "0.25", "--out", str(out))
    for key in ("csv", "joint_angles", "errors", "torques", "motors", "sagittal_patterns", "animation"):
        assert (out / p["files"][key].split("/")[-1]).exists(), key
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert "right_hip_deg" in header and "left_ankle_torque_Nm" in header
    # files are created with the permissions the umask gives, not the temporary files' 0600
    import os

    mask = os.umask(0)
    os.umask(mask)
    for name in ("timeseries.csv", "joint_angles.png", "gait.gif"):
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~mask, name


def test_a_persons_legs(capsys):
    small = run_json(capsys, "biped", "simulate", "--experiment", "gait", "--cycles", "0.5", "--height-m", "1.55",
                     "--mass-kg", "50")  # fmt: skip
    tall = run_json(capsys, "biped", "simulate", "--experiment", "gait", "--cycles", "0.5", "--height-m", "1.95",
                    "--mass-kg", "100")  # fmt: skip
    assert tall["peak_torque_Nm"]["right_hip"] > 2 * small["peak_torque_Nm"]["right_hip"]
    assert "1.95 m" in tall["model"]


def test_biped_bad_input(capsys):
    code, _, err = run(capsys, "biped", "dynamics", "--q", "1,2,3", "--json")
    assert code == 2 and "six values" in err
    code, _, err = run(capsys, "biped", "dynamics", "--q", "3,0,0,0,0,0", "--json")
    assert code == 2 and "right hip angle" in err and "limit" in err
    code, _, err = run(capsys, "biped", "gait", "--at-percent", "120", "--json")
    assert code == 2 and "120" in err
    code, _, err = run(capsys, "biped", "simulate", "--height-m", "2.5", "--mass-kg", "80", "--json")
    assert code == 2 and "height" in err
    code, _, err = run(capsys, "biped", "simulate", "--height-m", "1.8", "--json")
    assert code == 2 and "--mass-kg" in err
    code, _, err = run(capsys, "biped", "simulate", "--experiment", "running", "--json")
    assert code == 2 and "position or gait" in err


@pytest.mark.parametrize("args, words", [
    (("biped", "dynamics", "--qd", "1e308,1e308,0,0,0,0"), ("--qd", "1e+308", "1000")),
    (("biped", "simulate", "--kp", "1e12,1,1,1,1,1"), ("--kp", "1e+12", "100000")),
    (("biped", "simulate", "--kv", "-1,1,1,1,1,1"), ("--kv", "-1", "below")),
    (("biped", "simulate", "--cycles", "1e-9"), ("--cycles", "1e-09")),
    (("biped", "simulate", "--duration", "nan"), ("--duration", "nan")),
    (("biped", "simulate", "--set-points", "200,0,0,0,0,0"), ("--set-points", "200", "180")),
    (("biped", "simulate", "--set-points", "150,0,0,0,0,0"), ("right hip", "150", "140")),
    (("biped", "simulate", "--out", "/proc/no/such/folder"), ("--out",)),
    (("biped", "gait", "--at-percent", "100.0001"), ("100.0001",)),
])  # fmt: skip
def test_absurd_biped_input_is_refused_before_running(capsys, args, words):
    code, out, err = run(capsys, *args, "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("error:")
    for w in words:
        assert w in err


def test_a_diverging_simulation_reports_null_not_nan(capsys):
    """Derivative gains beyond the 1-kHz hold's stability: the supervisor stops it; overflowing metrics are null."""
    p = run_json(capsys, "biped", "simulate", "--kv", "1e4,1e4,1e4,1e4,1e4,1e4", "--cycles", "0.1")
    assert p["stopped"] and p["stop_reason"] == "joint-limit" and p["diverged"]


def test_the_command_lines_joint_keys_are_the_simulations():
    from rehabkit.cli.biped import JOINTS
    from rehabkit.mechanisms.biped.simulation import JOINT_KEYS

    assert JOINTS == JOINT_KEYS


@pytest.mark.parametrize("args, line", [
    (("biped", "dynamics", "--q", "1,2,3"), "--q must have six values (right hip, knee, ankle, left ...), got 3"),
    (("biped", "simulate", "--kp", "a,1,1,1,1,1"), "--kp must be six comma-separated numbers, got 'a,1,1,1,1,1'"),
    (("biped", "simulate", "--kv", "1,nan,1,1,1,1"), "--kv must be finite, got '1,nan,1,1,1,1'"),
    (("biped", "dynamics", "--q", "0,0,1e999,0,0,0"), "--q must be finite, got '0,0,1e999,0,0,0'"),
])  # fmt: skip
def test_a_joint_vector_that_does_not_parse_is_named_in_one_line(capsys, args, line):
    code, out, err = run(capsys, *args, "--json")
    assert code == 2 and out == "" and err == f"error: {line}\n"


@pytest.mark.parametrize("args, line", [
    (("biped", "simulate", "--kp", "-1e9,1,1,1,1,1"),
     "--kp (right hip) = -1e+09 N m/rad is below its physical bound (limit >= 0 N m/rad)"),
    (("biped", "simulate", "--kv", "1,1,1,1,2e4,-1"),
     "--kv (left knee) = 20000 N m s/rad is beyond its physical bound (limit <= 10000 N m s/rad)"),
    (("biped", "dynamics", "--qd", "0,0,-1e308,0,0,0"),
     "--qd (right ankle) = -1e+308 rad/s is below its physical bound (limit >= -1000 rad/s)"),
    (("biped", "simulate", "--set-points", "0,0,0,-200,0,0"),
     "--set-points (left hip) = -200 deg is below its physical bound (limit >= -180 deg)"),
])  # fmt: skip
def test_a_joint_value_beyond_its_bound_is_one_line_in_the_bounds_words(capsys, args, line):
    """The library's wording (core.bounds): the option and the joint, the value with its unit, and the limit."""
    code, out, err = run(capsys, *args, "--json")
    assert code == 2 and out == "" and err == f"error: {line}\n"


def test_the_command_lines_joint_vectors_keep_the_bounds_limits(capsys):
    ok = run_json(capsys, "biped", "dynamics", "--qd", "1000,-1000,0,0,0,0")  # the limits themselves are accepted
    assert len(ok["g_Nm"]) == 6
    p = run_json(capsys, "biped", "simulate", "--experiment", "position", "--duration", "0.01",
                 "--set-points", "0,0,0,0,0,0", "--kp", "0,0,0,0,0,100000", "--kv", "0,0,0,0,0,10000")  # fmt: skip
    assert "stopped" in p
