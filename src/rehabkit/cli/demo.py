"""``rehabkit demo``: the ankle robot from kinematics to a closed-loop therapy session with a report."""

from __future__ import annotations

from typing import Annotated

import numpy as np
import typer
from rich.progress import Progress

from rehabkit.cli.common import console, prepare_out, table


def demo(
    out: Annotated[str, typer.Option(help="Folder for the figures and the report.")] = "rehabkit-demo",
    grid: Annotated[int, typer.Option(help="Grid points per axis of the singularity map.", min=11, max=1000)] = 153,
    plant: Annotated[
        str, typer.Option(help="Plant of the closed-loop runs: mujoco (the multibody model) or model (our equations).")
    ] = "mujoco",
) -> None:
    """The prototype ankle robot: home pose, assembly modes, singularity map, and closed-loop runs with reports.

    Runs the thesis's co-simulation and flexion-test profiles (thesis §6.5-6.6) on the MuJoCo multibody
    plant and, since the co-simulation profile is beyond the motor, also the fastest playback of it
    that the motor can follow; writes an HTML report for each, with frames of the multibody scene.
    """
    if plant not in ("mujoco", "model"):
        raise ValueError(f"--plant must be mujoco or model, got {plant!r}")
    from rehabkit.mechanisms.ankle.fk_polynomial import solve_forward_displacement
    from rehabkit.mechanisms.ankle.geometry import load_ankle
    from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics
    from rehabkit.mechanisms.ankle.session import fastest_feasible_profile, run_session
    from rehabkit.mechanisms.ankle.singularity import singularity_map
    from rehabkit.multibody.plants import ankle_plant
    from rehabkit.reports.ankle_session import save_session
    from rehabkit.trajectories.therapy import named_profile
    from rehabkit.viz.singularity import plot_singularity_maps

    staged = prepare_out(out)  # refused now, not after the runs, if it cannot be used
    g = load_ankle("prototype")
    console.rule("[bold]rehabkit demo: the 2-PUS+RR ankle rehabilitation robot (prototype geometry)")
    home = g.home_points * 1e3
    q_home = solve_inverse_kinematics(g, 1, np.zeros(3))
    table(
        "Home pose (platform horizontal)",
        ["point", "X (mm)", "Y (mm)", "Z (mm)", "slider q (mm)"],
        [["B1", *home[0], q_home[0] * 1e3], ["B2", *home[1], q_home[1] * 1e3]],
    )
    for mode in (1, 2):
        res = solve_forward_displacement(g, mode, q_home)
        decision = res.working_decision()
        table(
            f"Forward kinematics at the home sliders, mode {mode}: {len(res.solutions)} solutions, "
            f"{len(res.assembly_modes)} real",
            ["#", "B1 (mm)", "B2 (mm)", "psi (deg)", "working"],
            [
                [i + 1, _vec(a.points[0] * 1e3), _vec(a.points[1] * 1e3), _vec(np.degrees(a.angles)),
                 _working_label(a, decision)]
                for i, a in enumerate(res.assembly_modes)
            ],
        )  # fmt: skip
        if decision.ambiguous:
            console.print(f"mode {mode}: {decision.reason}")
    sessions = {}
    notes = {}
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("singularity maps", total=8)
        maps = [singularity_map(g, mode, grid) for mode in (1, 2)]
        path = plot_singularity_maps(maps, staged.path / "singularity_map.png")
        progress.update(task, advance=1, description="the fastest co-simulation the motor can follow")
        scale, _, feasible, _ = fastest_feasible_profile(g, "co-simulation")
        runs = [("co-simulation", named_profile("co-simulation")[1]),
                ("flexion-test", named_profile("flexion-test")[1]),
                ("co-simulation-feasible", feasible)]  # fmt: skip
        notes["co-simulation"] = (
            "The thesis's co-simulation profile needs more than the Pololu 37D can give at 12 V (docs/therapy.md): the "
            f"supervisor stops it. The fastest playback the motor can follow is {scale:g} times slower: see "
            "../co-simulation-feasible/report.html.",
        )
        notes["co-simulation-feasible"] = (
            f"The co-simulation profile (thesis §6.5) played {scale:g} times slower, the fastest the motor can "
            "follow (actuator sizing: speed, torque and voltage within the datasheet).",
        )
        for name, ref in runs:
            progress.update(task, advance=1, description=f"{name}: closed loop on the {plant} plant")
            # the thesis profiles reach 46 deg (prototype §5.4), past the 45.8 deg design range
            sessions[name] = run_session(g, 1, ref, ignore_motor_limits=True, allow_beyond_range=True,
                                         plant=ankle_plant(plant))  # fmt: skip
            progress.update(task, advance=1, description=f"{name}: plots and report")
            save_session(sessions[name], staged.path / name, title=f"Ankle robot, {name} profile (thesis §6.5-6.6)",
                         extra_notes=notes.get(name, ()))  # fmt: skip
        progress.update(task, advance=1)
    out = staged.commit()
    path = out / path.name
    for smap in maps:
        s = smap.summary()
        console.print(
            f"mode {s['mode']}: |det A| in [{s['min_abs_det_A_mm3']:.4g}, {s['max_abs_det_A_mm3']:.4g}] mm^3, "
            f"{s['type2_points']} type-2 and {s['type1_points']} type-1 grid points"
        )
    console.print("[yellow]Mode 2 is type-2 singular along psi_z = 0 (det A = 0 at home); the built robot locks psi_y.")
    console.print(f"Singularity map: [bold]{path}[/bold]")
    for name, s in sessions.items():
        m = s.result.metrics
        verdict = "within" if s.sizing.ok else "BEYOND"
        console.print(
            f"[bold]{name}[/bold]: {verdict} the Pololu 37D's limits; max actuator error "
            f"{m['max_actuator_error_mm']:.3f} mm, max platform error {m['max_platform_error_deg']:.3f} deg, "
            f"max voltage {m['max_voltage_V']:.1f} V"
            + (f"; stopped at {m['stop_time_s']:.3f} s ({m['stop_reason']})" if m["stopped"] else "")
        )
        if not s.sizing.ok:
            console.print("  " + s.sizing.violations[0])
        if "max_constraint_violation_m" in m:
            console.print(f"  multibody plant: largest loop-closure error {m['max_constraint_violation_m']:.2e} m")
        console.print(f"  report: {out / name / 'report.html'}")
    console.print(
        f"The fastest co-simulation profile the motor can follow is {scale:g} times slower than the thesis's."
    )


def _working_label(a, decision) -> str:
    """"yes" for the working pose, "either" for the candidates the sliders cannot tell apart."""
    if a is decision.working:
        return "yes"
    return "either" if decision.undecided_between(a) else ""


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"
