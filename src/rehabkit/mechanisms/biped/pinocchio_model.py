"""The biped as a Pinocchio model: the dynamics oracle of the tests and the benchmark baseline.

The chain is the DH chain of :mod:`.kinematics` written as Pinocchio joints:
the world frame is the base frame {0} (x0 lateral, y0 forward, z0 up); each
hip joint is a revolute joint about x0 placed at (+-L, 0, 0); the knee and the
ankle are revolute joints about x, placed ``l1`` and ``l2`` below their parent
joint along -z (the legs hang along -z0 at q = 0). A rotation about +x0
swings -z0 towards +y0, the sign convention of the thesis. Each link's centre
of mass is ``l_ci`` below its joint; its inertia about the centre of mass is
``diag(I_i, I_i, I_i)`` (only the x component, about the joint axes, enters a
planar chain). Gravity is ``(0, 0, -g)``. Configuration and velocity vectors
have the order of the joint vector ``[right hip, knee, ankle, left hip, knee,
ankle]``.

Pinocchio (PyPI package ``pin``) is only needed to call this module.

Examples
--------
>>> import numpy as np
>>> import pinocchio as pin
>>> from rehabkit.mechanisms.biped import load_biped
>>> from rehabkit.mechanisms.biped.dynamics import gravity_vector
>>> from rehabkit.mechanisms.biped.pinocchio_model import build_pinocchio_model
>>> model = load_biped()
>>> pm = build_pinocchio_model(model)
>>> q = np.radians([30, -60, 20, -15, -90, -25])
>>> bool(np.allclose(pin.computeGeneralizedGravity(pm, pm.createData(), q), gravity_vector(model, q)))
True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rehabkit.mechanisms.biped.model import BipedModel

__all__ = ["build_pinocchio_model"]


def build_pinocchio_model(model: BipedModel) -> Any:
    """A ``pinocchio.Model`` of both legs whose ``q`` and ``v`` match ours joint for joint.

    Parameters
    ----------
    model : BipedModel
        The biped.

    Returns
    -------
    pinocchio.Model
        Six revolute joints named ``"right hip"`` .. ``"left ankle"``.

    Raises
    ------
    ImportError
        Pinocchio is not installed.

    Examples
    --------
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> pm = build_pinocchio_model(load_biped())
    >>> pm.nq, pm.nv, list(pm.names)[1:4]
    (6, 6, ['right hip', 'right knee', 'right ankle'])
    """
    try:
        import pinocchio as pin
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("build_pinocchio_model needs Pinocchio: pip install pin") from exc
    pm = pin.Model()
    pm.name = f"biped {model.name}"
    for side, sign, leg in (("right", 1.0, model.right), ("left", -1.0, model.left)):
        parent = 0
        placement = pin.SE3(np.eye(3), np.array([sign * model.hip_half_width, 0.0, 0.0]))
        for joint, seg in zip(("hip", "knee", "ankle"), leg.segments):
            parent = pm.addJoint(parent, pin.JointModelRX(), placement, f"{side} {joint}")
            inertia = pin.Inertia(seg.mass, np.array([0.0, 0.0, -seg.com]), np.diag([seg.inertia] * 3))
            pm.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
            placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -seg.length]))
    pm.gravity.linear = np.array([0.0, 0.0, -model.gravity])
    return pm
