"""MuJoCo as a plant inside compiled loops.

MuJoCo's Python bindings step a model with ``mujoco.mj_step(model, data)``;
that costs a Python call per tick. The compiled closed loops of rehabkit
(:func:`rehabkit.sim.loop.run_fixed_rate`) instead call the C function
``mj_step`` of the very library the bindings load, through ``ctypes``, with
the addresses of the bindings' own ``mjModel`` and ``mjData``, and read and
write the state through NumPy views of the bindings' arrays (``data.qpos``,
``data.ctrl``, ...). The simulation is the same (a test steps one model both
ways and compares bit for bit); only the Python call per tick is gone.

A :class:`MujocoModel` keeps the model and its data alive for as long as
compiled code holds their addresses.
"""

from __future__ import annotations

import ctypes
import glob
import os
from dataclasses import dataclass, field
from functools import lru_cache

__all__ = ["MujocoModel", "mujoco_library", "load_mujoco"]


def load_mujoco():
    """Import :mod:`mujoco` or explain how to get it (offscreen rendering through EGL unless MUJOCO_GL says)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        from rehabkit.errors import InvalidParameterError

        raise InvalidParameterError(
            "the multibody plant needs MuJoCo: pip install mujoco (or pip install 'rehabkit[mujoco]')"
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
