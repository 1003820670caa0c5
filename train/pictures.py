"""Rendered pictures of the gantry and of each task (PNG), for the docs and `make demo`.

``python -m train.pictures --out DIR``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import gantry_env  # noqa: F401  (registers the ids; headless GL backend before mujoco is imported)
from gantry_env.fileio import atomic_path
from gantry_env.policies import make_scripted_policy
from gantry_env.registration import older_versions


def _save_png(img: np.ndarray, path: Path) -> Path:
    import imageio.v3 as iio

    with atomic_path(path) as tmp:
        iio.imwrite(tmp, img)
    return path


def closeup(
    env: gym.Env, width: int, height: int, distance: float = 0.6, azimuth: float = 125.0, elevation: float = -18.0
) -> np.ndarray:
    """A free camera looking at the tcp of a gantry env (unwrapped)."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.lookat[:] = env.data.site("tcp").xpos
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    with mujoco.Renderer(env.model, height, width) as r:
        r.update_scene(env.data, cam)
        return r.render()


def render_pictures(out: Path, width: int = 800, height: int = 600) -> list[Path]:
    """The whole gantry (overview camera), a close-up of the gripper, and a mid-episode frame per task
    (the docs' pictures: v0's gripper, v1's box at a yaw)."""
    out.mkdir(parents=True, exist_ok=True)
    with older_versions():
        return _render(out, width, height)


def _render(out: Path, width: int, height: int) -> list[Path]:
    paths = []
    env = gym.make("GantryPickAndPlace-v0", render_mode="rgb_array", width=width, height=height)
    obs, _ = env.reset(seed=3)
    paths.append(_save_png(env.render(), out / "gantry.png"))
    policy = make_scripted_policy(env)
    for _ in range(30):
        obs, *_ = env.step(policy(obs))
    paths.append(_save_png(env.render(), out / "pick_and_place.png"))
    paths.append(_save_png(closeup(env.unwrapped, width, height), out / "gripper.png"))
    env.close()
    reach = gym.make("GantryReach-v0", render_mode="rgb_array", width=width, height=height)
    obs, _ = reach.reset(seed=1)
    policy = make_scripted_policy(reach)
    for _ in range(8):
        obs, *_ = reach.step(policy(obs))
    paths.append(_save_png(reach.render(), out / "reach.png"))
    reach.close()
    paths.append(_save_png(v1_grasp(width, height), out / "v1_grasp.png"))
    return paths


def v1_grasp(width: int, height: int, yaw: float = 0.6) -> np.ndarray:
    """v1: a box at ``yaw`` [rad] and the gripper turned to it, at the moment the pads close on it."""
    env = gym.make("GantryPickAndPlace-v1", width=width, height=height)  # the close-up renders at this size
    obs, _ = env.reset(seed=5, options={"object": [0.3, -0.2, 0.0225], "object_yaw": yaw, "goal": [-0.4, 0.3, 0.1]})
    policy = make_scripted_policy(env)
    for _ in range(env.spec.max_episode_steps):
        obs, _, _, _, info = env.step(policy(obs))
        if info["grasped"]:
            break
    img = closeup(env.unwrapped, width, height, distance=0.35, azimuth=150.0, elevation=-40.0)
    env.close()
    return img


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("outputs/pictures"))
    args = ap.parse_args(argv)
    for p in render_pictures(args.out):
        print(p)


if __name__ == "__main__":
    main()
