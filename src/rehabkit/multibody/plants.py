"""Plants by name, for the edges (command line, console): ``"model"`` (rehabkit's equations) or ``"mujoco"``.

The mechanisms take a plant object (a factory of the loop's plant component); this maps the names
users type to those objects. Building a MuJoCo plant imports MuJoCo; naming one does not.

Examples
--------
>>> from rehabkit.multibody.plants import PLANT_NAMES, biped_plant
>>> PLANT_NAMES, type(biped_plant("mujoco")).__name__
(('model', 'mujoco'), 'MujocoBipedPlant')
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError

if TYPE_CHECKING:  # the mechanisms a name resolves to are imported when it is resolved
    from rehabkit.mechanisms.ankle.closed_loop import AnklePlant
    from rehabkit.mechanisms.biped.simulation import BipedPlant

_ankle_plant = lazy_import("rehabkit.mechanisms.ankle.plant")
_ankle_mujoco = lazy_import("rehabkit.multibody.ankle")
_biped = lazy_import("rehabkit.mechanisms.biped.simulation")
_biped_mujoco = lazy_import("rehabkit.multibody.biped")

__all__ = ["PLANT_NAMES", "ankle_plant", "biped_plant", "check_plant_name"]

#: The plants a user can name.
PLANT_NAMES = ("model", "mujoco")


def check_plant_name(name: str) -> str:
    """``name`` if it is one of :data:`PLANT_NAMES`, else one clear error.

    Parameters
    ----------
    name : str
        ``"model"`` or ``"mujoco"`` (exactly).

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    InvalidParameterError
        Any other name.

    Examples
    --------
    >>> check_plant_name("mujoco")
    'mujoco'
    >>> check_plant_name("adams")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: plant must be 'model' or 'mujoco', got 'adams'
    """
    if name not in PLANT_NAMES:
        raise InvalidParameterError(f"plant must be 'model' or 'mujoco', got {name!r}")
    return name


def ankle_plant(name: str) -> AnklePlant:
    """The ankle robot's plant called ``name``: its analytic model or the MuJoCo multibody model.

    Parameters
    ----------
    name : str
        ``"model"`` or ``"mujoco"``.

    Returns
    -------
    AnklePlant
        :class:`rehabkit.mechanisms.ankle.plant.ModelPlant` or :class:`rehabkit.multibody.ankle.MujocoPlant`.

    Raises
    ------
    InvalidParameterError
        An unknown name.

    Examples
    --------
    >>> ankle_plant("model").name, ankle_plant("mujoco").name
    ('model', 'mujoco')
    """
    return _ankle_plant.ModelPlant() if check_plant_name(name) == "model" else _ankle_mujoco.MujocoPlant()


def biped_plant(name: str) -> BipedPlant:
    """The biped's plant called ``name``: the equations model or the MuJoCo model of the legs.

    Parameters
    ----------
    name : str
        ``"model"`` or ``"mujoco"``.

    Returns
    -------
    BipedPlant
        :class:`rehabkit.mechanisms.biped.simulation.ModelPlant` or
        :class:`rehabkit.multibody.biped.MujocoBipedPlant`.

    Raises
    ------
    InvalidParameterError
        An unknown name.

    Examples
    --------
    >>> biped_plant("model").name, biped_plant("mujoco").name
    ('model', 'mujoco')
    """
    return _biped.ModelPlant() if check_plant_name(name) == "model" else _biped_mujoco.MujocoBipedPlant()
