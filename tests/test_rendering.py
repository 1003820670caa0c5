"""Frames sized for software GL: the env's buffer, shadows and multisampling follow its frame size."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import gantry_env  # noqa: F401  (registers the ids; headless GL)
from gantry_env.envs.rendering import PICTURE_FRAME, SMALL_FRAME, shadow_size
from gantry_env.envs.scene import scene_spec


@pytest.mark.parametrize(("size", "shadow"), [((84, 84), 0), ((480, 480), 1024), ((800, 600), 2048), ((64, 200), 512)])
def test_shadow_map_is_sized_to_the_frame(size: tuple[int, int], shadow: int) -> None:
    assert shadow_size(*size, scene_size=4096) == shadow
    assert shadow_size(3000, 3000, scene_size=4096) == 4096  # never more than the scene's


@pytest.mark.parametrize(("width", "height"), [(84, 84), (480, 480), (800, 600)])
def test_env_model_is_fitted_to_its_frame_and_renders_it(width: int, height: int) -> None:
    env = gymnasium.make("GantryPickAndPlace-v2", render_mode="rgb_array", width=width, height=height)
    env.reset(seed=0)
    frame = env.render()
    m = env.unwrapped.model
    assert frame.shape == (height, width, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a picture, not a blank buffer
    assert (m.vis.global_.offwidth, m.vis.global_.offheight) == (width, height)
    side = max(width, height)
    assert m.vis.quality.shadowsize == shadow_size(width, height, 4096)
    assert (m.vis.quality.offsamples == 0) == (side < PICTURE_FRAME)
    full = scene_spec(env.unwrapped.task, env.unwrapped.fullpath).compile()
    reflect = m.mat_reflectance
    np.testing.assert_array_equal(reflect, 0.0 if side <= SMALL_FRAME else full.mat_reflectance)


def test_render_settings_leave_the_physics_alone() -> None:
    """The same seeded steps with and without rendering, at any frame size."""
    trajectories = []
    for kwargs in ({}, {"render_mode": "rgb_array", "width": 84, "height": 84}):
        env = gymnasium.make("GantryPickAndPlace-v2", **kwargs)
        obs, _ = env.reset(seed=5)
        rng = np.random.default_rng(0)
        for _ in range(20):
            obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            if kwargs:
                env.render()
        trajectories.append(obs["observation"])
    np.testing.assert_array_equal(*trajectories)
