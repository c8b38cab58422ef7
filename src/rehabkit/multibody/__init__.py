"""Multibody models (MuJoCo) built from the same parameter objects as the analytic models, and plant adapters.

Importing this package does not import MuJoCo; the submodules that build or
step models do.
"""

import os as _os

# MuJoCo picks its OpenGL backend when it is imported: offscreen EGL unless the user chose one
_os.environ.setdefault("MUJOCO_GL", "egl")
