"""On a machine without a display, `import gantry_env` picks EGL so rgb_array rendering just works."""

from __future__ import annotations

import os
import subprocess
import sys

CODE = """
import os, gymnasium as gym, gantry_env
assert os.environ["MUJOCO_GL"] == "egl", os.environ.get("MUJOCO_GL")
env = gym.make("GantryReach-v0", render_mode="rgb_array", width=64, height=48)
env.reset(seed=0)
img = env.render()
assert img.shape == (48, 64, 3) and img.std() > 0, (img.shape, img.std())
print("ok")
"""


def _run(extra_env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    }
    env.update(extra_env)
    return subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True, timeout=120)


def test_headless_import_selects_egl_and_renders() -> None:
    r = _run({})
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-2000:]


def test_an_explicit_backend_is_respected() -> None:
    r = _run({"MUJOCO_GL": "osmesa-not-a-backend"})
    assert r.returncode != 0  # the user's (bad) choice was kept, not overridden with egl
    assert "MUJOCO_GL" in r.stderr or "osmesa-not-a-backend" in r.stderr
