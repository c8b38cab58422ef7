"""Every CLI command with --json, and bad input: one line on stderr, exit status 2."""

import json
import subprocess
import sys

import pytest

from rehabkit.cli.main import main


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *args):
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    assert out.count("\n") == 1  # one JSON object on one line
    return json.loads(out)


def test_ik(capsys):
    p = run_json(capsys, "ankle", "ik", "--geometry", "prototype", "--mode", "1", "--psi-x", "30")
    assert p == pytest.approx({"q1_mm": -56.4361, "q2_mm": -56.4361}, abs=1e-4)
    p = run_json(capsys, "ankle", "ik", "-g", "table-4.1", "-m", "2", "--psi-y", "15", "--psi-z", "10")
    assert p == pytest.approx({"q1_mm": -56.9594, "q2_mm": -78.0421}, abs=1e-4)


def test_fk_reproduces_table_4_3(capsys):
    p = run_json(capsys, "ankle", "fk", "-g", "table-4.1", "-m", "1", "--q1", "-67.0407", "--q2", "-67.0407")
    assert len(p["solutions"]) == 8
    assert set(p["solutions"][0]) == {"X1_mm", "X2_mm", "Y1_mm", "Z1_mm", "Z2_mm"}
    assert all(len(v) == 2 for v in p["solutions"][0].values())
    assert len(p["assembly_modes"]) == 4
    working = [a for a in p["assembly_modes"] if a["working"]]
    assert len(working) == 1
    assert working[0]["B1_mm"] == pytest.approx([-50, 0, 86.6025], abs=2e-4)
    assert working[0]["psi_deg"] == pytest.approx([0, 0, 0], abs=1e-4)
    assert working[0]["branch"]["leg_signs"] == [1, 1] and working[0]["branch"]["det_A_sign"] == 1
    assert p["working_ambiguous"] is False and p["working_reason"] == "unique"
    thesis = run_json(
        capsys, "ankle", "fk", "-g", "table-4.1", "--q1", "-67.0407", "--q2", "-67.0407", "--variant", "thesis"
    )
    assert len(thesis["assembly_modes"]) == 4


def test_fk_mode_2_reports_two_poses_that_share_q(capsys):
    # the defect report: IK of (psi_y, psi_z) = (-13.548, -3.374) deg, then FK
    ik = run_json(capsys, "ankle", "ik", "-m", "2", "--psi-y", "-13.548", "--psi-z", "-3.374")
    q = [f"{ik['q1_mm']!r}", f"{ik['q2_mm']!r}"]
    p = run_json(capsys, "ankle", "fk", "-m", "2", "--q1", q[0], "--q2", q[1])
    assert p["working_ambiguous"] is True and p["working_reason"] == "ambiguous"
    assert not any(a["working"] for a in p["assembly_modes"])  # the mirror pose is no longer flagged
    either = [a for a in p["assembly_modes"] if a["working_candidate"]]
    assert len(either) == 2
    angles = sorted((a["psi_deg"] for a in either), key=lambda v: v[2])
    assert angles[0] == pytest.approx([0, -13.548, -3.374], abs=1e-9)
    assert angles[1] == pytest.approx([0, -11.8277, 2.3145], abs=1e-4)
    assert {a["branch"]["det_A_sign"] for a in either} == {-1, 1}
    assert all(a["branch"]["leg_signs"] == [1, 1] for a in either)
    # the robot as built cannot be there; at psi_y = 0 it is decided
    locked = run_json(capsys, "ankle", "fk", "-m", "2", "--q1", q[0], "--q2", q[1], "--lock-psi-y")
    assert locked["working_reason"] == "none" and not any(a["working"] for a in locked["assembly_modes"])
    ik = run_json(capsys, "ankle", "ik", "-m", "2", "--psi-z", "-3.374")
    locked = run_json(
        capsys, "ankle", "fk", "-m", "2", "--q1", f"{ik['q1_mm']!r}", "--q2", f"{ik['q2_mm']!r}", "--lock-psi-y"
    )
    assert locked["working_ambiguous"] is False and locked["working_reason"] == "psi_y lock"
    (working,) = [a for a in locked["assembly_modes"] if a["working"]]
    assert working["psi_deg"] == pytest.approx([0, 0, -3.374], abs=1e-9)
    # the table says it too
    code, out, _ = run(capsys, "ankle", "fk", "-m", "2", "--q1", q[0], "--q2", q[1])
    assert code == 0 and "either" in out and "undecidable from q alone" in " ".join(out.split())


def test_velocity_and_acceleration(capsys):
    p = run_json(capsys, "ankle", "velocity", "--psi-x", "20", "--psi-y", "10", "--rate-x", "100", "--rate-y", "50")
    assert [p["q1_dot_mm_s"], p["q2_dot_mm_s"]] == pytest.approx([-76.849886, -245.956079], rel=1e-6)
    assert p["derivative_route_q_dot_mm_s"] == pytest.approx([p["q1_dot_mm_s"], p["q2_dot_mm_s"]], rel=1e-12)
    p = run_json(
        capsys,
        "ankle",
        "acceleration",
        "-m",
        "2",
        "--psi-y",
        "10",
        "--psi-z",
        "8",
        "--rate-y",
        "40",
        "--rate-z",
        "-30",
        "--accel-y",
        "-120",
        "--accel-z",
        "180",
    )
    assert [p["q1_ddot_mm_s2"], p["q2_ddot_mm_s2"]] == pytest.approx([-283.4109, 373.1804], rel=1e-6)


def test_singularity_with_plot(capsys, tmp_path):
    png = tmp_path / "map.png"
    p = run_json(capsys, "ankle", "singularity", "-m", "2", "--grid", "41", "--plot", str(png))
    assert p["min_abs_det_A_mm3"] == 0.0
    assert p["singular_points_found"] > 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p = run_json(capsys, "ankle", "singularity", "-m", "1", "--grid", "41")
    assert p["type2_points"] == 0 and p["min_abs_det_A_mm3"] > 1e6


@pytest.mark.parametrize(
    "args, message",
    [
        (["ankle", "ik", "--psi-x", "46"], "psi_x = 46 deg is beyond the range of motion (limit 45.8 deg)"),
        (["ankle", "ik", "--psi-x", "-29.8", "--psi-y", "36"], "leg 1 cannot reach the pose"),
        (["ankle", "ik", "--psi-z", "5"], "mode 1 does not move psi_z; it must be 0"),
        (["ankle", "ik", "--psi-x", "nan"], "Invalid value for '--psi-x': nan is not a finite number"),
        (["ankle", "ik", "--psi-x", "abc"], "Invalid value for '--psi-x'"),
        (["ankle", "ik", "--mode", "3"], "operating mode must be 1 or 2"),
        (["ankle", "ik", "--geometry", "nowhere.toml"], "cannot read geometry file 'nowhere.toml'"),
        (["ankle", "ik", "--geometry", "tablet"], "geometry must be one of"),
        (["ankle", "fk", "--q1", "inf"], "Invalid value for '--q1': inf is not a finite number"),
        (["ankle", "fk", "--q1", "500", "--q2", "-500"], ""),
        (["ankle", "fk", "--lock-psi-y"], "the psi_y lock belongs to mode 2"),
        (["ankle", "velocity", "--psi-x", "20", "--rate-z", "5"], "mode 1 does not move psi_z"),
        (["ankle", "singularity", "--plot", "map.jpg"], "--plot must name a .png file"),
        (["ankle", "nonsense"], "No such command"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    code, out, err = run(capsys, *args, "--json")
    if args[1] == "fk" and message == "":
        # far-apart sliders: the polynomial has no real root; no assembly mode, not an error
        assert code == 0
        assert json.loads(out)["assembly_modes"] == []
        return
    assert code == 2
    assert out == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err


def test_bad_geometry_file_is_refused(capsys, tmp_path):
    path = tmp_path / "g.toml"
    path.write_text("[lengths]\nb_mm = -1\n")
    code, _, err = run(capsys, "ankle", "ik", "--geometry", str(path))
    assert code == 2 and "length 'b_mm' = -1 mm is below its physical bound (limit >= 1 mm)" in err


def test_geometry_file_is_used(capsys, tmp_path):
    path = tmp_path / "g.toml"
    path.write_text("[lengths]\nb_mm=85\nc_mm=135\nd1_mm=207.5\nd2_mm=207.5\ne12_mm=100\ne13_mm=100\ne23_mm=100\n")
    p = run_json(capsys, "ankle", "ik", "--geometry", str(path), "--psi-y", "10")
    assert p == pytest.approx({"q1_mm": -55.1978, "q2_mm": -79.6066}, abs=1e-4)


def test_console_script_and_demo(tmp_path):
    out = tmp_path / "demo"
    proc = subprocess.run(
        [sys.executable, "-m", "rehabkit.cli.main", "demo", "--out", str(out), "--grid", "31"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Home pose" in proc.stdout and "-8.2367" in proc.stdout
    assert "assembly" in proc.stdout.lower() or "real" in proc.stdout
    assert (out / "singularity_map.png").read_bytes()[:4] == b"\x89PNG"
    # the therapy runs on the MuJoCo plant, with frames of the multibody scene in the report
    for name in ("co-simulation", "flexion-test", "co-simulation-feasible"):
        report = (out / name / "report.html").read_text()
        assert "multibody frames" in report and "MuJoCo multibody model" in report, name
        assert (out / name / "multibody_frames.png").read_bytes()[:4] == b"\x89PNG"
    assert "times slower" in proc.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "rehabkit.cli.main", "ankle", "ik", "--psi-x", "99"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr


def test_statics(capsys):
    p = run_json(capsys, "ankle", "statics", "--psi-x", "-29.8", "--massless")
    assert p["rod1_force_N"] == pytest.approx(p["rod2_force_N"])
    assert 300 < p["rod1_force_N"] < 316  # toward the thesis's 315 N peak at -30 deg
    assert p["actuator1_force_N"] > 0 and abs(p["post_couple_Nm"]) < 1e-9
    assert set(p["joint_forces_N"]) == {"0F1", "0F2", "1F3", "2F4", "3F5", "4F5", "0F5"}
    p = run_json(capsys, "ankle", "statics", "--psi-x", "20", "--psi-y", "15")
    assert p["masses"] == "prototype-estimate" and abs(p["post_couple_Nm"]) > 1e-3
    code, _, err = run(capsys, "ankle", "statics", "--leg-load", "nan")
    assert code == 2 and "'--leg-load': nan is not a finite number" in err


def test_sizing_command(capsys):
    p = run_json(capsys, "ankle", "sizing", "--profile", "co-simulation")
    assert not p["ok"] and p["actuators"][0]["peak_motor_speed_rpm"] == pytest.approx(2796.3, abs=0.5)
    p = run_json(capsys, "ankle", "sizing", "--profile", "flexion-test")
    assert p["ok"]


def test_therapy_command_with_outputs(capsys, tmp_path):
    out = tmp_path / "run"
    p = run_json(capsys, "ankle", "therapy", "--repetitions", "1", "--out", str(out))
    for key in ("max_actuator_error_mm", "rms_actuator_error_mm", "max_platform_error_deg", "max_voltage_V",
                "stopped", "stop_reason"):  # fmt: skip
        assert key in p
    assert p["stopped"] is False and p["stop_reason"] is None and p["max_actuator_error_mm"] < 1.0
    for name in ("timeseries.csv", "actuator_tracking.png", "platform_angles.png", "voltages.png", "forces.png",
                 "report.html", "programme.toml"):  # fmt: skip
        assert (out / name).stat().st_size > 0
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,q1_ref_mm,q1_encoder_mm")


def test_therapy_refuses_the_co_simulation_profile_unless_told(capsys):
    code, out, err = run(capsys, "ankle", "therapy", "--profile", "co-simulation", "--allow-beyond-range", "--json")
    assert code == 2 and "beyond the motor" in err and "--ignore-motor-limits" in err and out == ""
    code, out, err = run(capsys, "ankle", "therapy", "--profile", "co-simulation", "--allow-beyond-range",
                         "--ignore-motor-limits", "--json")  # fmt: skip
    p = json.loads(out)
    assert p["motor_limits_ok"] is False and p["motor_limit_violations"]
    assert code == 3 and p["stopped"] is True  # run anyway, the motor cannot follow: a protective stop


@pytest.mark.parametrize("fault, reason", [("encoder-dropout@2", "sensor-missing"), ("sensor-spike@2", None),
                                           ("actuator-stall@2", "actuator-stalled"),
                                           ("emergency-stop@2", "emergency-stop")])  # fmt: skip
def test_therapy_fault_injection(capsys, fault, reason):
    """A protective stop exits with status 3 (the record written); a rejected spike completes with 0."""
    code, out, err = run(capsys, "ankle", "therapy", "--repetitions", "1", "--inject-fault", fault, "--json")
    p = json.loads(out)
    assert code == (0 if reason is None else 3), err
    assert p["stopped"] is (reason is not None) and p["stop_reason"] == reason
    if reason is not None:
        assert p["stop_time_s"] >= 2.0 and p["stop_category"] in ("category 0", "category 1")
    code, out, _ = run(capsys, "ankle", "therapy", "--repetitions", "1", "--inject-fault", fault)
    assert ("STOPPED at" in out) is (reason is not None) and ("Completed" in out) is (reason is None)


def test_therapy_bad_input(capsys, tmp_path):
    code, _, err = run(capsys, "ankle", "therapy", "--inject-fault", "meltdown@3")
    assert code == 2 and "fault kind must be one of" in err
    code, _, err = run(capsys, "ankle", "therapy", "--positive-deg", "60")
    assert code == 2 and "flexion amplitude 60 deg is beyond the range of motion" in err
    bad = tmp_path / "p.toml"
    bad.write_text("mode = 1\n")
    code, _, err = run(capsys, "ankle", "therapy", "--programme", str(bad))
    assert code == 2 and "missing key" in err


def test_therapy_control_period(capsys):
    fast = run_json(capsys, "ankle", "therapy", "--repetitions", "1", "--period-ms", "1", "--gains", "thesis")
    slow = run_json(capsys, "ankle", "therapy", "--repetitions", "1", "--period-ms", "4", "--gains", "thesis")
    assert slow["programme_s"] == pytest.approx(fast["programme_s"], abs=0.01)
    assert fast["max_actuator_error_mm"] < slow["max_actuator_error_mm"]


def test_mode_2_runs_as_built_with_psi_y_locked(capsys):
    p = run_json(capsys, "ankle", "therapy", "--mode", "2", "--movement", "inversion-eversion", "--positive-deg", "15",
                 "--negative-deg", "15", "--repetitions", "1")  # fmt: skip
    assert not p["stopped"] and p["max_actuator_error_mm"] < 1.0 and p["max_platform_error_deg"] < 0.5
    code, _, err = run(capsys, "ankle", "statics", "--mode", "2", "--json")
    assert code == 2 and "--lock-psi-y" in err
    p = run_json(capsys, "ankle", "statics", "--mode", "2", "--lock-psi-y")
    assert p["residual"] < 1e-9 and p["lock_couple_Nm"] is not None
    code, _, err = run(capsys, "ankle", "statics", "--mode", "2", "--lock-psi-y", "--psi-y", "5", "--json")
    assert code == 2 and "psi_y is locked" in err


def test_therapy_on_the_mujoco_plant(capsys):
    p = run_json(capsys, "ankle", "therapy", "--repetitions", "1", "--plant", "mujoco")
    assert p["plant"] == "mujoco" and 0 < p["max_constraint_violation_m"] < 1e-6
    assert p["max_actuator_error_mm"] < 1.0 and not p["stopped"]
    p = run_json(capsys, "biped", "simulate", "--experiment", "gait", "--cycles", "0.2", "--plant", "mujoco")
    assert p["plant"] == "mujoco" and p["max_constraint_violation_m"] == 0.0
    code, _, err = run(capsys, "ankle", "therapy", "--plant", "adams", "--json")
    assert code == 2 and "mujoco" in err


@pytest.mark.parametrize("args, words", [
    (("--duration", "1e9"), ("session length", "7200")),
    (("--rate", "1e-9"), ("session length", "1e-09 rep/min")),
    (("--positive-deg", "-30"), ("-30 deg",)),
    (("--out", "/proc/no/such/folder"), ("--out",)),
])  # fmt: skip
def test_absurd_therapy_input_is_refused_at_once(capsys, args, words):
    code, out, err = run(capsys, "ankle", "therapy", *args, "--json")
    assert code == 2 and out == "" and err.startswith("error:")
    for w in words:
        assert w in err
