"""Frame times of the env's own render path against the scene's full settings, side by side in one run.

    .venv/bin/python -m benchmarks.render_speed            # a table; writes outputs/benchmarks/render_speed.json
    .venv/bin/python -m benchmarks.render_speed --out benchmarks/results/render_speed.json   # the committed one
    .venv/bin/python -m benchmarks.render_speed --frames 5 --out /tmp/r.json   # quick

For each frame size (84 x 84 observations, 480 x 480 videos, 800 x 600 pictures) and camera: the
median time of ``env.render()`` (``render_mode="rgb_array"``: the buffer, shadows and multisampling
sized to the frame, ``gantry_env.envs.rendering``) and of ``mujoco.Renderer`` on the same model
compiled with the scene's own settings (a 4096 shadow map, the 1280 x 960 buffer, 4x multisampling:
what every frame cost before), the same states, the same camera, one after the other. Then the cost
of camera observations: the median ``env.step()`` time without images and with ``obs_cameras``
(84 x 84, one camera and two, with and without depth). Headless: ``MUJOCO_GL=egl`` (software GL where
there is no GPU).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

import numpy as np

from benchmarks import default_out

SIZES = ((84, 84), (480, 480), (800, 600))
CAMERAS = ("follow", "overview")
ENV_ID = "GantryPickAndPlace-v2"


def measure(width: int, height: int, camera: str, frames: int, seed: int) -> dict[str, Any]:
    import gymnasium
    import mujoco

    from gantry_env.envs.scene import scene_spec

    env = gymnasium.make(ENV_ID, render_mode="rgb_array", width=width, height=height, camera_name=camera)
    u = env.unwrapped
    full = scene_spec(u.task, u.fullpath).compile()  # the scene's own visual settings
    full_data = mujoco.MjData(full)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env.render()  # the context is made at the first frame
    lean, rich = [], []
    with mujoco.Renderer(full, height, width) as r:
        for _ in range(frames):
            env.step(rng.uniform(-1.0, 1.0, env.action_space.shape))
            t = time.perf_counter()
            env.render()
            lean.append(time.perf_counter() - t)
            full_data.qpos[:], full_data.qvel[:] = u.data.qpos, u.data.qvel
            mujoco.mj_forward(full, full_data)
            t = time.perf_counter()
            r.update_scene(full_data, camera)
            r.render()
            rich.append(time.perf_counter() - t)
    env.close()
    q = u.model.vis.quality
    return {
        "width": width,
        "height": height,
        "camera": camera,
        "frames": frames,
        "env_render_ms": 1e3 * float(np.median(lean)),
        "scene_settings_ms": 1e3 * float(np.median(rich)),
        "env_settings": {"shadowsize": int(q.shadowsize), "offsamples": int(q.offsamples)},
        "scene_settings": {
            "shadowsize": int(full.vis.quality.shadowsize),
            "offsamples": int(full.vis.quality.offsamples),
            "offwidth": int(full.vis.global_.offwidth),
            "offheight": int(full.vis.global_.offheight),
        },
    }


STEP_CASES: tuple[dict[str, Any], ...] = (
    {},
    {"obs_cameras": ("follow",)},
    {"obs_cameras": ("follow", "overview")},
    {"obs_cameras": ("follow",), "obs_depth": True},
)


def step_cost(kwargs: dict[str, Any], steps: int, seed: int) -> dict[str, Any]:
    """Median ``env.step()`` time [ms] of ``ENV_ID`` with these camera-observation arguments."""
    import gymnasium

    env = gymnasium.make(ENV_ID, **kwargs)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    times = []
    for _ in range(steps):
        a = rng.uniform(-1.0, 1.0, env.action_space.shape)
        t = time.perf_counter()
        env.step(a)
        times.append(time.perf_counter() - t)
    env.close()
    return {"env_kwargs": {k: list(v) if isinstance(v, tuple) else v for k, v in kwargs.items()},
            "step_ms": 1e3 * float(np.median(times))}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    p = argparse.ArgumentParser(prog="python -m benchmarks.render_speed", description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(default_out("render_speed")), help="result file (default: %(default)s)")
    args = p.parse_args(argv)
    if args.frames < 1:
        p.error(f"--frames must be a positive integer; got {args.frames}")
    from benchmarks.machine import command_line, machine_label
    from gantry_env.fileio import write_json_atomic

    rows = [measure(w, h, cam, args.frames, args.seed) for w, h in SIZES for cam in CAMERAS]
    steps = [step_cost(kw, 5 * args.frames, args.seed) for kw in STEP_CASES]
    result = {
        "machine": machine_label(),
        "command": command_line("benchmarks.render_speed", argv),
        "env_id": ENV_ID,
        "gl": os.environ.get("MUJOCO_GL", ""),
        "rows": rows,
        "camera_observations": steps,
    }
    write_json_atomic(args.out, result)
    print(f"{'frame':>9s} {'camera':9s} {'env.render() ms':>16s} {'scene settings ms':>18s}")
    for r in rows:
        size = f"{r['width']}x{r['height']}"
        print(f"{size:>9s} {r['camera']:9s} {r['env_render_ms']:16.1f} {r['scene_settings_ms']:18.1f}")
    for c in steps:
        print(f"step {c['step_ms']:6.2f} ms  {c['env_kwargs'] or 'no images'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
