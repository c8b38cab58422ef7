"""The biped on MuJoCo: M(q) and bias forces against our Lagrangian model, and the experiments on it."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from rehabkit.mechanisms.biped.anthropometry import model_from_person  # noqa: E402
from rehabkit.mechanisms.biped.dynamics import dynamics_terms  # noqa: E402
from rehabkit.mechanisms.biped.model import load_biped  # noqa: E402
from rehabkit.mechanisms.biped.simulation import gait_experiment, position_experiment  # noqa: E402
from rehabkit.multibody.biped import MujocoBipedPlant, build_biped, set_biped_state  # noqa: E402

from .test_ankle_mujoco import _full_inertia  # noqa: E402


@pytest.mark.parametrize("model", [load_biped(), model_from_person(1.8, 82.0)], ids=["p-a", "person"])
def test_mass_matrix_and_bias_forces_match_mujoco(model):
    mm = build_biped(model)
    rng = np.random.default_rng(7)
    idx = mm.info["dof"]
    for _ in range(25):
        q, qd = rng.uniform(-1.2, 1.2, 6), rng.uniform(-3, 3, 6)
        set_biped_state(mm, q, qd)
        M = _full_inertia(mm.model, mm.data)[np.ix_(idx, idx)]
        ours_m, ours_h, ours_g = dynamics_terms(model, q, qd)
        np.testing.assert_allclose(M, ours_m, atol=1e-12)
        np.testing.assert_allclose(mm.data.qfrc_bias[idx], ours_h + ours_g, atol=1e-11)


@pytest.mark.parametrize("motor_mode", ["post", "actuated"])
def test_experiments_on_mujoco_equal_the_equations_model(motor_mode):
    """Same RK4 step, same controller: MuJoCo's plant and ours give the same motion to rounding."""
    a = position_experiment(duration=2.0, motor_mode=motor_mode)
    b = position_experiment(duration=2.0, motor_mode=motor_mode, plant=MujocoBipedPlant())
    assert b.metrics["plant"] == "mujoco"
    assert np.max(np.abs(a.state - b.state)) < 1e-9
    g = gait_experiment(cycles=0.5, plant=MujocoBipedPlant())
    assert not g.metrics["stopped"] and g.metrics["plant"] == "mujoco"
    assert g.metrics["max_abs_error_deg"]["right_hip"] == pytest.approx(
        gait_experiment(cycles=0.5).metrics["max_abs_error_deg"]["right_hip"], abs=1e-9
    )
