"""Camera observations: images of the env's cameras in the Dict observation, for pixel policies.

``gym.make(id, obs_cameras=("follow", "overview"), obs_image_size=(84, 84), obs_depth=False)`` adds,
for each camera, ``image_<camera>``: ``Box(0, 255, (height, width, 3), uint8)`` (and with ``obs_depth``
``depth_<camera>``: ``Box(0, inf, (height, width, 1), float32)``, metres from the camera) to the
observation, rendered after each reset and step from the state the other keys describe. The images
are drawn lean (no shadows, reflections, skybox or multisampling, by the renderer's own scene flags:
the model's settings, and the env's ``render()``, are untouched), about a few milliseconds a frame on
software GL (``benchmarks/render_speed.py``). Observation noise (domain randomisation) applies to
``observation`` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from gantry_env.errors import GantryValueError

DEFAULT_IMAGE_SIZE = (84, 84)  # (width, height) [px]
MAX_DEPTH = 100.0  # [m] the depth images' upper bound (the far plane is nearer)
_LEAN_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX)


def check_cameras(
    model: mujoco.MjModel, cameras: Any, size: Any, depth: Any
) -> tuple[tuple[str, ...], tuple[int, int]]:
    """The cameras (names of the model's) and (width, height) checked; a GantryValueError names the valid ones."""
    names = tuple(model.camera(i).name for i in range(model.ncam))
    if isinstance(cameras, str) or not isinstance(cameras, Sequence):
        raise GantryValueError(f"obs_cameras must be a sequence of camera names of {list(names)}; got {cameras!r}")
    unknown = [c for c in cameras if c not in names]
    if unknown or len(set(cameras)) != len(cameras):
        raise GantryValueError(f"obs_cameras must be distinct camera names of {list(names)}; got {list(cameras)!r}")
    try:
        w, h = (int(v) for v in size)
        ok = all(float(v) == int(v) for v in size)
    except (TypeError, ValueError):
        w, h, ok = 0, 0, False
    if not ok or not (1 <= w <= 1024 and 1 <= h <= 1024):
        raise GantryValueError(f"obs_image_size must be (width, height), 1-1024 pixels each; got {size!r}")
    if not isinstance(depth, bool):
        raise GantryValueError(f"obs_depth must be True or False; got {depth!r}")
    return tuple(cameras), (w, h)


def image_spaces(cameras: Sequence[str], size: tuple[int, int], depth: bool) -> dict[str, spaces.Box]:
    """The observation keys of the camera images and their spaces."""
    w, h = size
    out: dict[str, spaces.Box] = {}
    for cam in cameras:
        out[f"image_{cam}"] = spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8)
        if depth:
            out[f"depth_{cam}"] = spaces.Box(0.0, MAX_DEPTH, shape=(h, w, 1), dtype=np.float32)
    return out


class CameraObserver:
    """Renders the camera images of one model/data pair (its own renderer and GL context)."""

    def __init__(self, model: mujoco.MjModel, cameras: Sequence[str], size: tuple[int, int], depth: bool) -> None:
        self.cameras = tuple(cameras)
        self.depth = depth
        w, h = size
        g = model.vis.global_
        g.offwidth, g.offheight = max(int(g.offwidth), w), max(int(g.offheight), h)  # never smaller than a frame
        samples = int(model.vis.quality.offsamples)
        model.vis.quality.offsamples = 0  # this renderer's context: no multisampling
        try:
            self.renderer = mujoco.Renderer(model, h, w)
        finally:
            model.vis.quality.offsamples = samples
        for flag in _LEAN_OFF:  # the scene's flags stay as set across update_scene
            self.renderer.scene.flags[flag] = 0

    def observe(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        r = self.renderer
        for cam in self.cameras:
            r.update_scene(data, cam)
            out[f"image_{cam}"] = r.render().copy()
            if self.depth:  # the same scene, drawn again as depth
                r.enable_depth_rendering()
                out[f"depth_{cam}"] = np.minimum(r.render(), MAX_DEPTH).astype(np.float32)[..., None]
                r.disable_depth_rendering()
        return out

    def close(self) -> None:
        self.renderer.close()
