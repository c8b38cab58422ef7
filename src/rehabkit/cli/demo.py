"""``rehabkit demo``: the ankle robot's home pose, its assembly modes and its singularity map."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from rehabkit.cli.common import console, table


def demo(
    out: Annotated[Path, typer.Option(help="Folder for the figures.")] = Path("rehabkit-demo"),
    grid: Annotated[int, typer.Option(help="Grid points per axis of the singularity map.", min=11, max=1000)] = 153,
) -> None:
    """Show the prototype ankle robot: home pose, forward-kinematics assembly modes, singularity map."""
    from rehabkit.mechanisms.ankle.fk_polynomial import solve_forward_displacement
    from rehabkit.mechanisms.ankle.geometry import load_geometry
    from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics
    from rehabkit.mechanisms.ankle.singularity import singularity_map
    from rehabkit.viz.singularity import plot_singularity_maps

    g = load_geometry("prototype")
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
        working = res.working_mode()
        table(
            f"Forward kinematics at the home sliders, mode {mode}: {len(res.solutions)} solutions, "
            f"{len(res.assembly_modes)} real",
            ["#", "B1 (mm)", "B2 (mm)", "psi_x, psi_y, psi_z (deg)", "working"],
            [
                [
                    i + 1,
                    _vec(a.points[0] * 1e3),
                    _vec(a.points[1] * 1e3),
                    _vec(np.degrees(a.angles)),
                    "yes" if a is working else "",
                ]
                for i, a in enumerate(res.assembly_modes)
            ],
        )
    with console.status("Computing singularity maps..."):
        maps = [singularity_map(g, mode, grid) for mode in (1, 2)]
    path = plot_singularity_maps(maps, out / "singularity_map.png")
    for smap in maps:
        s = smap.summary()
        console.print(
            f"mode {s['mode']}: |det A| in [{s['min_abs_det_A_mm3']:.4g}, {s['max_abs_det_A_mm3']:.4g}] mm^3, "
            f"|det B| in [{s['min_abs_det_B']:.4g}, {s['max_abs_det_B']:.4g}], "
            f"{s['type2_points']} type-2 and {s['type1_points']} type-1 grid points"
        )
    console.print("[yellow]Mode 2 is type-2 singular along psi_z = 0 (det A = 0 at home); the built robot locks psi_y.")
    console.print(f"Singularity map written to [bold]{path}[/bold]")


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in v) + ")"
