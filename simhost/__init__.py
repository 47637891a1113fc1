"""The simhost process: the shared MuJoCo world (see docs/architecture.md).

Its cameras render offscreen, headless: MuJoCo picks its OpenGL platform when it is first
imported, so the choice (EGL unless MUJOCO_GL says otherwise) is made here, before any simhost
module imports it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
