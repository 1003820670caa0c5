"""The one rule that picks MuJoCo's OpenGL backend: EGL on a headless Linux machine, else the user's choice.

MuJoCo reads ``MUJOCO_GL`` when it is first imported, so :func:`select_gl_backend` runs in
``gantry_env/__init__.py`` before any module of the package imports mujoco. It never overrides a
backend the user chose, nor a display (``DISPLAY`` / ``WAYLAND_DISPLAY``: ``render_mode="human"``
works on a desktop), nor a mujoco that something else has already imported.
"""

from __future__ import annotations

import os
import sys
from collections.abc import MutableMapping

HEADLESS_BACKEND = "egl"


def select_gl_backend(
    environ: MutableMapping[str, str] | None = None,
    platform: str | None = None,
    mujoco_imported: bool | None = None,
) -> str | None:
    """Set ``MUJOCO_GL=egl`` (and ``PYOPENGL_PLATFORM``) where that is the only sensible choice.

    Returns the backend set, or None when the choice was left alone. The arguments default to this
    process (``os.environ``, ``sys.platform``, whether mujoco is in ``sys.modules``).
    """
    env = os.environ if environ is None else environ
    plat = sys.platform if platform is None else platform
    imported = "mujoco" in sys.modules if mujoco_imported is None else mujoco_imported
    if (
        plat.startswith("linux")
        and "MUJOCO_GL" not in env
        and not env.get("DISPLAY")
        and not env.get("WAYLAND_DISPLAY")
        and not imported
    ):
        env["MUJOCO_GL"] = HEADLESS_BACKEND
        env.setdefault("PYOPENGL_PLATFORM", HEADLESS_BACKEND)
        return HEADLESS_BACKEND
    return None
