"""``rehabkit ankle``: kinematics and singularities of the 2-PUS+RR ankle robot.

Options are in human units (mm, degrees, deg/s, deg/s^2); the library works in
SI. ``--json`` prints one JSON object whose keys carry their unit.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from rehabkit.cli.common import CheckpointOpt, SchedulerOpt, WorkersOpt, console, emit, prepare_out, table
from rehabkit.mechanisms.ankle import geometry, kinematics

# Each command imports the rest of what it needs (the polynomial FK, screw theory, the compiled
# closed loop, MuJoCo) in its body, so that a command starts without the others' dependencies.

app = typer.Typer(help="The 2-PUS+RR parallel ankle rehabilitation robot.", no_args_is_help=True,
                  add_completion=False)  # fmt: skip

GeometryOpt = Annotated[str, typer.Option("--geometry", "-g", help="table-4.1, prototype, or a geometry TOML file.")]
ModeOpt = Annotated[int, typer.Option("--mode", "-m", help="Operating mode: 1 (psi_x, psi_y) or 2 (psi_y, psi_z).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object with unit-suffixed keys.")]
BeyondOpt = Annotated[
    bool, typer.Option("--allow-beyond-range", help="Accept angles outside the configured range of motion.")
]
SimulatedPatientOpt = Annotated[
    str | None,
    typer.Option("--simulated-patient", help="A simulated patient on the platform (normal, stiff, spastic or a "
                 "patient TOML file): its torque loads the plant instead of the thesis's passive moment, and the "
                 "report compares the robot's sensorless estimate of it with the truth."),
]  # fmt: skip


def _angle_opt(name: str, what: str):
    return Annotated[float, typer.Option(f"--{name}", help=f"{what}.")]


PsiX = _angle_opt("psi-x", "Flexion(+)/extension(-) angle psi_x, deg (mode 1)")
PsiY = _angle_opt("psi-y", "Adduction(+)/abduction(-) angle psi_y, deg")
PsiZ = _angle_opt("psi-z", "Eversion(+)/inversion(-) angle psi_z, deg (mode 2)")
RateX = _angle_opt("rate-x", "Rate of psi_x, deg/s")
RateY = _angle_opt("rate-y", "Rate of psi_y, deg/s")
RateZ = _angle_opt("rate-z", "Rate of psi_z, deg/s")
AccX = _angle_opt("accel-x", "Second derivative of psi_x, deg/s^2")
AccY = _angle_opt("accel-y", "Second derivative of psi_y, deg/s^2")
AccZ = _angle_opt("accel-z", "Second derivative of psi_z, deg/s^2")


def _setup(geometry_name: str, mode: int):
    g = geometry.load_ankle(geometry_name)
    return g, geometry.check_mode(g, mode)


def _rad(*deg: float) -> np.ndarray:
    return np.radians(np.array(deg, dtype=float))


@app.command()
def ik(
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    psi_x: PsiX = 0.0,
    psi_y: PsiY = 0.0,
    psi_z: PsiZ = 0.0,
    allow_beyond_range: BeyondOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Inverse displacement: slider positions for platform angles, eqs. (4.48)-(4.52)."""
    g, m = _setup(geometry_name, mode)
    q = kinematics.solve_inverse_kinematics(g, m, _rad(psi_x, psi_y, psi_z), allow_beyond_range)
    payload = {"q1_mm": q[0] * 1e3, "q2_mm": q[1] * 1e3}
    emit(
        payload,
        as_json,
        lambda p: table(f"IK, {g.name}, mode {int(m)}", ["q1 (mm)", "q2 (mm)"], [[p["q1_mm"], p["q2_mm"]]]),
    )


@app.command()
def fk(
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    q1: Annotated[float, typer.Option("--q1", help="Slider 1 position, mm.")] = 0.0,
    q2: Annotated[float, typer.Option("--q2", help="Slider 2 position, mm.")] = 0.0,
    variant: Annotated[
        str, typer.Option(help="Elimination: x-first (default, robust at q=0) or thesis (as printed).")
    ] = "x-first",
    lock_psi_y: Annotated[
        bool,
        typer.Option("--lock-psi-y", help="Mode 2 as built: psi_y locked (thesis §5.4); the working pose keeps it 0."),
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Forward displacement: all 8 solutions of the degree-8 polynomial and the real assembly modes.

    The working mode is the one in the branch the built robot is in (legs behind their platform points, the
    central joint within 90 deg, the aspect of home); where two poses of that branch share q (mode 2 without the
    lock: one on either side of the singular curve) the positions do not decide it, and both are reported.
    """
    from rehabkit.mechanisms.ankle import fk_polynomial

    for option, value in (("--q1", q1), ("--q2", q2)):
        geometry.SLIDER_BOUND.scaled(1e3, "mm").check(value, option)
    g, m = _setup(geometry_name, mode)
    res = fk_polynomial.solve_forward_displacement(g, m, np.array([q1, q2]) * 1e-3, variant=variant)
    names = ("X1_mm", "X2_mm", "Y1_mm", "Z1_mm", "Z2_mm")
    solutions = [{n: [v.real * 1e3, v.imag * 1e3] for n, v in zip(names, sol)} for sol in res.solutions]
    decision = res.working_decision(lock_psi_y=lock_psi_y)
    modes = [
        {
            "B1_mm": (a.points[0] * 1e3).tolist(),
            "B2_mm": (a.points[1] * 1e3).tolist(),
            "psi_deg": np.degrees(a.angles).tolist(),
            "working": a is decision.working,
            "working_candidate": a is decision.working or decision.undecided_between(a),
            "branch": {"leg_signs": list(a.branch.leg_signs), "det_A_sign": a.branch.det_a_sign,
                       "det_A_mm3": a.branch.det_a * 1e9},
        }
        for a in res.assembly_modes
    ]  # fmt: skip
    payload = {
        "solutions": solutions,
        "assembly_modes": modes,
        "working_ambiguous": decision.ambiguous,
        "working_reason": decision.reason,
        "lock_psi_y": lock_psi_y,
    }

    def render(p):
        table(
            f"FK solutions, {g.name}, mode {int(m)}, q = ({q1:g}, {q2:g}) mm",
            ["#", "X1 (mm)", "X2 (mm)", "Y1 (mm)", "Z1 (mm)", "Z2 (mm)"],
            [[i + 1] + [_cplx(s[n]) for n in names] for i, s in enumerate(p["solutions"])],
        )

        def flag(a):
            return "yes" if a["working"] else ("either" if a["working_candidate"] else "")

        table(
            "Real assembly modes",
            ["#", "B1 (mm)", "B2 (mm)", "psi_x, psi_y, psi_z (deg)", "legs, sign det A", "working"],
            [
                [i + 1, _vec(a["B1_mm"]), _vec(a["B2_mm"]), _vec(a["psi_deg"]),
                 _branch(a["branch"]), flag(a)]
                for i, a in enumerate(p["assembly_modes"])
            ],
        )  # fmt: skip
        if p["working_ambiguous"]:
            either = [a for a in p["assembly_modes"] if a["working_candidate"]]
            sides = {a["branch"]["det_A_sign"] for a in either}
            where = " on opposite sides of the type-2 singular curve (det A = 0)" if sides >= {-1, 1} else ""
            console.print(
                f"working: undecidable from q alone: {len(either)} poses of the working branch share these slider "
                f"positions{where}. Give the previous pose, or lock psi_y (--lock-psi-y) as the built robot does."
            )
        elif p["working_reason"] == "none":
            locked = " with psi_y locked" if p["lock_psi_y"] else ""
            console.print(f"working: no real solution is in the working branch{locked}.")

    emit(payload, as_json, render)


def _branch(b) -> str:
    legs = "".join("+" if s > 0 else "-" for s in b["leg_signs"])
    return f"{legs}, {'+' if b['det_A_sign'] > 0 else '-' if b['det_A_sign'] < 0 else '0'}"


def _cplx(pair) -> str:
    re, im = pair
    return f"{re:.4f}" if abs(im) < 1e-7 else f"{re:.4f}{im:+.4f}i"


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"


@app.command("velocity")
def velocity_cmd(
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    psi_x: PsiX = 0.0,
    psi_y: PsiY = 0.0,
    psi_z: PsiZ = 0.0,
    rate_x: RateX = 0.0,
    rate_y: RateY = 0.0,
    rate_z: RateZ = 0.0,
    allow_beyond_range: BeyondOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Inverse velocity by screw theory, Q' = B^-1 A V_O (4.53), checked against (4.54)-(4.55)."""
    from rehabkit.mechanisms.ankle import velocity

    g, m = _setup(geometry_name, mode)
    a, ad = _rad(psi_x, psi_y, psi_z), _rad(rate_x, rate_y, rate_z)
    qd = velocity.inverse_velocity(g, m, a, ad, allow_beyond_range)
    qd_der = kinematics.inverse_velocity_by_derivative(g, m, a, ad, allow_beyond_range)
    payload = {
        "q1_dot_mm_s": qd[0] * 1e3,
        "q2_dot_mm_s": qd[1] * 1e3,
        "derivative_route_q_dot_mm_s": (qd_der * 1e3).tolist(),
    }
    emit(
        payload,
        as_json,
        lambda p: table(
            f"Inverse velocity, {g.name}, mode {int(m)}",
            ["route", "q1' (mm/s)", "q2' (mm/s)"],
            [
                ["screws (4.53)", p["q1_dot_mm_s"], p["q2_dot_mm_s"]],
                ["derivative (4.54)", *p["derivative_route_q_dot_mm_s"]],
            ],
        ),
    )


@app.command()
def acceleration(
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    psi_x: PsiX = 0.0,
    psi_y: PsiY = 0.0,
    psi_z: PsiZ = 0.0,
    rate_x: RateX = 0.0,
    rate_y: RateY = 0.0,
    rate_z: RateZ = 0.0,
    accel_x: AccX = 0.0,
    accel_y: AccY = 0.0,
    accel_z: AccZ = 0.0,
    allow_beyond_range: BeyondOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Inverse acceleration by screw theory, Q'' = B^-1 (A A_O - C_a) (4.59), checked against (4.60)."""
    from rehabkit.mechanisms.ankle import velocity

    g, m = _setup(geometry_name, mode)
    a, ad, add = _rad(psi_x, psi_y, psi_z), _rad(rate_x, rate_y, rate_z), _rad(accel_x, accel_y, accel_z)
    qdd = velocity.inverse_acceleration(g, m, a, ad, add, allow_beyond_range)
    qdd_der = kinematics.inverse_acceleration_by_derivative(g, m, a, ad, add, allow_beyond_range)
    payload = {
        "q1_ddot_mm_s2": qdd[0] * 1e3,
        "q2_ddot_mm_s2": qdd[1] * 1e3,
        "derivative_route_q_ddot_mm_s2": (qdd_der * 1e3).tolist(),
    }
    emit(
        payload,
        as_json,
        lambda p: table(
            f"Inverse acceleration, {g.name}, mode {int(m)}",
            ["route", "q1'' (mm/s^2)", "q2'' (mm/s^2)"],
            [
                ["screws (4.59)", p["q1_ddot_mm_s2"], p["q2_ddot_mm_s2"]],
                ["derivative (4.60)", *p["derivative_route_q_ddot_mm_s2"]],
            ],
        ),
    )


@app.command("singularity")
def singularity_cmd(
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    grid: Annotated[int, typer.Option(help="Grid points per angle axis.", min=2, max=2000)] = 153,
    plot: Annotated[Path | None, typer.Option(help="Write the map to this PNG file.")] = None,
    as_json: JsonOpt = False,
) -> None:
    """det A and det B over the range of motion, singular points by type (thesis §4.5)."""
    from rehabkit.mechanisms.ankle import singularity

    g, m = _setup(geometry_name, mode)
    smap = singularity.singularity_map(g, m, grid)
    payload = smap.summary()
    if plot is not None:
        if plot.suffix.lower() != ".png":
            raise ValueError(f"--plot must name a .png file, got '{plot}'")
        from rehabkit.viz.singularity import plot_singularity_maps

        payload["plot"] = str(plot_singularity_maps([smap], plot))

    def render(p):
        rows = [[k, _fmt(v)] for k, v in p.items() if k != "det_A_zero_crossings_deg"]
        table(f"Singularity map, {g.name}, mode {int(m)}", ["quantity", "value"], rows)
        if p.get("det_A_sign_changes"):
            console.print(f"det A changes sign at {p['det_A_sign_changes']} grid edges (a type-2 curve).")

    emit(payload, as_json, render)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _dash(v) -> str:
    """A value for a table, ``-`` where there is none."""
    return "-" if v is None else _fmt(v)


__all__ = ["app", "math"]


@app.command()
def statics(
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    psi_x: PsiX = 0.0,
    psi_y: PsiY = 0.0,
    psi_z: PsiZ = 0.0,
    massless: Annotated[
        bool, typer.Option("--massless", help="Massless links (the thesis's static study, §4.6).")
    ] = False,
    no_passive_torque: Annotated[
        bool, typer.Option("--no-passive-torque", help="Leave out the passive ankle torque M_P.")
    ] = False,
    leg_load: Annotated[float, typer.Option(help="Leg weight on the platform along -Y, N.")] = 157.0,
    lock_psi_y: Annotated[
        bool,
        typer.Option("--lock-psi-y", help="Mode 2 as built: psi_y locked (thesis §5.4); holds the singular home."),
    ] = False,
    allow_beyond_range: BeyondOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Joint reactions by stacked Newton-Euler statics with gravity, leg load and passive torque (§4.6)."""
    from rehabkit.actuators.lead_screw import ACME_8MM
    from rehabkit.mechanisms.ankle import statics as st

    st.LOAD_BOUNDS["leg_load"].check(leg_load, "--leg-load")
    g, m = _setup(geometry_name, mode)
    masses = st.MASSLESS if massless else st.PROTOTYPE_MASSES
    loads = st.AnkleLoads(leg_load=np.array([0.0, -leg_load, 0.0]), passive_torque=not no_passive_torque)
    angles = _rad(psi_x, psi_y, psi_z)
    f = st.solve_joint_forces(g, m, angles, masses, loads, allow_beyond_range=allow_beyond_range,
                              lock_psi_y=lock_psi_y)  # fmt: skip
    payload = {
        "rod1_force_N": f.rod_forces[0],
        "rod2_force_N": f.rod_forces[1],
        "actuator1_force_N": f.actuator_forces[0],
        "actuator2_force_N": f.actuator_forces[1],
        "screw1_torque_Nm": float(ACME_8MM.torque_to_move(f.actuator_forces[0])),
        "screw2_torque_Nm": float(ACME_8MM.torque_to_move(f.actuator_forces[1])),
        "post_force_N": f.force("0F5").tolist(),
        "post_couple_Nm": f.couple,
        "lock_couple_Nm": None if f.lock_couple is None else float(f.lock_couple),
        "passive_torque_Nm": float(st.passive_ankle_torque(angles[0])) if not no_passive_torque else 0.0,
        "joint_forces_N": {name: f.force(name).tolist() for name in f.NAMES},
        "masses": masses.name,
        "residual": f.residual,
    }
    emit(
        payload,
        as_json,
        lambda p: table(
            f"Statics, {g.name}, mode {int(m)} ({masses.name} links); rods: + = compression",
            ["quantity", "leg 1", "leg 2"],
            [
                ["rod force (N)", p["rod1_force_N"], p["rod2_force_N"]],
                ["actuator force (N)", p["actuator1_force_N"], p["actuator2_force_N"]],
                ["screw torque (N m)", p["screw1_torque_Nm"], p["screw2_torque_Nm"]],
            ],
        ),
    )


@dataclass(frozen=True)
class _ProgrammeOptions:
    """The options of ``sizing`` and ``therapy`` that say what to run: a programme file or name, a thesis profile,
    or a programme from the options themselves (degrees, rep/min, s)."""

    programme_file: str | None
    profile: str | None
    mode: int
    movement: str
    positive_deg: float
    negative_deg: float
    repetitions: int
    rate: float
    pause: float
    duration: float | None


def _reference_from_options(o: _ProgrammeOptions, dt: float = 1e-3):
    """``(mode, reference, programme or None)`` of the options."""
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme, load_programme, named_profile

    programme_file, profile = o.programme_file, o.profile
    chosen = [x for x in (programme_file, profile) if x is not None]
    if len(chosen) > 1:
        raise ValueError("give either --programme or --profile, not both")
    if profile is not None:
        m, ref = named_profile(profile, dt)
        return m, ref, None
    if programme_file is not None:
        prog = load_programme(programme_file)
    else:
        prog = TherapyProgramme(
            mode=o.mode,
            movements=(Movement(o.movement, np.radians(o.positive_deg), np.radians(o.negative_deg)),),
            repetitions=o.repetitions,
            rate=o.rate,
            pause=o.pause,
            duration=o.duration,
            name="command-line",
        )
    return prog.mode, prog.reference(dt), prog


ProgrammeOpt = Annotated[
    str | None,
    typer.Option(
        "--programme",
        help="A programme TOML file, or an example: flexion-extension, inversion-eversion, flexion-and-abduction.",
    ),
]
ProfileOpt = Annotated[str | None, typer.Option("--profile", help="A thesis profile: co-simulation or flexion-test.")]
MovementOpt = Annotated[str, typer.Option(help="flexion-extension, abduction-adduction or inversion-eversion.")]


@app.command()
def sizing(
    geometry_name: GeometryOpt = "prototype",
    programme_file: ProgrammeOpt = None,
    profile: ProfileOpt = None,
    mode: ModeOpt = 1,
    movement: MovementOpt = "flexion-extension",
    positive_deg: Annotated[float, typer.Option(help="Amplitude in the + direction, deg.")] = 30.0,
    negative_deg: Annotated[float, typer.Option(help="Amplitude in the - direction, deg.")] = 20.0,
    repetitions: Annotated[int, typer.Option(help="Number of repetitions.")] = 3,
    rate: Annotated[float, typer.Option(help="Repetitions per minute.")] = 5.0,
    pause: Annotated[float, typer.Option(help="Rest after each repetition, s.")] = 0.0,
    duration: Annotated[float | None, typer.Option(help="Session length, s (default: as needed).")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Speed, force, torque and voltage a trajectory needs, against the Pololu 37D 19:1 (thesis §5.3)."""
    from rehabkit.mechanisms.ankle.sizing import size_actuators

    g = geometry.load_ankle(geometry_name)
    chosen = _ProgrammeOptions(programme_file=programme_file, profile=profile, mode=mode, movement=movement,
                               positive_deg=positive_deg, negative_deg=negative_deg, repetitions=repetitions,
                               rate=rate, pause=pause, duration=duration)  # fmt: skip
    m, ref, _ = _reference_from_options(chosen)
    report = size_actuators(g, geometry.check_mode(g, m), ref)
    payload = report.as_dict()

    def render(p):
        keys = ("peak_speed_mm_s", "peak_motor_speed_rpm", "peak_force_N", "peak_screw_torque_Nm", "peak_voltage_V")
        table(f"Actuator sizing against the {p['motor']}", ["quantity", "actuator 1", "actuator 2"],
              [[k, p["actuators"][0][k], p["actuators"][1][k]] for k in keys])  # fmt: skip
        verdict = "within the motor's limits" if p["ok"] else "BEYOND the motor: " + "; ".join(p["violations"])
        console.print(f"Verdict: {verdict}")

    emit(payload, as_json, render)


@app.command()
def therapy(
    geometry_name: GeometryOpt = "prototype",
    programme_file: ProgrammeOpt = None,
    profile: ProfileOpt = None,
    mode: ModeOpt = 1,
    movement: MovementOpt = "flexion-extension",
    positive_deg: Annotated[float, typer.Option(help="Amplitude in the + direction, deg.")] = 30.0,
    negative_deg: Annotated[float, typer.Option(help="Amplitude in the - direction, deg.")] = 20.0,
    repetitions: Annotated[int, typer.Option(help="Number of repetitions.")] = 3,
    rate: Annotated[float, typer.Option(help="Repetitions per minute (the thesis asks for 20-30).")] = 5.0,
    pause: Annotated[float, typer.Option(help="Rest after each repetition, s.")] = 0.0,
    duration: Annotated[float | None, typer.Option(help="Session length, s (default: as needed).")] = None,
    transmission: Annotated[
        str, typer.Option(help="Screw constant p: physical (L/2 pi) or thesis (p = 0.008, Table 6.1).")
    ] = "physical",
    inject_fault: Annotated[
        list[str] | None,
        typer.Option("--inject-fault", help="KIND@SECONDS: encoder-dropout, actuator-stall or sensor-spike."),
    ] = None,
    ignore_motor_limits: Annotated[
        bool, typer.Option("--ignore-motor-limits", help="Run even if the motor cannot follow the programme.")
    ] = False,
    allow_beyond_range: BeyondOpt = False,
    plant: Annotated[
        str, typer.Option(help="Plant: model (rehabkit's equations) or mujoco (the multibody model, MuJoCo).")
    ] = "model",
    period_ms: Annotated[float, typer.Option(help="Control period, ms.", min=0.1, max=50.0)] = 1.0,
    gains_name: Annotated[
        str, typer.Option("--gains", help="Controller gains: default (designed for the encoders) or thesis (Table 6.1)")
    ] = "default",
    out: Annotated[str | None, typer.Option(help="Folder for the CSV, the plots and the report.")] = None,
    device: Annotated[
        str | None,
        typer.Option(
            help="Run on a device, live: tcp://HOST:PORT or serial://PATH?baud=N (the robot's DAQ, or a "
            "simulated one of 'rehabkit device simulate'), or sim (a simulated device started for the session). "
            "Ctrl-C stops the session (category 1); twice, an emergency stop."
        ),
    ] = None,
    realtime: Annotated[
        bool, typer.Option("--realtime", help="With --device: ask for SCHED_FIFO (as root or with CAP_SYS_NICE).")
    ] = False,
    timing: Annotated[
        str,
        typer.Option(
            help="With --device: the host's timing limits, strict (the robot: a tick 10 ms late stops the session) "
            "or relaxed (a simulated device on a shared machine: 250 ms; refused by a device that is not simulated)."
        ),
    ] = "strict",
    patient: Annotated[
        str | None,
        typer.Option(
            help="The patient's identifier: the session runs within the patient's limits (a programme beyond "
            "them is refused) and is stored in the records database with its full record."
        ),
    ] = None,
    template: Annotated[
        str | None,
        typer.Option("--template", help="A programme of the clinic's library (rehabkit programme list) instead of "
                     "--programme or the options."),
    ] = None,  # fmt: skip
    database: Annotated[
        str | None,
        typer.Option("--database", help="With --patient or --template: the records database (default "
                     "$REHABKIT_DATABASE_URL, else SQLite in the user's data folder)."),
    ] = None,  # fmt: skip
    simulated_patient: SimulatedPatientOpt = None,
    therapy_mode: Annotated[
        str | None,
        typer.Option("--therapy-mode", help="How the robot moves the patient: passive (the programme), assistive "
                     "(assist as needed), resistive (a spring the patient pushes against) or active (the patient "
                     "moves, the robot resists past the programme's range). Default: the programme's (passive)."),
    ] = None,  # fmt: skip
    stiffness: Annotated[
        float | None,
        typer.Option("--stiffness", help="The resistive mode's spring, N m/rad, set for the patient (default 40)."),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Run a therapy programme in closed loop (backstepping + ESO, encoders, supervisor) and report it.

    Offline on a plant (the model or MuJoCo), or live on a device with --device."""
    from rehabkit.actuators.dc_motor import ScrewActuator
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions, ControllerGains
    from rehabkit.mechanisms.ankle.session import run_session
    from rehabkit.multibody.plants import ankle_plant
    from rehabkit.reports.ankle_session import save_session
    from rehabkit.sim.safety import parse_fault

    if plant not in ("model", "mujoco"):
        raise ValueError(f"--plant must be 'model' or 'mujoco', got {plant!r}")
    if device is not None:
        from rehabkit.devices.host import HostOptions

        host = HostOptions.named(timing, realtime=realtime)
    g = geometry.load_ankle(geometry_name)
    faults = tuple(parse_fault(f) for f in (inject_fault or []))
    staged = prepare_out(out)
    act = ScrewActuator(transmission=transmission)
    gains = ControllerGains.named(gains_name, period=period_ms * 1e-3)
    chosen = _ProgrammeOptions(programme_file=programme_file, profile=profile, mode=mode, movement=movement,
                               positive_deg=positive_deg, negative_deg=negative_deg, repetitions=repetitions,
                               rate=rate, pause=pause, duration=duration)  # fmt: skip
    if template is not None:
        if programme_file is not None or profile is not None:
            raise ValueError("give either --template, --programme or --profile, not two of them")
        from rehabkit.records.database import open_database
        from rehabkit.records.programmes import get_template

        with open_database(database) as db:
            prog = get_template(db, template).programme
        m, ref = prog.mode, prog.reference(gains.period)
    else:
        m, ref, prog = _reference_from_options(chosen, gains.period)
    if device is not None and plant != "model":
        raise ValueError(f"--plant {plant} and --device: a live session's plant is the device")
    if device is not None and faults:
        raise ValueError("--inject-fault and --device: a device is given its faults by itself (rehabkit device "
                         "simulate --fault)")  # fmt: skip
    sim_patient = None
    if simulated_patient is not None:
        if device is not None:
            raise ValueError("--simulated-patient and --device: on a device the patient is the real one")
        from rehabkit.patient import load_patient

        sim_patient = load_patient(simulated_patient)
    interaction = None
    if therapy_mode is not None or stiffness is not None:
        from rehabkit.control.admittance import InteractionSettings

        if prog is not None:  # the options override the programme's own mode
            prog = dataclasses.replace(prog, therapy=therapy_mode if therapy_mode is not None else prog.therapy,
                                       stiffness=stiffness if stiffness is not None else prog.stiffness)
            interaction = prog.interaction()
        else:
            interaction = InteractionSettings(therapy_mode or "passive",
                                              **({} if stiffness is None else {"stiffness": stiffness}))
    options = ClosedLoopOptions(actuator=act, gains=gains, faults=() if device else faults, patient=sim_patient,
                                interaction=interaction)  # fmt: skip
    db = record_for = sizing = None
    if patient is not None:
        db, record_for, options, sizing = _patient_session(database, patient, g, geometry.check_mode(g, m), ref,
                                                           prog, options, ignore_motor_limits,
                                                           allow_beyond_range)  # fmt: skip
    started_at = datetime.datetime.now(datetime.UTC)
    if device is not None:
        session = _live_session(g, geometry.check_mode(g, m), ref, prog, options, device,
                                host=host,
                                ignore_motor_limits=ignore_motor_limits, allow_beyond_range=allow_beyond_range,
                                quiet=as_json)  # fmt: skip
    else:
        session = run_session(g, geometry.check_mode(g, m), ref, programme=prog, options=options,
                              ignore_motor_limits=ignore_motor_limits, allow_beyond_range=allow_beyond_range,
                              plant=ankle_plant(plant), validated=sizing)  # fmt: skip
    payload = session.summary()
    from rehabkit.cli.records import actor

    if record_for is not None:
        from rehabkit.records.sessions import store_session

        with db:
            stored = store_session(db, record_for.identifier, session, actor=actor(), started_at=started_at,
                                   device=device)  # fmt: skip
        payload["stored_session"] = {"patient": stored.patient, "number": stored.number}
    if out is not None:
        context = {"date": started_at.strftime("%Y-%m-%d %H:%M UTC"), "run by": actor()}
        if record_for is not None:
            context["patient"] = record_for.identifier
        payload["files"] = staged.publish(save_session(session, staged.path, context=context))

    def render(p):
        from rehabkit.mechanisms.ankle.session import outcome_line

        console.print(("[bold red]" if p["stopped"] else "[green]") + outcome_line(p), highlight=False)
        rows = [[k, _fmt(v)] for k, v in p.items() if k not in ("files", "motor_limit_violations")]
        table("Therapy session (closed loop)", ["metric", "value"], rows)
        if p["motor_limit_violations"]:
            console.print("[yellow]Beyond the motor (run anyway): " + "; ".join(p["motor_limit_violations"]))
        if "files" in p:
            console.print(f"Report: {p['files']['report']}")
        if "stored_session" in p:
            console.print(f"Stored as session {p['stored_session']['number']} of patient "
                          f"{p['stored_session']['patient']}", highlight=False)  # fmt: skip

    emit(payload, as_json, render)
    if payload["stopped"]:
        from rehabkit.cli.main import EXIT_STOPPED

        raise typer.Exit(EXIT_STOPPED)


@app.command("assess")
def assess(
    simulated_patient: Annotated[
        str | None, typer.Option("--simulated-patient", help="The simulated patient assessed: normal, stiff, spastic "
                                 "or a patient TOML file (default: the --patient's own simulated ankle, else normal).")
    ] = None,  # fmt: skip
    geometry_name: GeometryOpt = "prototype",
    mode: ModeOpt = 1,
    threshold: Annotated[float, typer.Option(help="The torque that ends a range-of-motion ramp, N m.", min=1.0,
                                             max=50.0)] = 8.0,  # fmt: skip
    speeds: Annotated[
        str, typer.Option(help="The spasticity ramps' stretch speeds, deg/s, comma-separated (at most 30).")
    ] = "3,6,9,12,15",
    spasticity: Annotated[bool, typer.Option("--spasticity/--no-spasticity", help="Run the spasticity ramps.")] = True,
    plant: Annotated[str, typer.Option(help="Plant: model or mujoco.")] = "model",
    out: Annotated[str | None, typer.Option(help="Folder for assessment.json, the plots and the report.")] = None,
    patient_id: Annotated[
        str | None,
        typer.Option("--patient", help="The patient's identifier: the assessment is stored in their records (and "
                     "their simulated ankle assessed, unless --simulated-patient says otherwise)."),
    ] = None,  # fmt: skip
    database: Annotated[
        str | None,
        typer.Option("--database", help="With --patient: the records database (default $REHABKIT_DATABASE_URL, "
                     "else SQLite in the user's data folder)."),
    ] = None,  # fmt: skip
    as_json: JsonOpt = False,
) -> None:
    """Assess a simulated patient: passive range of motion and stiffness per direction, and spasticity.

    Slow ramps end at the torque threshold, faster ones find the velocity-dependent resistance; every torque is
    estimated without a force sensor, as on the robot."""
    from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    from rehabkit.multibody.plants import ankle_plant
    from rehabkit.patient import load_patient

    if plant not in ("model", "mujoco"):
        raise ValueError(f"--plant must be 'model' or 'mujoco', got {plant!r}")
    try:
        values = tuple(float(v) for v in speeds.split(",") if v.strip())
    except ValueError:
        raise ValueError(f"--speeds must be numbers in deg/s separated by commas, got {speeds!r}") from None
    for v in values:
        if not (math.isfinite(v) and 0.5 <= v <= 30.0):
            raise ValueError(f"spasticity speed = {v:g} deg/s is beyond the drive's ramps (limit 0.5 to 30 deg/s)")
    if not values:
        raise ValueError("--speeds needs at least one speed")
    patient = None if simulated_patient is None else load_patient(simulated_patient)
    if patient_id is not None:  # the patient must exist before anything runs; their own ankle unless told otherwise
        from rehabkit.records.assessments import get_patient_model
        from rehabkit.records.database import open_database

        with open_database(database) as db:
            kept = get_patient_model(db, patient_id)
        patient = patient if patient is not None else kept
    patient = load_patient("normal") if patient is None else patient
    g = geometry.load_ankle(geometry_name)
    m = geometry.check_mode(g, mode)
    staged = prepare_out(out)
    opts = AssessmentOptions(threshold=threshold, speeds=tuple(math.radians(v) for v in values),
                             spasticity=spasticity)  # fmt: skip
    if as_json:
        result = assess_patient(g, m, patient, opts, plant=ankle_plant(plant))
    else:
        from rich.progress import Progress

        with Progress(console=console, transient=True) as bar:
            task = bar.add_task(f"assessing {patient.name}: ramps", total=1)

            def progress(done, total):
                bar.update(task, completed=done, total=total)

            result = assess_patient(g, m, patient, opts, plant=ankle_plant(plant), progress=progress)
    payload = result.to_dict()
    if patient_id is not None:
        from rehabkit.cli.records import actor
        from rehabkit.records.assessments import store_assessment

        with open_database(database) as db:
            stored = store_assessment(db, patient_id, result, actor=actor(), mode=int(m))
        payload["stored_assessment"] = {"patient": stored.patient, "number": stored.number}
    if out is not None:
        from rehabkit.reports.assessment import write_assessment

        payload["files"] = staged.publish(write_assessment(staged.path, result, patient))

    def render(p):
        rows = [[d["direction"], _dash(d["rom_deg"]), _dash(d["stiffness_Nm_per_rad"]),
                 "yes" if d["reached_threshold"] else "no (the robot's range first)"]
                for d in p["directions"]]  # fmt: skip
        table(f"Assessment of {p['patient']} ({p['plant']} plant): range of motion at {p['threshold_Nm']:g} N m",
              ["direction", "range (deg)", "stiffness (N m/rad)", "reached the threshold"], rows)  # fmt: skip
        if p["spasticity"]:
            rows = [[s["stretch"], "yes" if s["found"] else "no", _dash(s["speed_threshold_deg_s"]),
                     _dash(s["catch_angle_deg"]), _dash(s["gain_Nm_s_per_rad"])] for s in p["spasticity"]]  # fmt: skip
            table("Spasticity (stretching toward)", ["direction", "reflex", "speed threshold (deg/s)", "catch (deg)",
                                                    "gain (N m s/rad)"], rows)  # fmt: skip
        if "files" in p:
            console.print(f"Report: {p['files']['report']}")
        if "stored_assessment" in p:
            console.print(f"Stored as assessment {p['stored_assessment']['number']} of patient "
                          f"{p['stored_assessment']['patient']}", highlight=False)  # fmt: skip

    emit(payload, as_json, render)


def _patient_session(database, identifier, g, mode, ref, prog, options, ignore_motor_limits, allow_beyond_range):
    """``ankle therapy --patient``: the patient read, the programme checked against their limits (refused beyond
    them, before anything moves), the options given the patient's supervisor limits; the database kept open to
    store the session, and the validation's report (the session is not validated again)."""
    from dataclasses import replace

    from rehabkit.mechanisms.ankle.session import validate_session
    from rehabkit.records.database import open_database
    from rehabkit.records.patients import check_session_against_limits, get_patient, supervisor_limits_for

    db = open_database(database)
    try:
        info = get_patient(db, identifier)
        sizing = validate_session(g, mode, ref, programme=prog, actuator=options.actuator,
                                  ignore_motor_limits=ignore_motor_limits, allow_beyond_range=allow_beyond_range,
                                  faults=options.faults)  # fmt: skip
        check_session_against_limits(info, ref, sizing)
        options = replace(options, limits=supervisor_limits_for(info, g, base=options.limits))
    except BaseException:
        db.close()
        raise
    return db, info, options, sizing


def _live_session(g, mode, ref, prog, options, device, *, host, ignore_motor_limits, allow_beyond_range, quiet):
    """``ankle therapy --device``: the session on the device, Ctrl-C a stop (twice: an emergency stop)."""
    import signal
    import sys

    from rehabkit.devices.host import run_device_session

    held: list = []
    presses = [0]

    def on_interrupt(signum, frame):
        presses[0] += 1
        if not held or held[0].loop is None:
            raise KeyboardInterrupt
        if presses[0] == 1:
            sys.stderr.write("stopping (category 1); Ctrl-C again for an emergency stop\n")
            held[0].stop()
        else:
            sys.stderr.write("emergency stop\n")
            held[0].emergency_stop()

    def prepared(live):
        held.append(live)
        if not quiet:
            sys.stderr.write(f"connecting to the device at {device}\n")

    simulated = None
    if device == "sim":  # a simulated device of its own, for this session
        from rehabkit.devices.process import SimulatedDeviceProcess

        simulated = SimulatedDeviceProcess(mode=int(mode), args=("--realtime",) if host.realtime else ())
        device = simulated.address
    previous = signal.signal(signal.SIGINT, on_interrupt)
    try:
        session = run_device_session(g, mode, ref, device, programme=prog, options=options,
                                     ignore_motor_limits=ignore_motor_limits, allow_beyond_range=allow_beyond_range,
                                     host=host, prepared=prepared)  # fmt: skip
    finally:
        signal.signal(signal.SIGINT, previous)
        if simulated is not None:
            simulated.close()
    if not quiet:
        m = session.result.metrics
        outcome = f"stopped ({m['stop_reason']}: {m['stop_note']})" if m["stopped"] else "completed"
        sys.stderr.write(f"ran on the {m['device_kind']} device at {device}, {outcome}: {m['ticks']} ticks, period "
                         f"error p99 {m['period_error_p99_ms']} ms, {m['missed_deadlines']} ticks late by more than "
                         "1 ms\n")  # fmt: skip
        if host.realtime and not m["realtime"]:
            sys.stderr.write("note: SCHED_FIFO was refused (it needs root or CAP_SYS_NICE): the session ran with the "
                             "ordinary scheduling\n")  # fmt: skip
    return session


@app.command("design")
def design(
    out: Annotated[str, typer.Option(help="The folder of the study's results, front and chosen geometries.")],
    candidates: Annotated[int, typer.Option(help="Designs sampled (a scrambled Sobol sequence).", min=16,
                                            max=10_000_000)] = 20000,  # fmt: skip
    seed: Annotated[int, typer.Option(help="The sample's seed: the same seed, the same study.", min=0)] = 0,
    span: Annotated[float, typer.Option(help="Each length within this fraction of the prototype's.", min=0.01,
                                        max=0.9)] = 0.25,  # fmt: skip
    free: Annotated[bool, typer.Option("--free", help="d1, d2 and e13, e23 free (mode 1 only: mode 2 needs "
                                       "e13 = e23); default symmetric.")] = False,  # fmt: skip
    grid: Annotated[int, typer.Option(help="Poses per angle over each mode's range of motion.", min=3,
                                      max=201)] = 21,  # fmt: skip
    keep: Annotated[int, typer.Option(help="Designs to write as geometry TOML files.", min=1, max=100)] = 5,
    batch: Annotated[int, typer.Option(help="Designs per task.", min=1, max=1_000_000)] = 2000,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    checkpoint: CheckpointOpt = None,
    objectives: Annotated[str, typer.Option(help="The objectives, comma-separated: det-a, det-b (mode 1's "
                                            "singularity margins), travel, force, voltage, clearance.")]
    = "det-a,det-b,travel,force",  # fmt: skip
    rate: Annotated[float, typer.Option(help="Repetitions per minute of the reference programmes (each movement "
                                        "over the whole range) that the drive must follow.", min=0.1,
                                        max=60.0)] = 3.0,  # fmt: skip
    rom: Annotated[str, typer.Option(help="The range of motion required: table-2.1 (the thesis's design range) "
                                     "or a TOML file with a [range_of_motion] table (flexion_deg, ...).")]
    = "table-2.1",  # fmt: skip
    as_json: JsonOpt = False,
) -> None:
    """A geometry study: sample designs around the prototype; keep those that reach the whole range of motion in
    both modes, follow the reference programmes within the motor's speed, torque and voltage, keep their carriages
    on the guides and their rods clear of each other, the post and the guides; and find the Pareto front of the
    objectives. The front's designs that beat the prototype on two objectives or more, and are worse on none, are
    written as geometry TOML files that every command takes (--geometry FILE), with report.html comparing them
    with the prototype on every objective and constraint."""
    from rehabkit.studies.ankle import geometry_study, parse_objectives, range_of_motion_from

    names = parse_objectives(objectives)
    wanted = range_of_motion_from(rom)
    staged = prepare_out(out)
    result = geometry_study(candidates=candidates, seed=seed, span=span, symmetric=not free, grid=grid,
                            keep=keep, batch=batch, objectives=names, rate=rate, rom=wanted, workers=workers,
                            scheduler=scheduler, checkpoint=checkpoint or f"{Path(out).resolve()}.checkpoint",
                            folder=staged.path, progress=not as_json)  # fmt: skip
    from rehabkit.reports.studies import write_ankle_study

    summary, files = write_ankle_study(staged.path, result)
    summary["files"] = staged.publish(files)

    def render(p):
        console.print(f"{p['assembled']} of {p['candidates']} designs reach the whole range in "
                      f"{'both modes' if not free else 'mode 1'}, {p['feasible']} meet every constraint; "
                      f"{p['front']} on the Pareto front; {len(p['kept'])} kept ({p['kept_because']})",
                      highlight=False)  # fmt: skip
        rows = [["prototype", *[_fmt(v) for v in p["prototype"].values()]]]
        rows += [[k["name"], *[_fmt(v) for v in k["objectives"].values()]] for k in p["kept"]]
        table("Designs (the prototype first)", ["design", *p["prototype"].keys()], rows)
        made = ", ".join(p["files"][k["name"]] for k in p["kept"])
        console.print(f"Front: {p['files']['front']}   report: {p['files']['report']}   geometries: {made}",
                      highlight=False)  # fmt: skip

    emit(summary, as_json, render)
