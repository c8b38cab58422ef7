"""Multibody models (MuJoCo) built from the same parameter objects as the analytic models, and plant adapters.

Importing this package does not import MuJoCo; the submodules that build or
step models do. Modules: :mod:`.engine` (MuJoCo inside compiled loops),
:mod:`.ankle` and :mod:`.biped` (the models and their plants), :mod:`.plants`
(plants by name). docs/multibody.md describes the models and their validation.

Examples
--------
>>> import os
>>> import rehabkit.multibody
>>> "MUJOCO_GL" in os.environ  # MuJoCo's OpenGL backend, EGL unless set, is chosen before MuJoCo loads
True
"""

import os as _os

# MuJoCo picks its OpenGL backend when it is imported: offscreen EGL unless the user chose one
_os.environ.setdefault("MUJOCO_GL", "egl")
