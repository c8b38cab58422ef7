"""The ankle robot on MuJoCo: its closed chains against our kinematics and dynamics, and the loop on it."""

import math

import numpy as np
import pytest

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.actuators.hbridge import IDEAL_BRIDGE

mujoco = pytest.importorskip("mujoco")

from numba import njit  # noqa: E402

from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, run_closed_loop  # noqa: E402
from rehabkit.mechanisms.ankle.dynamics import solve_inverse_dynamics  # noqa: E402
from rehabkit.mechanisms.ankle.geometry import load_ankle  # noqa: E402
from rehabkit.mechanisms.ankle.kinematics import solve_forward_kinematics  # noqa: E402
from rehabkit.mechanisms.ankle.session import fastest_feasible_profile, run_session  # noqa: E402
from rehabkit.mechanisms.ankle.sizing import size_actuators  # noqa: E402
from rehabkit.mechanisms.ankle.statics import PROTOTYPE_MASSES, AnkleLoads, passive_ankle_torque  # noqa: E402
from rehabkit.multibody import ankle as mj_ankle  # noqa: E402
from rehabkit.multibody._engine_kernels import call_mj_step  # noqa: E402
from rehabkit.multibody.engine import mj_step_address  # noqa: E402
from rehabkit.sim.safety import Fault, FaultKind, StopReason  # noqa: E402
from rehabkit.trajectories.bezier import PiecewiseProfile  # noqa: E402
from rehabkit.trajectories.therapy import AngleReference, Movement, TherapyProgramme, named_profile  # noqa: E402

MUJOCO = mj_ankle.MujocoPlant()


@pytest.fixture(scope="module")
def prototype():
    return load_ankle("prototype")


def _full_inertia(model, data):
    out = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, out)  # MuJoCo >= 4
    except TypeError:  # pragma: no cover - MuJoCo 3 takes (model, dst, qM)
        mujoco.mj_fullM(model, out, data.qM)
    return out


@njit(cache=False)
def _step_compiled(step, mp, dp, n):
    for _ in range(n):
        call_mj_step(step, mp, dp)


def test_mj_step_from_compiled_code_is_the_bindings_step(prototype):
    a, b = mj_ankle.build_ankle(prototype, 1), mj_ankle.build_ankle(prototype, 1)
    for mm in (a, b):
        mj_ankle.set_ankle_pose(mm, np.radians([25.0, -10.0, 0.0]))
        mm.data.ctrl[:] = (3.0, -2.0)
    for _ in range(300):
        mujoco.mj_step(a.model, a.data)
    _step_compiled(mj_step_address(), b.model_address, b.data_address, 300)
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)


@pytest.mark.parametrize("mode, pose_deg", [
    (1, (0, 0, 0)), (1, (30, 0, 0)), (1, (-20, 15, 0)), (1, (40, -30, 0)), (1, (-25, -20, 0)),
    (2, (0, 0, 0)), (2, (0, 0, 15)), (2, (0, 0, -20)),
])  # fmt: skip
def test_closed_chain_finds_the_forward_kinematics_pose(prototype, mode, pose_deg):
    """Sliders locked at IK(pose), the platform started 1.5 deg away: MuJoCo's constraints pull the chain
    back to the pose our forward kinematics gives for those sliders (mode 2 as built, psi_y locked)."""
    mm = mj_ankle.build_ankle(prototype, mode)
    pose = np.radians(pose_deg)
    mj_ankle.set_ankle_pose(mm, pose)
    m, d, info = mm.model, mm.data, mm.info
    q = np.array([d.qpos[info["qpos"]["slider1"]], d.qpos[info["qpos"]["slider2"]]])
    for j, e in enumerate(info["seize_eq"]):
        m.eq_data[e, 0] = q[j]
        d.eq_active[e] = True
    second = info["qpos"]["psi_x" if mode == 1 else "psi_z"]
    d.qpos[second] += math.radians(1.5)
    m.opt.gravity[:] = 0.0
    for _ in range(4000):  # 1 s
        mujoco.mj_step(m, d)
    angles = np.zeros(3)
    if not info["locked"]:
        angles[1] = d.qpos[info["qpos"]["psi_y"]]
    angles[0 if mode == 1 else 2] = d.qpos[second]
    fk = solve_forward_kinematics(prototype, mode, q, seed=pose).angles
    np.testing.assert_allclose(angles, fk, atol=2e-6)
    np.testing.assert_allclose(fk, pose, atol=1e-9)


def test_inverse_dynamics_agrees_with_mujoco_over_the_flexion_test(prototype):
    """Actuator forces over the physical flexion test (spec §10.5): our stacked Newton-Euler inverse dynamics
    against MuJoCo's equations of motion (its M, bias forces and constraint Jacobian, solved for the two
    slider forces and the constraint forces), with gravity and the passive ankle torque. Must show: 2 %."""
    mm = mj_ankle.build_ankle(prototype, 1, include_motor=False)
    m, d, info = mm.model, mm.data, mm.info
    prof = PiecewiseProfile.through([0.0, math.radians(30), 0.0], [1.25, 4.25, 7.25])
    sliders = [info["dof"]["slider1"], info["dof"]["slider2"]]
    body = info["platform_body"]
    h = 1e-4
    ours, theirs = [], []
    for t in np.arange(0.9, 7.6, 0.1):
        qs = []
        for dt in (-h, 0.0, h):
            mj_ankle.set_ankle_pose(mm, np.array([prof.evaluate(np.array([t + dt]))[0][0], 0.0, 0.0]))
            qs.append(d.qpos.copy())
        qvel, qacc = (qs[2] - qs[0]) / (2 * h), (qs[2] - 2 * qs[1] + qs[0]) / h**2
        p, v, a = (x[0] for x in prof.evaluate(np.array([t])))
        mj_ankle.set_ankle_pose(mm, np.array([p, 0.0, 0.0]))
        d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
        rhs = _full_inertia(m, d) @ qacc + d.qfrc_bias - d.qfrc_passive
        applied = np.zeros(m.nv)
        mujoco.mj_applyFT(m, d, np.zeros(3), np.array([passive_ankle_torque(p), 0.0, 0.0]), d.xipos[body], body,
                          applied)  # fmt: skip
        select = np.zeros((m.nv, 2))
        select[sliders[0], 0] = select[sliders[1], 1] = 1.0
        system = np.hstack([select, d.efc_J.reshape(d.nefc, m.nv).T])
        sol = np.linalg.lstsq(system, rhs - applied, rcond=None)[0]
        assert np.max(np.abs(system @ sol - (rhs - applied))) < 1e-8  # the slider forces explain the motion
        theirs.append(sol[:2])
        ours.append(solve_inverse_dynamics(prototype, 1, [p, 0, 0], [v, 0, 0], [a, 0, 0], PROTOTYPE_MASSES,
                                           AnkleLoads()).actuator_forces)  # fmt: skip
    ours, theirs = np.array(ours), np.array(theirs)
    peak = np.max(np.abs(ours))
    assert peak > 20.0
    assert np.max(np.abs(ours - theirs)) < 0.02 * peak
    assert np.max(np.abs(ours - theirs)) < 1e-5 * peak  # in fact they agree to rounding


def _programme(mode, seconds):
    movement = Movement("flexion-extension", math.radians(30), math.radians(20)) if mode == 1 else \
        Movement("inversion-eversion", math.radians(15), math.radians(15))  # fmt: skip
    reps = int((seconds - 1.0) // 12.0)
    return TherapyProgramme(mode=mode, movements=(movement,), repetitions=reps, rate=5.0, duration=seconds)


@pytest.mark.parametrize("mode", [1, 2])
def test_a_60_s_session_on_mujoco_keeps_the_loops_closed_and_meets_the_bounds(prototype, mode):
    """Must show: the loop-closure error stays below 1e-6 m over a 60-s session (the worst value is
    reported), and the therapy tracks within the thesis's hardware bounds on the multibody plant."""
    ref = _programme(mode, 61.0).reference()
    r = run_closed_loop(prototype, mode, ref, plant=MUJOCO)
    m = r.metrics
    assert not m["stopped"] and r.record.end_tick == 61000
    assert m["plant"] == "mujoco" and m["max_constraint_violation_m"] == np.max(r.constraint_violation)
    assert 0 < m["max_constraint_violation_m"] < 1e-6
    assert m["max_actuator_error_mm"] < 1.0 and m["max_platform_error_deg"] < 0.5


def test_the_model_and_mujoco_plants_agree_on_the_flexion_session(prototype):
    """Our plant neglects the rods' and platform's inertia; MuJoCo has them: the loads and tracking agree.

    On the thesis's ideal drive (6.8): with the drive train's friction on, MuJoCo's constraint force on a
    slider includes its friction loss, which the analytic plant's load does not."""
    ref = _programme(1, 13.0).reference()
    ideal = ClosedLoopOptions(actuator=ScrewActuator().ideal(), bridge=IDEAL_BRIDGE)
    a = run_closed_loop(prototype, 1, ref, ideal)
    b = run_closed_loop(prototype, 1, ref, ideal, plant=MUJOCO)
    n = a.record.end_tick  # over the programme: each plant comes to rest after it in its own time
    assert np.max(np.abs(a.platform_angles[:n] - b.platform_angles[:n])) < math.radians(0.01)
    assert np.max(np.abs(a.loads[:n] - b.loads[:n])) < 0.05 * np.max(np.abs(a.loads[:n]))
    assert "max_constraint_violation_m" not in a.metrics


def test_co_simulation_profile_on_mujoco(prototype):
    """Must show: the thesis's co-simulation profile is beyond the motor (it stops); the fastest playback the
    motor can follow meets the hardware bounds on the multibody plant."""
    scale, mode, ref, report = fastest_feasible_profile(prototype, "co-simulation")
    assert report.ok and 2.0 < scale < 20.0
    too_fast = named_profile("co-simulation", 1e-3, scale * 0.97)[1]
    assert not size_actuators(prototype, mode, too_fast).ok  # the scale is the smallest that works (to 3 %)
    thesis = run_session(prototype, mode, named_profile("co-simulation")[1], allow_beyond_range=True,
                         ignore_motor_limits=True, plant=MUJOCO)  # fmt: skip
    assert thesis.result.metrics["stopped"]
    s = run_session(prototype, mode, ref, allow_beyond_range=True, plant=MUJOCO)
    m = s.result.metrics
    assert not m["stopped"] and m["max_actuator_error_mm"] < 1.0 and m["max_platform_error_deg"] < 0.5
    assert m["max_constraint_violation_m"] < 1e-6


def test_a_seized_actuator_on_mujoco_stops_the_run(prototype):
    ref = _programme(1, 13.0).reference()
    r = run_closed_loop(prototype, 1, ref, ClosedLoopOptions(faults=(Fault(FaultKind.ACTUATOR_STALL, 2.0),)), MUJOCO)
    assert r.stop_reason is StopReason.ACTUATOR_STALLED and r.record.stop_category == 1
    assert r.stop_time >= 2.0 and np.all(np.isfinite(r.state))
    k = int(2.1 / 1e-3)
    assert abs(r.state[k, 2]) < 1e-4  # the seized carriage does not move


@pytest.mark.parametrize("broken", [False, True])
def test_frames_of_the_multibody_scene(prototype, tmp_path, monkeypatch, broken):
    """MuJoCo's offscreen renderer, or, without an OpenGL context, a matplotlib drawing of the same bodies."""
    from rehabkit.viz import multibody as render

    if broken:

        def no_context(*args, **kwargs):
            raise RuntimeError("no OpenGL context")

        monkeypatch.setattr(render, "_mujoco_images", no_context)
    ref = _programme(1, 13.0).reference()
    short = AngleReference(ref.time[:3000], ref.angles[:3000], ref.rates[:3000], ref.accels[:3000])
    r = run_closed_loop(prototype, 1, short, plant=MUJOCO)
    path, renderer = render.ankle_frames(r, prototype, 1, tmp_path / "frames.png", count=3)
    assert path.read_bytes()[:4] == b"\x89PNG"
    assert ("matplotlib" in renderer) == broken


def test_a_simulated_patients_torque_is_estimated_on_mujoco_as_on_the_model():
    """The patient's torque applied to MuJoCo's hinges, and estimated by the robot without a force sensor: a
    session with effort and spasticity, RMS within 10 % of the peak and lag within 50 ms (mode 1)."""
    import dataclasses
    import math

    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, run_closed_loop
    from rehabkit.mechanisms.ankle.interaction import estimate_accuracy
    from rehabkit.mechanisms.ankle.signals import Aux
    from rehabkit.multibody.ankle import MujocoPlant
    from rehabkit.patient import Effort, load_patient
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme

    patient = load_patient("spastic").with_effort(Effort("flexion-extension", "follow", 4.0))
    patient = dataclasses.replace(patient, interaction_torque=None, soft_interaction_torque=None)
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(20), math.radians(12)),),
                            repetitions=2, rate=3.0)  # fmt: skip
    r = run_closed_loop(load_ankle("prototype"), 1, prog.reference(), ClosedLoopOptions(patient=patient),
                        plant=MujocoPlant())  # fmt: skip
    n = len(prog.reference().time)
    m = estimate_accuracy(r.aux[1000:n, Aux.PATIENT_X], r.aux[1000:n, Aux.PATIENT_X_ESTIMATED], 1e-3)
    assert r.stop_reason.label == "none"
    assert m["peak_Nm"] > 8.0 and m["relative_rms"] <= 0.10 and m["lag_s"] <= 0.05, m


def test_assessment_on_mujoco_finds_the_patients_range_of_motion():
    from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    from rehabkit.multibody.ankle import MujocoPlant
    from rehabkit.patient import load_patient
    from rehabkit.reports.assessment import truth_of

    patient = load_patient("stiff")
    a = assess_patient(load_ankle("prototype"), 1, patient, AssessmentOptions(axes=(0,), spasticity=False),
                       plant=MujocoPlant())  # fmt: skip
    truth = truth_of(a, patient)["directions"]
    assert a.plant == "mujoco"
    for d in a.directions:
        assert abs(np.degrees(d.rom) - truth[d.name]["rom_deg"]) <= 1.0
        assert d.stiffness == pytest.approx(truth[d.name]["stiffness_Nm_per_rad"], rel=0.10)


def test_on_mujoco_the_resistive_spring_is_the_one_set_and_the_assistance_falls():
    """The active modes on the multibody plant, the patient's torque applied to its hinges: the stiffness the
    patient feels within 10 % of the one set, and an assistance that falls when the patient moves on their own."""
    import math

    from rehabkit.control.admittance import InteractionSettings
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, run_closed_loop
    from rehabkit.multibody.ankle import MujocoPlant
    from rehabkit.patient import Effort, load_patient
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme

    g = load_ankle("prototype")
    hold = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(1), math.radians(1)),),
                            repetitions=1, rate=2.0, duration=40.0)  # fmt: skip
    pushing = load_patient("normal").with_effort(Effort("flexion-extension", "sine", 8.0, frequency=0.2))
    options = ClosedLoopOptions(patient=pushing, interaction=InteractionSettings("resistive", stiffness=40.0))
    r = run_closed_loop(g, 1, hold.reference(), options, plant=MujocoPlant())
    assert r.stop_reason.label == "none"
    assert abs(r.metrics["psi_x_felt_stiffness_Nm_per_rad"] / 40.0 - 1.0) <= 0.10
    prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(15), math.radians(10)),),
                            repetitions=4, rate=6.0)  # fmt: skip
    torque = []
    for fraction in (0.0, 1.0):
        patient = load_patient("stiff").with_effort(Effort("flexion-extension", "compensate", fraction=fraction))
        options = ClosedLoopOptions(patient=patient, interaction=InteractionSettings("assistive"),
                                    repetition=prog.cycle())  # fmt: skip
        r = run_closed_loop(g, 1, prog.reference(), options, plant=MujocoPlant())
        assert r.stop_reason.label == "none"
        torque.append(r.metrics["psi_x_robot_torque_mean_Nm"])
    assert torque[1] < 0.2 * torque[0]
