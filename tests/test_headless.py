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


def test_the_rule() -> None:
    """EGL only on a display-less Linux machine where nobody chose a backend (pure function, no import)."""
    from gantry_env.rendering import select_gl_backend

    env: dict[str, str] = {}
    assert select_gl_backend(env, platform="linux", mujoco_imported=False) == "egl" and env["MUJOCO_GL"] == "egl"
    for given in ({"DISPLAY": ":0"}, {"WAYLAND_DISPLAY": "wayland-0"}, {"MUJOCO_GL": "glfw"}):
        env = dict(given)
        assert select_gl_backend(env, platform="linux", mujoco_imported=False) is None and env == given
    for platform, imported in (("darwin", False), ("linux", True)):  # another OS; too late (mujoco read it)
        env = {}
        assert select_gl_backend(env, platform=platform, mujoco_imported=imported) is None and env == {}


def test_no_module_overrides_a_display() -> None:
    """With a display, importing the package and its evaluation code leaves MUJOCO_GL unset (``human`` works)."""
    code = (
        "import os, gantry_env, gantry_env.evaluation, gantry_env.policies, gantry_env.report.validation\n"
        "print(os.environ.get('MUJOCO_GL'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["DISPLAY"] = ":99"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "None"
