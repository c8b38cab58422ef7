"""MuJoCo as a plant inside compiled loops.

MuJoCo's Python bindings step a model with ``mujoco.mj_step(model, data)``;
that costs a Python call per tick. The compiled closed loops of rehabkit
(:mod:`rehabkit.sim.loop`) instead call the C function ``mj_step`` of the very
library the bindings load, through its address (:func:`mj_step_address`, bound
when a plant is built, never at import), with the addresses of the bindings'
own ``mjModel`` and ``mjData``, and read and write the state through NumPy
views of the bindings' arrays (``data.qpos``, ``data.ctrl``, ...). The
simulation is the same (a test steps one model both ways and compares bit for
bit); only the Python call per tick is gone.

A :class:`MujocoModel` keeps the model and its data alive for as long as
compiled code holds their addresses (docs/multibody.md, "The plant inside the
compiled loop").

Examples
--------
>>> from rehabkit.multibody.engine import MujocoModel, mjcf_header
>>> xml = mjcf_header("pendulum", 1e-3, "RK4", (0.0, 0.0, -9.81)) + '''
...   <worldbody><body name="rod"><joint name="hinge" type="hinge" axis="1 0 0"/>
...     <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.01" mass="1"/></body></worldbody>
... </mujoco>'''
>>> mm = MujocoModel.from_xml(xml)
>>> mm.model.nq, mm.model.opt.timestep
(1, 0.001)
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from types import ModuleType
from typing import Any

from rehabkit.errors import InvalidParameterError

__all__ = [
    "MujocoModel",
    "mujoco_library",
    "mj_step_address",
    "load_mujoco",
    "mjcf_header",
    "check_timestep",
    "substeps_per_period",
]


def load_mujoco() -> ModuleType:
    """Import :mod:`mujoco` or explain how to get it (offscreen rendering through EGL unless MUJOCO_GL says).

    Returns
    -------
    module
        The ``mujoco`` bindings.

    Raises
    ------
    InvalidParameterError
        MuJoCo is not installed (the message says how to install it).

    Examples
    --------
    >>> load_mujoco().__name__
    'mujoco'
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise InvalidParameterError(
            "the multibody plant needs MuJoCo: pip install mujoco"
        ) from exc
    return mujoco


@lru_cache(maxsize=1)
def mujoco_library() -> ctypes.CDLL:
    """The ``libmujoco`` shared library that the :mod:`mujoco` bindings themselves load.

    ``mj_step`` and ``mj_forward`` get their C signatures
    ``void f(const mjModel*, mjData*)``. Loaded once.

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    InvalidParameterError
        MuJoCo is not installed.
    OSError
        No ``libmujoco`` next to the bindings.

    Examples
    --------
    >>> mujoco_library().mj_step.restype is None
    True
    """
    mujoco = load_mujoco()
    folder = os.path.dirname(mujoco.__file__)
    candidates = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "*.dylib")))
    if not candidates:  # pragma: no cover - depends on the wheel layout
        raise OSError(f"libmujoco not found next to the mujoco bindings in {folder}")
    lib = ctypes.CDLL(candidates[0])
    for name in ("mj_step", "mj_forward"):
        fn = getattr(lib, name)
        fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        fn.restype = None
    return lib


def mj_step_address() -> int:
    """The address of ``mj_step`` in the ``libmujoco`` the bindings use, for compiled plants.

    Returns
    -------
    int
        A function pointer, valid while the library is loaded.

    Examples
    --------
    >>> mj_step_address() > 0
    True
    """
    return int(ctypes.cast(mujoco_library().mj_step, ctypes.c_void_p).value)


@dataclass
class MujocoModel:
    """A compiled MuJoCo model and one data instance, with the indices the plant adapters need.

    Parameters
    ----------
    xml : str
        The MJCF text it was compiled from.
    model : mujoco.MjModel
        The compiled model.
    data : mujoco.MjData
        Its data.
    info : dict, optional
        What the builders record: joint addresses, names, the parameter objects.

    Examples
    --------
    >>> xml = mjcf_header("empty", 1e-3, "Euler", (0, 0, -9.81)) + "<worldbody/></mujoco>"
    >>> MujocoModel.from_xml(xml, purpose="example").info
    {'purpose': 'example'}
    """

    xml: str
    model: object = field(repr=False)
    data: object = field(repr=False)
    info: dict = field(default_factory=dict)

    @classmethod
    def from_xml(cls, xml: str, **info: Any) -> MujocoModel:
        """Compile ``xml`` and make one data instance.

        Parameters
        ----------
        xml : str
            MJCF text.
        **info : Any
            Stored in :attr:`info`.

        Returns
        -------
        MujocoModel

        Raises
        ------
        ValueError
            MuJoCo cannot compile ``xml`` (MuJoCo's message).

        Examples
        --------
        >>> mm = MujocoModel.from_xml(mjcf_header("empty", 1e-3, "Euler", (0, 0, -9.81)) + "<worldbody/></mujoco>")
        >>> mm.model.nbody, mm.xml.startswith('<mujoco model="empty">')
        (1, True)
        """
        mujoco = load_mujoco()
        model = mujoco.MjModel.from_xml_string(xml)
        return cls(xml=xml, model=model, data=mujoco.MjData(model), info=dict(info))

    @property
    def model_address(self) -> int:
        """The address of the bindings' ``mjModel``, for compiled code."""
        return int(self.model._address)

    @property
    def data_address(self) -> int:
        """The address of the bindings' ``mjData``, for compiled code."""
        return int(self.data._address)

    def reset(self) -> None:
        """Reset the data to the model's initial state (``mj_resetData``).

        Examples
        --------
        >>> body = '<worldbody><body><joint type="hinge"/><geom size="0.1" mass="1"/></body></worldbody>'
        >>> mm = MujocoModel.from_xml(mjcf_header("ball", 1e-3, "Euler", (0, 0, -9.81)) + body + "</mujoco>")
        >>> mm.data.qpos[0] = 0.3
        >>> mm.reset()
        >>> mm.data.qpos
        array([0.])
        """
        load_mujoco().mj_resetData(self.model, self.data)


def mjcf_header(name: str, timestep: float, integrator: str, gravity: Iterable[float]) -> str:
    """The opening of a rehabkit MJCF model: radians, the step and integrator, gravity, no contacts, a sky.

    Parameters
    ----------
    name : str
        The model's name.
    timestep : float
        MuJoCo's step (s).
    integrator : str
        A MuJoCo integrator: ``"Euler"``, ``"RK4"``, ...
    gravity : iterable of float
        Gravity (m/s^2), three components in the model's world frame.

    Returns
    -------
    str
        The text up to and including the assets; the caller adds the world body,
        actuators and ``</mujoco>``.

    Examples
    --------
    >>> print(mjcf_header("biped", 5e-4, "RK4", (0.0, 0.0, -9.81)).splitlines()[2])
      <option timestep="0.00050000000000000001" integrator="RK4" gravity="0 0 -9.8100000000000005">
    """
    g = " ".join(f"{float(x):.17g}" for x in gravity)
    return f"""<mujoco model="{name}">
  <compiler angle="radian"/>
  <option timestep="{timestep:.17g}" integrator="{integrator}" gravity="{g}">
    <flag contact="disable"/>
  </option>
  <visual><global offwidth="800" offheight="600"/></visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.95 0.95 0.97" rgb2="0.75 0.8 0.88"
             width="64" height="64"/>
  </asset>"""


def check_timestep(timestep: float) -> float:
    """A MuJoCo step in (0, 10 ms].

    Parameters
    ----------
    timestep : float
        The step (s).

    Returns
    -------
    float
        ``timestep``.

    Raises
    ------
    InvalidParameterError
        Not finite or out of range.

    Examples
    --------
    >>> check_timestep(2.5e-4)
    0.00025
    >>> check_timestep(0.1)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: MuJoCo timestep must be in (0, 10 ms], got 0.1 s
    """
    if not (math.isfinite(timestep) and 0 < timestep <= 0.01):
        raise InvalidParameterError(f"MuJoCo timestep must be in (0, 10 ms], got {timestep!r} s")
    return float(timestep)


def substeps_per_period(model: Any, dt: float) -> int:
    """MuJoCo steps per control period; the period must be a whole number of them.

    Parameters
    ----------
    model : mujoco.MjModel
        Gives the step ``model.opt.timestep``.
    dt : float
        The control period (s).

    Returns
    -------
    int

    Raises
    ------
    InvalidParameterError
        ``dt`` is not a whole number (>= 1) of MuJoCo steps.

    Examples
    --------
    >>> mm = MujocoModel.from_xml(mjcf_header("empty", 2.5e-4, "Euler", (0, 0, -9.81)) + "<worldbody/></mujoco>")
    >>> substeps_per_period(mm.model, 1e-3)
    4
    >>> substeps_per_period(mm.model, 1.1e-3)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: the control period 1.1 ms must be a whole number of MuJoCo steps of 0.25 ms
    """
    n = dt / model.opt.timestep
    if abs(n - round(n)) > 1e-6 or round(n) < 1:
        raise InvalidParameterError(
            f"the control period {dt * 1e3:g} ms must be a whole number of MuJoCo steps of "
            f"{model.opt.timestep * 1e3:g} ms"
        )
    return int(round(n))
