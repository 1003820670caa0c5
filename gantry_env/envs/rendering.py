"""Offscreen rendering sized to the frame: what software GL (EGL on Mesa, no GPU) can draw quickly.

The scene's own settings (``scene.xml``: a 4096 shadow map, a 1280 x 960 offscreen buffer, MuJoCo's
default 4x multisampling, a reflective floor) are for the docs' pictures. Drawn on a CPU, the shadow
map and the multisampling cost most of a frame, whatever the frame's size. :func:`fit_to_frame`
sizes them to the frame an env renders: the buffer exactly the frame; the shadow map twice the
frame's longer side (a power of two, at most the scene's); multisampling only for pictures (frames of
``PICTURE_FRAME`` pixels a side and more: video frames are seen moving, at 25 per second); and for
small frames (observations, at most ``SMALL_FRAME`` pixels a side) no shadows and no floor
reflection either. None of this touches the physics: only the model's visual settings and the floor
material's reflectance change. ``benchmarks/render_speed.py`` measures the frame times.
"""

from __future__ import annotations

import mujoco

SMALL_FRAME = 128  # [px] frames up to this size a side: observation images, drawn lean
PICTURE_FRAME = 600  # [px] frames from this size a side: pictures, drawn multisampled


def shadow_size(width: int, height: int, scene_size: int) -> int:
    """The shadow map's side [px] for a frame: 0 (none) for a small frame, else twice its longer side
    rounded up to a power of two, at most the scene's."""
    side = max(width, height)
    if side <= SMALL_FRAME:
        return 0
    size = 1
    while size < 2 * side:
        size *= 2
    return min(size, scene_size)


def fit_to_frame(model: mujoco.MjModel, width: int, height: int) -> None:
    """Set ``model``'s offscreen buffer, shadow map, multisampling and reflections for frames of
    ``width`` x ``height`` pixels (in place)."""
    model.vis.global_.offwidth = int(width)
    model.vis.global_.offheight = int(height)
    side = max(width, height)
    model.vis.quality.shadowsize = shadow_size(width, height, int(model.vis.quality.shadowsize))
    if side < PICTURE_FRAME:
        model.vis.quality.offsamples = 0
    if side <= SMALL_FRAME:
        model.mat_reflectance[:] = 0.0
