"""The fixed-hip biped as a MuJoCo model, generated from a :class:`~rehabkit.mechanisms.biped.model.BipedModel`.

Base frame {0} of the thesis: x0 lateral towards the right leg, y0 forward, z0
up; gravity along -z0. Each leg is a chain of three bodies (thigh, shank, foot)
hanging from its hip joint at x0 = +-L, each on a hinge about x0 (positive
swings the distal link forward, the joint convention of
:mod:`rehabkit.mechanisms.biped.kinematics`); link i's centre of mass lies l_ci
below its proximal joint, its sagittal moment of inertia is the model's I_i
(the two other principal moments, which a planar motion never excites, are set
to I_i and 1e-3 I_i so that the inertia is physical). The pelvis is welded to
the world (the thesis's fixed hip). Joint torques enter as motor actuators of
gear 1; MuJoCo integrates with RK4 at the control period divided by
``substeps``. docs/multibody.md compares it with the equations model.

Examples
--------
>>> import numpy as np
>>> from rehabkit.mechanisms.biped import load_biped
>>> from rehabkit.mechanisms.biped.dynamics import gravity_vector
>>> from rehabkit.multibody.biped import build_biped, set_biped_state
>>> model = load_biped()
>>> mm = build_biped(model)
>>> q = np.radians([30, -60, 20, -15, -90, -25])
>>> set_biped_state(mm, q)
>>> bool(np.allclose(mm.data.qfrc_bias[mm.info["dof"]], gravity_vector(model, q)))  # at rest: bias = g(q)
True
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.core.lazy import lazy_import
from rehabkit.mechanisms.biped.model import BipedModel
from rehabkit.mechanisms.biped.simulation import BipedPlantStart
from rehabkit.multibody.engine import (
    MujocoModel,
    check_timestep,
    load_mujoco,
    mj_step_address,
    mjcf_header,
    substeps_per_period,
)
from rehabkit.sim.loop import Component, NoWork, PlantBuild

_kernels = lazy_import("rehabkit.multibody._biped_kernels")

__all__ = ["biped_mjcf", "build_biped", "set_biped_state", "MujocoBipedParams", "mujoco_biped_component",
           "MujocoBipedPlant"]

_JOINTS = ("hip", "knee", "ankle")
_SIDES = (("right", 1.0), ("left", -1.0))


def biped_mjcf(
    model: BipedModel,
    timestep: float = 5e-4,
    armature: ArrayLike | None = None,
    damping: ArrayLike | None = None,
    gear: ArrayLike | None = None,
) -> str:
    """The MJCF text of the biped (see the module docstring).

    ``armature``, ``damping`` (per joint, our order) add the motors' reflected rotor inertia and damping
    r^2 J_m, r^2 B (eq. 2.35 of the biped thesis); ``gear`` (N m per unit of control, e.g. r K_a / R_a per
    volt) scales the actuators.

    Parameters
    ----------
    model : BipedModel
        Lengths, masses, centres of mass, inertias, gravity.
    timestep : float, optional
        MuJoCo's step (s), in (0, 10 ms].
    armature, damping : array_like, shape (6,), optional
        Added joint inertia (kg m^2) and damping (N m s/rad); default 0.
    gear : array_like, shape (6,), optional
        The actuators' gear; default 1 (the control is the joint torque).

    Returns
    -------
    str

    Raises
    ------
    InvalidParameterError
        A timestep out of range.

    Examples
    --------
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> xml = biped_mjcf(load_biped())
    >>> xml.splitlines()[0], xml.count('type="hinge"')
    ('<mujoco model="biped-P-A">', 6)
    """
    armature = np.zeros(6) if armature is None else np.asarray(armature, dtype=float)
    damping = np.zeros(6) if damping is None else np.asarray(damping, dtype=float)
    gear = np.ones(6) if gear is None else np.asarray(gear, dtype=float)
    timestep = check_timestep(timestep)
    legs = []
    for leg_index, ((side, sign), leg) in enumerate(zip(_SIDES, model.legs)):
        segs = leg.segments
        positions = (f"{sign * model.hip_half_width:.17g} 0 0", f"0 0 {-segs[0].length:.17g}",
                     f"0 0 {-segs[1].length:.17g}")  # fmt: skip
        color = "0.2 0.45 0.8 1" if sign > 0 else "0.9 0.55 0.2 1"
        body = ""
        for k in (2, 1, 0):  # innermost first: the foot, then the shank around it, then the thigh
            seg, j = segs[k], 3 * leg_index + k
            body = (
                f'<body name="{side}_{seg.name}" pos="{positions[k]}">'
                f'<joint name="{side}_{_JOINTS[k]}" type="hinge" axis="1 0 0" armature="{armature[j]:.17g}" '
                f'damping="{damping[j]:.17g}"/>'
                f'<inertial pos="0 0 {-seg.com:.17g}" mass="{seg.mass:.17g}" '
                f'diaginertia="{seg.inertia:.17g} {seg.inertia:.17g} {1e-3 * seg.inertia:.17g}"/>'
                f'<geom type="capsule" fromto="0 0 0 0 0 {-seg.length:.17g}" size="0.02" contype="0" '
                f'conaffinity="0" rgba="{color}"/>{body}</body>'
            )
        legs.append(body)
    motors = "".join(
        f'<motor name="{side}_{jn}_motor" joint="{side}_{jn}" gear="{gear[3 * li + k]:.17g}"/>'
        for li, (side, _) in enumerate(_SIDES)
        for k, jn in enumerate(_JOINTS)
    )
    return (
        mjcf_header(f"biped-{model.name}", timestep, "RK4", (0.0, 0.0, -model.gravity))
        + f"""
  <worldbody>
    <light pos="1 1 1.5" dir="-1 -1 -1.5"/>
    <camera name="side" pos="1.6 0 -0.35" xyaxes="0 1 0 0 0 1"/>
    <body name="pelvis">
      <geom type="box" size="{model.hip_half_width * 1.3:.6g} 0.04 0.03" contype="0" conaffinity="0"
            rgba="0.5 0.5 0.5 1"/>
      {"".join(legs)}
    </body>
  </worldbody>
  <actuator>{motors}</actuator>
</mujoco>
"""
    )


def build_biped(model: BipedModel, timestep: float = 5e-4, **motors: ArrayLike) -> MujocoModel:
    """Compile :func:`biped_mjcf` (``motors``: its armature, damping, gear); ``info["qpos"]`` maps our joint
    order to MuJoCo's qpos addresses.

    Parameters
    ----------
    model : BipedModel
        The biped.
    timestep : float, optional
        MuJoCo's step (s).
    **motors : array_like
        ``armature``, ``damping``, ``gear`` of :func:`biped_mjcf`.

    Returns
    -------
    MujocoModel
        ``info`` holds ``qpos`` and ``dof`` (the addresses of our six joints) and ``biped`` (the model).

    Raises
    ------
    InvalidParameterError
        A timestep out of range, or MuJoCo is not installed.

    Examples
    --------
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> mm = build_biped(load_biped(), 1e-3)
    >>> mm.model.nq, mm.info["qpos"].tolist(), mm.model.opt.timestep
    (6, [0, 1, 2, 3, 4, 5], 0.001)
    """
    mujoco = load_mujoco()

    mm = MujocoModel.from_xml(biped_mjcf(model, timestep, **motors))
    adr = []
    for side, _ in _SIDES:
        for j in _JOINTS:
            jid = mujoco.mj_name2id(mm.model, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_{j}")
            adr.append(int(mm.model.jnt_qposadr[jid]))
    mm.info.update({"qpos": np.array(adr), "dof": np.array(adr), "biped": model})
    return mm


def set_biped_state(mm: MujocoModel, q: ArrayLike, qd: ArrayLike | None = None) -> None:
    """Joint angles (and rates) in our order [right hip, knee, ankle, left ...], then ``mj_forward``.

    The data are reset first.

    Parameters
    ----------
    mm : MujocoModel
        From :func:`build_biped`.
    q : array_like, shape (6,)
        Joint angles (rad).
    qd : array_like, shape (6,), optional
        Joint rates (rad/s); default at rest.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> mm = build_biped(load_biped())
    >>> set_biped_state(mm, np.radians([90, 0, 0, 0, 0, 0]))
    >>> mm.data.xanchor[mm.model.joint("right_knee").id].round(4) + 0.0  # the knee, thigh horizontal
    array([0.1   , 0.2568, 0.    ])
    """
    mujoco = load_mujoco()

    mujoco.mj_resetData(mm.model, mm.data)
    mm.data.qpos[mm.info["qpos"]] = np.asarray(q, dtype=float)
    if qd is not None:
        mm.data.qvel[mm.info["dof"]] = np.asarray(qd, dtype=float)
    mujoco.mj_forward(mm.model, mm.data)


class MujocoBipedParams(NamedTuple):
    """The MuJoCo plant of the biped: addresses and views of the bindings' ``mjModel``/``mjData``.

    Attributes
    ----------
    step : int
        Address of ``mj_step``.
    model, data : int
        Addresses of the ``mjModel`` and ``mjData``.
    qpos, qvel, ctrl : ndarray
        Views of the ``mjData`` arrays.
    qadr : ndarray of int64, shape (6,)
        qpos (= dof) addresses of our joints.
    substeps : int
        MuJoCo steps per control period.

    Examples
    --------
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> params = mujoco_biped_component(build_biped(load_biped(), 2.5e-4), 1e-3).params
    >>> params.substeps, params.qadr.tolist()
    (4, [0, 1, 2, 3, 4, 5])
    """

    step: int  # address of mj_step
    model: int
    data: int
    qpos: NDArray
    qvel: NDArray
    ctrl: NDArray
    qadr: NDArray  # (6,) qpos (= dof) addresses of our joints
    substeps: int  # MuJoCo steps per control period


def mujoco_biped_component(mm: MujocoModel, dt: float) -> Component:
    """Parameters and work of ``_biped_kernels.mujoco_biped_plant_step``; the period must be a whole number of
    MuJoCo steps.

    Parameters
    ----------
    mm : MujocoModel
        From :func:`build_biped`; it must stay alive while the loop runs.
    dt : float
        The control period (s).

    Returns
    -------
    Component
        :class:`MujocoBipedParams` and no work.

    Raises
    ------
    InvalidParameterError
        ``dt`` is not a whole number of MuJoCo steps.

    Examples
    --------
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> mujoco_biped_component(build_biped(load_biped(), 5e-4), 1e-3).params.substeps
    2
    """
    n = substeps_per_period(mm.model, dt)
    d = mm.data
    params = MujocoBipedParams(mj_step_address(), mm.model_address, mm.data_address, d.qpos, d.qvel, d.ctrl,
                               np.asarray(mm.info["qpos"], dtype=np.int64), n)  # fmt: skip
    return Component(params, NoWork())


class MujocoBipedPlant:
    """The biped's legs on MuJoCo as the plant of :func:`rehabkit.mechanisms.biped.simulation.simulate`: RK4 at
    the control period divided by the substeps, the motors' reflected inertia and damping as armature and damping.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped.simulation import position_experiment
    >>> on_mujoco = position_experiment(duration=0.5, plant=MujocoBipedPlant())
    >>> ours = position_experiment(duration=0.5)
    >>> on_mujoco.plant, bool(np.abs(on_mujoco.q - ours.q).max() < 1e-9)  # the same motion (docs/multibody.md)
    ('mujoco', True)
    """

    name = "mujoco"

    def build(self, start: BipedPlantStart) -> PlantBuild:
        """Compile the legs for ``start`` (step ``dt / substeps``), set the initial state, bind the loop kernel.

        Parameters
        ----------
        start : BipedPlantStart
            The run's model, period, substeps, initial state and motor terms.

        Returns
        -------
        PlantBuild
            Keeps the MuJoCo model alive (``keepalive``).

        Examples
        --------
        >>> import numpy as np
        >>> from rehabkit.mechanisms.biped import load_biped
        >>> from rehabkit.mechanisms.biped.simulation import BipedPlantStart
        >>> start = BipedPlantStart(load_biped(), 1e-3, np.zeros(12), 2, np.zeros(6), np.zeros(6), np.ones(6))
        >>> built = MujocoBipedPlant().build(start)
        >>> built.name, built.keepalive[0].model.opt.timestep
        ('mujoco', 0.0005)
        """
        mm = build_biped(start.model, start.dt / start.substeps, armature=start.extra_inertia,
                         damping=start.extra_damping, gear=start.input_gain)  # fmt: skip
        set_biped_state(mm, start.x0[:6], start.x0[6:])
        return PlantBuild(self.name, _kernels.advance_mujoco_biped, mujoco_biped_component(mm, start.dt),
                               keepalive=(mm,))  # fmt: skip
