"""The ankle robot as a plant for closed-loop simulation: parameters, work and the analytic model.

State ``x = (q1, q2, q1', q2')``. Each actuator follows the screw-driven DC model (6.8),
``q'' = -(alpha/J_eq) q' - (p/J_eq) xi + (beta/J_eq) u``; with the voltage and the load xi held
over a control period the model is linear and is integrated exactly. The load xi_i on each
carriage comes from the mechanism: at the start of every period the platform pose is found from
the true slider positions (compiled Newton forward kinematics, seeded by the previous pose), and
the platform's moment balance about O,

    [B1 x u1 | B2 x u2 | n] (f1, f2, tau_c) = -(M_P(psi_x) x_hat + G5 x W5),

gives the rod forces f_i and xi_i = f_i u_iz. This is the stacked Newton-Euler statics of
:mod:`rehabkit.mechanisms.ankle.statics` with massless rods (5 g each, 1.5 % of the platform) and
without the platform's inertial moment (at most 0.07 N m on the co-simulation profile against M_P
up to 59 N m); a test holds the two together. F_P passes through O and loads no actuator.

Mode 2 as built (psi_y locked, thesis §5.4) is a one-DOF plant driven by both actuators; its
equations are in :mod:`rehabkit.mechanisms.ankle._loop_kernels`.

The plant writes the auxiliary signals of :class:`~rehabkit.mechanisms.ankle.signals.Aux`: the
true pose, the loads, det A and the forward-kinematics flag. The compiled steps are in
:mod:`rehabkit.mechanisms.ankle._loop_kernels`; this module holds their named parameters and work
(Pinocchio's model and data), the ``make_*`` functions, and :class:`ModelPlant`, the factory a
closed loop is handed (the MuJoCo plant, :class:`rehabkit.multibody.ankle.MujocoPlant`, is the other).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.core.lazy import lazy_import
from rehabkit.core.rotations import rotation_from_angles
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, KinematicParams, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.kinematics import ROTATION_ORDER, platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.signals import AUX_SIZE, Aux
from rehabkit.mechanisms.ankle.statics import (
    GRAVITY,
    PASSIVE_TORQUE_COEFFICIENTS,
    AnkleMassModel,
    passive_ankle_torque,
)
from rehabkit.sim.loop import Component

# compiled on first use (building a loop), so that importing this module needs no numba
_kernels = lazy_import("rehabkit.mechanisms.ankle._loop_kernels")
_kin_kernels = lazy_import("rehabkit.mechanisms.ankle._kinematics_kernels")

__all__ = [
    "PlatformLoad",
    "PlantParams",
    "PlantWork",
    "LockedPlantParams",
    "LockedPlantWork",
    "PlantStart",
    "PlantBuild",
    "ModelPlant",
    "make_plant",
    "make_locked_plant",
    "analytic_start",
    "platform_load_params",
    "carriage_loads",
    "zoh_coefficients",
    "cog_coordinates",
    "pose_history",
    "locked_transmission_scale",
]


class PlatformLoad(NamedTuple):
    """What loads the platform besides the rods: the passive ankle torque and the platform's weight (SI)."""

    mp_coeffs: NDArray  # M_P(psi_x) polynomial, eq. (4.79), highest power first, in degrees -> N m
    passive: float  # 1.0 to apply M_P, 0.0 not to
    g5_local: NDArray  # (3,) the platform's centre of gravity in the basis of cog_coordinates
    m5: float  # platform mass (kg)
    gravity: NDArray  # (3,) m/s^2


class PlantParams(NamedTuple):
    """The analytic plant of mode 1 (and unlocked mode 2)."""

    kin: KinematicParams
    load: PlatformLoad
    zoh: NDArray  # (2, 3) zoh_coefficients per actuator for its alpha/J_eq and the period
    gain_u: NDArray  # (2,) beta/J_eq (m/s^2 per V)
    gain_xi: NDArray  # (2,) p/J_eq (m/s^2 per N)
    stall_time: NDArray  # (2,) when each actuator seizes (s; inf: never)
    det_scale: float  # e13 e23 c (m^3): det A is reported relative to it


class PlantWork(NamedTuple):
    """The analytic plant's mutable arrays."""

    history: NDArray  # (3, 3) pose_history of the forward kinematics along the run
    pts: NDArray  # (2, 3) platform points of the current pose
    psi: NDArray  # (3,) the current pose
    xi: NDArray  # (2,) carriage loads held over the next period (N)


class LockedPlantParams(NamedTuple):
    """The one-DOF plant of mode 2 with psi_y locked."""

    kin: KinematicParams
    cog: NDArray  # (3,) platform centre of gravity in the home platform frame (m)
    m5: float
    gravity: NDArray
    gain_u: NDArray
    gain_xi: NDArray
    rate: NDArray  # (2,) alpha/J_eq (1/s)
    stall_time: NDArray
    trans_scale: float  # |dq/dpsi_z| at home (m/rad): the transmission is reported relative to it


class LockedPlantWork(NamedTuple):
    motion: NDArray  # (theta, theta') = (psi_z, psi_z')
    d: NDArray  # (6, 3) scratch of locked_slider_motion
    qs: NDArray  # (6,) sliders and their derivatives with respect to psi_z
    xi: NDArray  # (2,) carriage loads (N)


class PlantStart(NamedTuple):
    """What a closed loop tells its plant factory: the mechanism, the run's period, faults and first pose."""

    geometry: AnkleGeometry
    mode: OperatingMode
    masses: AnkleMassModel
    actuator: ScrewActuator
    dt: float
    first_pose: NDArray  # (3,) platform angles of the reference's first row (rad)
    stall_time: NDArray  # (2,)
    passive_torque: bool
    det_scale: float  # the singularity measure's unit (see PlantParams.det_scale, LockedPlantParams.trans_scale)
    first_sliders: NDArray  # (2,) slider positions of the reference's first row (m)


@dataclass
class PlantBuild:
    """A plant ready for the loop: its component, the loop kernel for it and the mode, the initial signals."""

    name: str
    kernel: object
    component: Component
    x0: NDArray
    aux0: NDArray
    keepalive: tuple = ()


def zoh_coefficients(rate: float, dt: float) -> NDArray:
    """``(e, f, g)`` such that ``q'' = -rate q' + drive`` held over ``dt`` gives ``q+ = q + f v + g drive`` and
    ``v+ = e v + f drive`` exactly.

    Examples
    --------
    >>> zoh_coefficients(0.0, 1e-3).tolist()
    [1.0, 0.001, 5e-07]
    """
    if rate * dt < 1e-9:
        return np.array([1.0, dt, 0.5 * dt * dt])
    e = math.exp(-rate * dt)
    f = (1.0 - e) / rate
    return np.array([e, f, (dt - f) / rate])


def cog_coordinates(home_points: NDArray, cog: NDArray) -> NDArray:
    """Coordinates of ``cog`` in the basis (b1, b2, b1 x b2) of the home points, for the compiled load balance."""
    b1, b2 = home_points
    basis = np.column_stack([b1, b2, np.cross(b1, b2)])
    return np.linalg.solve(basis, cog)


def pose_history(start: ArrayLike) -> NDArray:
    """History array for tracking the pose along a run, starting at the pose ``start`` (3,)."""
    h = np.full((3, 3), np.nan)
    h[1] = start
    return h


def platform_load_params(geometry: AnkleGeometry, masses: AnkleMassModel, passive_torque: bool = True) -> PlatformLoad:
    """The platform's loads for the compiled balance: M_P, the platform's weight (eq. (4.79), Table 6.2)."""
    return PlatformLoad(
        mp_coeffs=np.array(PASSIVE_TORQUE_COEFFICIENTS),
        passive=1.0 if passive_torque else 0.0,
        g5_local=cog_coordinates(geometry.home_points, masses.platform_cog),
        m5=masses.platform_mass,
        gravity=GRAVITY.copy(),
    )


def carriage_loads(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    angles: ArrayLike,
    masses: AnkleMassModel,
    passive_torque: bool = True,
) -> tuple[NDArray, float]:
    """The carriage loads xi (2,) (N) and det A (m^3) at platform ``angles``: the readable form of the plant's balance.

    Builds ``A = [B1 x u1 | B2 x u2 | n]`` and solves ``A (f1, f2, tau_c) = -(M_P x_hat + G5 x W5)`` with
    :func:`numpy.linalg.solve`; ``xi_i = f_i u_iz``. The compiled plant solves the same balance by
    Cramer's rule (:func:`rehabkit.mechanisms.ankle._loop_kernels.platform_load`); a test holds the two
    together.
    """
    m = check_mode(geometry, mode)
    psi = np.asarray(angles, dtype=float)
    pts = platform_points(geometry, psi)
    q = solve_inverse_kinematics(geometry, m, psi, allow_beyond_range=True)
    rods = geometry.guide_points(q)
    u = (pts - rods) / geometry.rod_lengths[:, None]  # unit rod directions A_i -> B_i
    s = pts[1] - pts[0] if m is OperatingMode.MODE_1 else pts[1] + pts[0]
    s = s / np.linalg.norm(s)
    n = np.cross([0.0, 1.0, 0.0], s)
    n /= np.linalg.norm(n)
    a = np.column_stack([np.cross(pts[0], u[0]), np.cross(pts[1], u[1]), n])
    cog = rotation_from_angles(psi, ROTATION_ORDER) @ masses.platform_cog
    weight = np.cross(cog, masses.platform_mass * GRAVITY)
    passive = passive_ankle_torque(psi[0]) if passive_torque else 0.0
    f1, f2, _ = np.linalg.solve(a, -(np.array([passive, 0.0, 0.0]) + weight))
    moment_rows = [np.cross(pts[0], u[0]), np.cross(pts[1], u[1]), np.cross(s, [0.0, geometry.c, 0.0])]
    det_a = np.linalg.det(np.stack(moment_rows))
    return np.array([f1 * u[0, 2], f2 * u[1, 2]]), float(det_a)


def locked_transmission_scale(geometry: AnkleGeometry) -> float:
    """|dq/dpsi_z| (m/rad) at the home pose of mode 2 with psi_y locked: the unit of its transmission ratio."""
    qs = np.zeros(6)
    _kin_kernels.locked_slider_motion(geometry.kinematic_params(OperatingMode.MODE_2), 0.0, np.zeros((6, 3)), qs)
    return float(math.hypot(qs[2], qs[3]))


def make_plant(start: PlantStart) -> Component:
    """The analytic plant of mode 1 at ``start``: parameters and work, the loads of the first pose computed."""
    act, dt = start.actuator, start.dt
    params = PlantParams(
        kin=start.geometry.kinematic_params(start.mode),
        load=platform_load_params(start.geometry, start.masses, start.passive_torque),
        zoh=np.stack([zoh_coefficients(act.alpha / act.j_eq, dt)] * 2),
        gain_u=np.full(2, act.input_gain),
        gain_xi=np.full(2, act.p / act.j_eq),
        stall_time=np.asarray(start.stall_time, dtype=float),
        det_scale=float(start.det_scale),
    )
    work = PlantWork(pose_history(start.first_pose), np.zeros((2, 3)), np.zeros(3), np.zeros(2))
    return Component(params, work)


def make_locked_plant(start: PlantStart) -> Component:
    """The one-DOF plant of mode 2 with psi_y locked, at rest at ``start.first_pose``."""
    act = start.actuator
    params = LockedPlantParams(
        kin=start.geometry.kinematic_params(OperatingMode.MODE_2),
        cog=start.masses.platform_cog,
        m5=start.masses.platform_mass,
        gravity=GRAVITY.copy(),
        gain_u=np.full(2, act.input_gain),
        gain_xi=np.full(2, act.p / act.j_eq),
        rate=np.full(2, act.alpha / act.j_eq),
        stall_time=np.asarray(start.stall_time, dtype=float),
        trans_scale=float(start.det_scale),
    )
    work = LockedPlantWork(np.array([start.first_pose[2], 0.0]), np.zeros((6, 3)), np.zeros(6), np.zeros(2))
    return Component(params, work)


def analytic_start(start: PlantStart) -> tuple[Component, NDArray, NDArray]:
    """The analytic plant for ``start`` with its state and auxiliary signals at the first pose, at rest.

    The sliders start at the reference's first row; the plant's outputs (pose, loads, det A) are
    computed here. Every plant starts from these signals (the MuJoCo plant too).
    """
    x = np.zeros(4)
    x[:2] = start.first_sliders
    aux = np.zeros(AUX_SIZE)
    if start.mode is OperatingMode.MODE_2:
        component = make_locked_plant(start)
        _kernels.locked_plant_start(x, component.params, component.work, aux)
    else:
        component = make_plant(start)
        _kernels.plant_output(x, component.params, component.work, aux)
    return component, x, aux


class ModelPlant:
    """rehabkit's analytic plant (this module): the factory a closed loop is handed by default."""

    name = "model"

    def build(self, start: PlantStart) -> PlantBuild:
        """The analytic plant and the loop kernel of its mode, starting at ``start``."""
        component, x0, aux0 = analytic_start(start)
        kernel = _kernels.advance_mode_2_locked if start.mode is OperatingMode.MODE_2 else _kernels.advance_mode_1
        return PlantBuild(self.name, kernel, component, x0, aux0)


assert len(Aux) == AUX_SIZE
