"""Test-wide settings."""

import os

# MuJoCo chooses its OpenGL backend at import: headless test machines render offscreen through EGL
os.environ.setdefault("MUJOCO_GL", "egl")
