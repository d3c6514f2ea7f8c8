"""Test-wide settings."""

import os

# Offscreen rendering on machines without a display (EGL works on CPU machines via
# Mesa); must be set before mujoco creates a context.
os.environ.setdefault("MUJOCO_GL", "egl")
