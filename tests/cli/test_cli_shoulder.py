"""``rehabkit shoulder``: synthesis, analysis, gears, pictures, and a synthesis that does not converge."""

import numpy as np
import pytest

from rehabkit.cli.main import main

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
    # solution 3's rho_L: printed 4.505851, FOG2 gives 24.505849 (the typo of spec §8.7)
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
