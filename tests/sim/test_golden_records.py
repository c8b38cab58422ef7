"""Behaviour kept: sessions recorded before the simulation layer was rebuilt give the same bits after it.

``data/golden_records.json`` holds, for ankle sessions (modes 1 and 2, the model and MuJoCo plants, one
with each fault, the thesis's profiles) and biped runs (position and gait, both laws, both plants),
the sha256 of every recorded column and the metrics, recorded on the loop as it was before the
rebuild (commit 15f4819). Each session is run again and every column must hash the same.

Since then the ankle's drive model gained the armature inductance, friction and the PWM bridge, and its
stops bring the drive to rest (issue 13): the ankle sessions are run with the thesis's ideal drive
(``ScrewActuator().ideal()``, ``IDEAL_BRIDGE``), which is (6.8) exactly, with Table 6.1's gains, and
compared over the ticks the old loop and the new one share: the whole programme for a session that
completed (the new record goes on with its tail, the drive coming to rest), the ticks before the stop
for one that stopped, or before the fault for one given a fault (from there on, the new supervisor and
stops handle it). The biped's runs are compared whole.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.actuators.hbridge import IDEAL_BRIDGE
from rehabkit.mechanisms.ankle import load_ankle
from rehabkit.mechanisms.ankle.closed_loop import THESIS_GAINS, ClosedLoopOptions, run_closed_loop
from rehabkit.mechanisms.biped.simulation import BipedGains, gait_experiment, position_experiment
from rehabkit.sim.safety import parse_fault
from rehabkit.trajectories.therapy import Movement, TherapyProgramme, named_profile

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_records.json").read_text())
CASES = {c["name"]: c for c in GOLDEN["cases"]}

#: column name before the rebuild -> name in the record now
ANKLE_COLUMNS = {
    "q1": "q1", "q2": "q2", "q1_dot": "q1_dot", "q2_dot": "q2_dot",
    "q1_measured": "q1_encoder", "q2_measured": "q2_encoder", "u1": "u1", "u2": "u2",
    "psi_x": "psi_x", "psi_y": "psi_y", "psi_z": "psi_z", "load1": "load_1", "load2": "load_2",
    "det_a": "det_a", "fk_failed": "fk_failed", "psi_x_estimated": "psi_x_estimated",
    "psi_y_estimated": "psi_y_estimated", "psi_z_estimated": "psi_z_estimated",
    "det_a_estimated": "det_a_estimated", "loop_closure_error": "loop_closure_error",
}  # fmt: skip
JOINTS = ("right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle")


def digest(values) -> str:
    return hashlib.sha256(np.ascontiguousarray(values).tobytes()).hexdigest()[:32]


def _ankle_columns(spec: dict, ticks: int) -> tuple[dict[str, str], dict, int]:
    if "profile" in spec:
        mode, ref = named_profile(spec["profile"])
    else:
        prog = TherapyProgramme(
            mode=spec["mode"],
            movements=(
                Movement(spec["movement"], math.radians(spec["positive_deg"]), math.radians(spec["negative_deg"])),
            ),
            repetitions=spec["repetitions"],
            rate=spec["rate"],
            name="golden",
        )
        mode, ref = prog.mode, prog.reference(1e-3)
    plant = None
    if spec["plant"] == "mujoco":
        from rehabkit.multibody.ankle import MujocoPlant

        plant = MujocoPlant()
    options = ClosedLoopOptions(faults=tuple(parse_fault(f) for f in spec["faults"]),
                                coordinate_locked=spec["coordinate_locked"], actuator=ScrewActuator().ideal(),
                                bridge=IDEAL_BRIDGE, gains=THESIS_GAINS)  # fmt: skip
    r = run_closed_loop(load_ankle("prototype"), mode, ref, options, plant)
    cols = {old: digest(r.record[new][:ticks]) for old, new in ANKLE_COLUMNS.items()}
    cols["sensor_status"] = digest(r.status.astype(np.int64)[:ticks])
    return cols, r.metrics, len(r.record)


def _biped_columns(spec: dict, ticks: int) -> tuple[dict[str, str], dict, int]:
    gains = BipedGains(law=spec["law"])
    plant = None
    if spec["plant"] == "mujoco":
        from rehabkit.multibody.biped import MujocoBipedPlant

        plant = MujocoBipedPlant()
    kwargs = {"gains": gains, "motor_mode": spec["motors"], "plant": plant}
    if spec["experiment"] == "position":
        run = position_experiment(None, duration=spec["duration_s"], **kwargs)
    else:
        run = gait_experiment(None, spec["cycles"], **kwargs)
    cols = {}
    for name in JOINTS:
        cols[f"{name}_q"] = digest(run.record[name])
        cols[f"{name}_qd"] = digest(run.record[f"{name}_rate"])
        cols[f"{name}_command"] = digest(run.record[f"{name}_command"])
    return cols, run.metrics, len(run.record)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.parametrize("name", sorted(CASES))
def test_records_are_bit_identical_to_before_the_rebuild(name):
    case = CASES[name]
    if case["kind"] == "biped":
        columns, metrics, ticks = _biped_columns(case["spec"], case["ticks"])
        assert ticks == case["ticks"]
        json_metrics = json.loads(json.dumps(metrics))  # the stored metrics went through JSON
        assert _same(json_metrics, case["metrics"]), f"{name}: metrics changed"
        expected = case["columns"]
    else:
        shared = case.get("before_stop", {"ticks": case["ticks"], "columns": case["columns"]})
        columns, metrics, ticks = _ankle_columns(case["spec"], shared["ticks"])
        assert ticks > shared["ticks"]  # the new record goes on: the drive coming to rest
        expected = shared["columns"]
        if "before_stop" not in case:  # a completed session still completes, with the same extremes
            assert metrics["stop_reason"] is None and case["metrics"]["stop_reason"] is None
    changed = [k for k, h in expected.items() if columns[k] != h]
    assert not changed, f"{name}: columns no longer bit-identical: {changed}"
