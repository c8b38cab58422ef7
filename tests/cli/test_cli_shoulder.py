"""``rehabkit shoulder``: synthesis, analysis, gears, pictures, and a synthesis that does not converge."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from rehabkit.cli.main import main
from rehabkit.mechanisms.shoulder.geometry import load_shoulder

from ..mechanisms.shoulder.probe import imports_of
from .test_cli import run, run_json


def test_kinematic_synthesis_json_and_pictures(capsys, tmp_path):
    p = run_json(capsys, "shoulder", "synthesize", "--kind", "kinematic", "--seed", "3", "--out", str(tmp_path))
    assert set(p) >= {"objective", "b1", "d1", "phi_deg", "eta_deg", "arcs_deg"}
    assert p["objective"] < 1e-10 and len(p["phi_deg"]) == 7 and len(p["arcs_deg"]) == 3
    assert np.linalg.norm(p["b1"]) == pytest.approx(1.0) and np.linalg.norm(p["d1"]) == pytest.approx(1.0)
    assert (tmp_path / "mechanism.png").read_bytes()[:4] == b"\x89PNG"
    html = (tmp_path / "mechanism.html").read_text()
    assert len(html) > 3_000_000 and 'src="http' not in html  # plotly.js embedded, no script fetched
    again = run_json(capsys, "shoulder", "synthesize", "--kind", "kinematic", "--seed", "3")
    assert again["b1"] == p["b1"]  # the same seed, the same solution


def test_static_synthesis_reports_ratios(capsys):
    p = run_json(capsys, "shoulder", "synthesize", "--kind", "static", "--seed", "0")
    assert p["objective"] < 1e-10 and len(p["ratios"]) >= 4
    # the real 15-kg load at 0.8 m: every solution holds the bound, a third of the moment about a0 (docs/shoulder.md)
    assert max(abs(t) for row in p["holding_torques_N_m"] for t in row) == pytest.approx(37.88, abs=0.01)


def test_a_synthesis_that_does_not_converge_exits_1(capsys):
    code, out, err = run(capsys, "shoulder", "synthesize", "--kind", "static", "--formulation", "thesis",
                         "--right-angle-links", "--starts", "2", "--json")  # fmt: skip
    assert code == 1 and out == "" and "did not converge" in err and "best objective" in err


def test_analyze_and_gears(capsys):
    p = run_json(capsys, "shoulder", "analyze", "--phi", "20", "--eta", "10", "--solution", "thesis-static-1")
    assert len(p["holding_torques_N_m"]) == 3 and np.linalg.norm(p["e"]) == pytest.approx(1.0)
    g = run_json(capsys, "shoulder", "gears", "--solution", "thesis-static-3")
    # solution 3's rho_L: printed 4.505851, FOG2 gives 24.505849 (the typo S7 of docs/deviations.md)
    assert g["cones_deg"]["rho_L"] == pytest.approx(24.505849, abs=1e-4)
    assert g["printed_cones_deg"]["rho_L"] == pytest.approx(4.505851, abs=1e-6)
    for name in ("rho_D2", "rho_G", "rho_H", "rho_J", "rho_K"):
        assert g["cones_deg"][name] == pytest.approx(g["printed_cones_deg"][name], abs=1e-4)
    assert main(["shoulder", "gears", "--solution", "thesis-kinematic-9", "--json"]) == 2


@pytest.mark.parametrize("args, words", [
    (("shoulder", "synthesize", "--starts", "1000000000"), ("--starts", "1000000000", "200000")),
    (("shoulder", "synthesize", "--kind", "static", "--starts", "100000"), ("--starts", "200")),
    (("shoulder", "synthesize", "--seed", "-5"), ("--seed",)),
    (("shoulder", "synthesize", "--formulation", "thesis"), ("--kind static",)),
    (("shoulder", "analyze", "--mass-kg", "1e308"), ("--mass-kg", "1000")),
    (("shoulder", "analyze", "--lever-m", "-1"), ("--lever-m", "-1")),
    (("shoulder", "analyze", "--phi", "inf"), ("--phi", "inf")),
])  # fmt: skip
def test_absurd_shoulder_input_is_refused(capsys, args, words):
    code, out, err = run(capsys, *args, "--json")
    assert code == 2 and out == "" and err.startswith("error:")
    for w in words:
        assert w in err


def test_a_saved_solution_is_a_geometry_for_analyze(capsys, tmp_path):
    p = run_json(capsys, "shoulder", "synthesize", "--seed", "5", "--starts", "4", "--out", str(tmp_path))
    saved = tmp_path / "solution.toml"
    assert p["files"]["toml"] == str(saved) and saved.is_file()
    a = run_json(capsys, "shoulder", "analyze", "--phi", "10", "--eta", "-20", "--mu", "30", "--solution", str(saved))
    assert a["solution"] == str(saved)
    assert len(a["holding_torques_N_m"]) == 3 and np.linalg.norm(a["e"]) == pytest.approx(1.0)
    g = load_shoulder(saved)
    np.testing.assert_allclose(g.b1, p["b1"], atol=1e-15)
    np.testing.assert_allclose(np.degrees(g.arcs), p["arcs_deg"], atol=1e-12)
    # a kinematic solution has no gear ratios: gears refuses it with one line
    code, out, err = run(capsys, "shoulder", "gears", "--solution", str(saved), "--json")
    assert code == 2 and out == "" and "no gear ratios" in err and err.count("\n") == 1


def test_a_geometry_file_gives_what_its_builtin_gives(capsys, tmp_path):
    path = tmp_path / "sol3.toml"
    path.write_text(load_shoulder("thesis-static-3").to_toml(), encoding="utf-8")
    args = ("--phi", "20", "--eta", "10", "--mu", "-5")
    by_file = run_json(capsys, "shoulder", "analyze", *args, "--solution", str(path))
    by_name = run_json(capsys, "shoulder", "analyze", *args, "--solution", "thesis-static-3")
    assert set(by_file) == set(by_name)
    np.testing.assert_allclose(by_file["holding_torques_N_m"], by_name["holding_torques_N_m"], atol=1e-10)
    g = run_json(capsys, "shoulder", "gears", "--solution", str(path))
    assert g["printed_cones_deg"] is None  # a file has no printed cones; its arcs come from its axes
    assert g["cones_deg"]["rho_L"] == pytest.approx(24.505849, abs=1e-3)
    assert g["ratios"] == run_json(capsys, "shoulder", "gears", "--solution", "thesis-static-3")["ratios"]


def test_a_bad_solution_is_one_line_naming_it(capsys, tmp_path):
    code, out, err = run(capsys, "shoulder", "analyze", "--solution", "thesis-static-0", "--json")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "'thesis-static-0'" in err and "thesis-kinematic-1" in err and "thesis-static-4" in err
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[axes]\nb1 = [1, 0, 0]\n', encoding="utf-8")
    code, out, err = run(capsys, "shoulder", "gears", "--solution", str(bad), "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and "bad.toml" in err and "needs d1" in err


ANALYZE = """
import contextlib, io
from rehabkit.cli.main import main
with contextlib.redirect_stdout(io.StringIO()) as buffer:
    assert main(["shoulder", "analyze", "--phi", "20", "--solution", "thesis-static-2", "--json"]) == 0
print(buffer.getvalue().strip())
"""


def test_analyze_loads_no_compiled_code_of_the_shoulder():
    """``rehabkit shoulder analyze`` in a fresh interpreter: no shoulder module imports numba or an optimiser."""
    probe = imports_of(ANALYZE)
    assert json.loads(probe.stdout)["solution"] == "thesis-static-2"
    assert probe.loaded_by_shoulder() == {}, probe.loaded_by_shoulder()
    for module in ("synthesis", "static_synthesis", "_synthesis_kernels", "_static_synthesis_kernels"):
        assert not probe.loaded(f"rehabkit.mechanisms.shoulder.{module}"), module


def test_analyze_does_not_import_numba():
    probe = imports_of(ANALYZE)
    if probe.loaded("numba") and not probe.loaded_by_shoulder():
        pytest.skip(f"numba is imported by {probe.importers['numba']}, outside the shoulder's code")
    assert not probe.loaded("numba")


def test_the_command_module_imports_only_light_modules():
    probe = imports_of("import rehabkit.cli.shoulder")
    shoulder_modules = {m for m in probe.modules if m.startswith("rehabkit.mechanisms.shoulder")}
    assert shoulder_modules == set(), shoulder_modules
    assert probe.loaded_by_shoulder() == {}


def test_a_fresh_process_loads_the_compiled_solver_from_numbas_cache():
    """The first synthesis of a process compiles only on the very first run; later processes load the cache.

    The cache is numba's own (beside the installed sources), the one a user's runs share: the first run here
    fills it if no earlier test did, and the second must load everything from it.
    """
    env = dict(os.environ, NUMBA_DEBUG_CACHE="1")
    command = [sys.executable, "-m", "rehabkit.cli.main", "shoulder", "synthesize", "--kind", "kinematic", "--json"]
    first = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stderr
    second = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert second.returncode == 0, second.stderr
    assert json.loads(second.stdout.splitlines()[-1])["b1"] == json.loads(first.stdout.splitlines()[-1])["b1"]
    log = second.stdout + second.stderr
    assert "data loaded" in log and "_synthesis_kernels.solve_batch" in log
    assert "data saved" not in log  # nothing compiled
