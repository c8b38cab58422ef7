"""The CLI under hostile input (issue 12): one line on stderr, the right exit status, never a traceback."""

import errno
import math

import pytest

from rehabkit.cli.main import EXIT_INTERNAL, error_line, main

PROTOTYPE_MM = dict(b=115.37157978, c=100.45008479, d1=206.0, d2=206.0, e12=118.18195393, e13=172.98539394,
                    e23=172.98539394)  # fmt: skip


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def _geometry_file(tmp_path, **changes):
    path = tmp_path / "g.toml"
    lengths = {**PROTOTYPE_MM, **changes}
    path.write_text("[lengths]\n" + "".join(f"{k}_mm = {v!r}\n" for k, v in lengths.items()))
    return str(path)


def _one_error(code, out, err, *words):
    assert code == 2, err
    assert out == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err


@pytest.mark.parametrize("changes, command, words", [
    (dict(d1=1e308, d2=1e308), ("ankle", "fk"), ("length 'd1_mm' = 1e+308 mm", "limit <= 2000 mm")),
    (dict(e12=1e-300), ("ankle", "ik"), ("length 'e12_mm' = 1e-300 mm", "limit >= 1 mm")),
    (dict(e12=1e-300), ("ankle", "singularity", "--grid", "11"), ("e12_mm", "limit >= 1 mm")),
    (dict(e12=1e-300), ("ankle", "statics"), ("e12_mm", "limit >= 1 mm")),
    (dict(e12=1e-300), ("ankle", "sizing"), ("e12_mm", "limit >= 1 mm")),
    (dict(e12=1e-300), ("ankle", "therapy"), ("e12_mm", "limit >= 1 mm")),
    (dict(d2=2000.0, e13=2000.0, e23=172.98), ("ankle", "fk", "-m", "2"), ("height over B1-B2", "limit >= 0.001 m")),
])  # fmt: skip
def test_absurd_geometry_files_are_one_line(capsys, tmp_path, changes, command, words):
    code, out, err = run(capsys, *command, "-g", _geometry_file(tmp_path, **changes), "--json")
    _one_error(code, out, err, *words)


def test_the_issues_singularity_case_has_no_nan(capsys, tmp_path):
    import json

    code, out, err = run(capsys, "ankle", "singularity", "-g", _geometry_file(tmp_path, e13=2000.0, e23=2000.0),
                         "-m", "2", "--grid", "11", "--json")  # fmt: skip
    assert code == 0, err
    payload = json.loads(out)
    assert payload["reachable_points"] == 11 and payload["det_A_zero_crossings_deg"] == [[0.0, 0.0]]


@pytest.mark.parametrize("args, words", [
    (("ankle", "ik", "--mode", "-1"), ("operating mode must be 1 or 2, got -1",)),
    (("ankle", "therapy", "--mode", "-2"), ("operating mode must be 1 or 2, got -2",)),
    (("ankle", "ik", "--psi-x", "1e308", "--allow-beyond-range"), ("psi_x = 1e+308 deg", "limit |angle| < 90 deg")),
    (("ankle", "velocity", "--rate-x", "1e308"), ("rate psi_x", "limit |rate| <= 5729.58 deg/s")),
    (("ankle", "fk", "--q1", "1e300"), ("--q1 = 1e+300 mm is beyond its physical bound", "limit <= 4000 mm")),
    (("ankle", "statics", "--leg-load", "1e308"), ("--leg-load = 1e+308 N is beyond", "limit <= 5000 N")),
    (("ankle", "statics", "--leg-load", "-1"), ("--leg-load = -1 N is below", "limit >= 0 N")),
    (("ankle", "therapy", "--inject-fault", "encoder-dropout@1e9"), ("fault time = 1e+09 s", "limit <= 7200 s")),
    (("ankle", "therapy", "--inject-fault", "encoder-dropout@100"), ("session length 37.499 s", "limit <= 37.499 s")),
    (("ankle", "therapy", "--inject-fault", "foo@1"), ("fault kind must be one of", "'foo'")),
    (("ankle", "therapy", "--inject-fault", "@1.2.3"), ("fault kind must be one of",)),
    (("ankle", "therapy", "--inject-fault", "@."), ("fault kind must be one of",)),
    (("ankle", "therapy", "--inject-fault", "sensor-spike@-1"), ("fault time must be a number of seconds >= 0",)),
    (("ankle", "therapy", "--inject-fault", "sensor-spike@nan"), ("fault time must be a number of seconds >= 0",)),
    (("ankle", "therapy", "--period-ms", "nan"), ("'--period-ms': nan is not a finite number",)),
    (("ankle", "therapy", "--period-ms", "100"), ("--period-ms",)),
    (("ankle", "therapy", "--rate", "nan"), ("'--rate': nan is not a finite number",)),
    (("ankle", "sizing", "--rate", "1e308"), ("rate = 1e+308 rep/min is beyond", "limit <= 60 rep/min")),
    (("ankle", "sizing", "--positive-deg", "1e308"), ("amplitude 'positive' = 1e+308 deg", "limit < 90 deg")),
    (("ankle", "sizing", "--pause", "inf"), ("'--pause': inf is not a finite number",)),
    (("ankle", "therapy", "--duration", "-inf"), ("'--duration': -inf is not a finite number",)),
    (("ankle", "acceleration", "--accel-x", "nan"), ("'--accel-x': nan is not a finite number",)),
    (("ankle", "therapy", "-m", "2", "--movement", "abduction-adduction", "--positive-deg", "5"),
     ("psi_y is locked in mode 2",)),
    (("biped", "simulate", "--cycles", "1e-9"), ("--cycles",)),
    (("biped", "simulate", "--cycles", "nan"), ("'--cycles': nan is not a finite number",)),
    (("biped", "simulate", "--kp", "-1e9,1,1,1,1,1"), ("--kp", "-1e+09")),
    (("biped", "simulate", "--kv", "-1e308,1,1,1,1,1"), ("--kv",)),
    (("biped", "simulate", "--experiment", "position", "--set-points", "1e308,0,0,0,0,0"), ("--set-points",)),
    (("biped", "simulate", "--height-m", "nan", "--mass-kg", "70"), ("'--height-m': nan is not a finite number",)),
    (("shoulder", "analyze", "--mass-kg", "inf"), ("'--mass-kg': inf is not a finite number",)),
])  # fmt: skip
def test_absurd_options_are_one_line_naming_the_quantity_and_the_limit(capsys, args, words):
    code, out, err = run(capsys, *args, "--json")
    _one_error(code, out, err, *words)


def test_a_programme_that_is_not_utf8_names_the_file(capsys, tmp_path):
    path = tmp_path / "p.toml"
    path.write_bytes(b"mode = 1 # caf\xe9\n")
    code, out, err = run(capsys, "ankle", "sizing", "--programme", str(path), "--json")
    _one_error(code, out, err, f"programme file '{path}' is not UTF-8 text")
    geometry = tmp_path / "g.toml"
    geometry.write_bytes(b"[lengths] # \xff\n")
    code, out, err = run(capsys, "ankle", "ik", "-g", str(geometry), "--json")
    _one_error(code, out, err, f"geometry file '{geometry}' is not UTF-8 text")


def test_the_mode_2_abduction_message_tells_what_the_user_can_do():
    from rehabkit.mechanisms.ankle import load_ankle
    from rehabkit.mechanisms.ankle.session import check_programme
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme

    prog = TherapyProgramme(mode=2, movements=(Movement("abduction-adduction", 0.1, 0.1),), repetitions=1, rate=5.0)
    with pytest.raises(Exception) as err:
        check_programme(load_ankle("prototype"), prog)
    assert "Set allow_mode2_abduction" not in str(err.value) and "--mode 1" in str(err.value)


def test_os_errors_name_the_path_and_the_reason():
    line, code = error_line(OSError(errno.ENOSPC, "No space left on device", "/data/run/record.csv"))
    assert code == 2 and line == "/data/run/record.csv: No space left on device (errno 28)"
    line, code = error_line(PermissionError(errno.EACCES, "Permission denied", "/a", None, "/b"))
    assert line == "/a -> /b: Permission denied (errno 13)"


def test_numerical_failures_are_one_line_with_their_type():
    import numpy as np

    assert error_line(OverflowError(34, "Numerical result out of range")) == (
        "numerical failure (OverflowError: (34, 'Numerical result out of range'))", 2)
    line, code = error_line(np.linalg.LinAlgError("Singular matrix"))
    assert code == 2 and line == "numerical failure (LinAlgError: Singular matrix)"
    assert error_line(ValueError("--plot must name a .png file,\n got x")) == ("--plot must name a .png file, got x", 2)


def test_an_unexpected_exception_is_an_internal_error_and_debug_shows_the_traceback(capsys, monkeypatch):
    """An exception no handler expects (here: a KeyError raised by a command) is a bug: exit 70, one line;
    REHABKIT_DEBUG=1 adds the traceback."""
    import typer

    from rehabkit.cli import main as cli_main

    holder = typer.Typer()

    @holder.command()
    def boom() -> None:
        raise KeyError("slot")

    monkeypatch.setitem(cli_main.COMMANDS, "boom", ("tests.cli.test_hardening_cli", "_BOOM", "test only"))
    monkeypatch.setattr(__import__("tests.cli.test_hardening_cli", fromlist=["_BOOM"]), "_BOOM", holder, raising=False)
    code, out, err = run(capsys, "boom")
    assert code == EXIT_INTERNAL == 70
    assert err == "error: internal error (KeyError: 'slot'); this is a bug, please report it\n"
    monkeypatch.setenv("REHABKIT_DEBUG", "1")
    code, out, err = run(capsys, "boom")
    assert code == 70 and err.startswith("error: internal error (KeyError") and "Traceback" in err


def test_a_valid_run_is_unchanged(capsys):
    code, out, err = run(capsys, "ankle", "ik", "--psi-x", "30", "--json")
    assert code == 0 and err == ""
    assert math.isclose(__import__("json").loads(out)["q1_mm"], -56.4361, abs_tol=1e-4)
