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
compiled code holds their addresses.
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
from dataclasses import dataclass, field
from functools import lru_cache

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


def load_mujoco():
    """Import :mod:`mujoco` or explain how to get it (offscreen rendering through EGL unless MUJOCO_GL says)."""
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
    """The ``libmujoco`` shared library that the :mod:`mujoco` bindings themselves load."""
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
    """The address of ``mj_step`` in the ``libmujoco`` the bindings use, for compiled plants."""
    return int(ctypes.cast(mujoco_library().mj_step, ctypes.c_void_p).value)


@dataclass
class MujocoModel:
    """A compiled MuJoCo model and one data instance, with the indices the plant adapters need."""

    xml: str
    model: object = field(repr=False)
    data: object = field(repr=False)
    info: dict = field(default_factory=dict)

    @classmethod
    def from_xml(cls, xml: str, **info) -> MujocoModel:
        mujoco = load_mujoco()
        model = mujoco.MjModel.from_xml_string(xml)
        return cls(xml=xml, model=model, data=mujoco.MjData(model), info=dict(info))

    @property
    def model_address(self) -> int:
        return int(self.model._address)

    @property
    def data_address(self) -> int:
        return int(self.data._address)

    def reset(self) -> None:
        load_mujoco().mj_resetData(self.model, self.data)


def mjcf_header(name: str, timestep: float, integrator: str, gravity) -> str:
    """The opening of a rehabkit MJCF model: radians, the step and integrator, gravity, no contacts, a sky."""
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
    """A MuJoCo step in (0, 10 ms]."""
    if not (math.isfinite(timestep) and 0 < timestep <= 0.01):
        raise InvalidParameterError(f"MuJoCo timestep must be in (0, 10 ms], got {timestep!r} s")
    return float(timestep)


def substeps_per_period(model, dt: float) -> int:
    """MuJoCo steps per control period; the period must be a whole number of them."""
    n = dt / model.opt.timestep
    if abs(n - round(n)) > 1e-6 or round(n) < 1:
        raise InvalidParameterError(
            f"the control period {dt * 1e3:g} ms must be a whole number of MuJoCo steps of "
            f"{model.opt.timestep * 1e3:g} ms"
        )
    return int(round(n))
