"""Camera observations: images in the Dict observation, checked, batched by the vector env, trainable by SB3."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gantry_env  # noqa: F401  (registers the ids; headless GL)
from gantry_env.errors import GantryValueError

ID = "GantryPickAndPlace-v2"


def test_images_are_in_the_observation_and_its_space() -> None:
    env = gymnasium.make(ID, obs_cameras=("follow", "overview"), obs_image_size=(64, 48), obs_depth=True)
    obs, _ = env.reset(seed=0)
    assert obs["image_follow"].shape == (48, 64, 3) and obs["image_follow"].dtype == np.uint8
    assert obs["depth_overview"].shape == (48, 64, 1) and obs["depth_overview"].dtype == np.float32
    assert obs in env.observation_space
    first = obs["image_follow"].copy()
    a = np.zeros(env.action_space.shape)
    a[0] = 1.0  # the gantry travels: the riding camera's view of the floor changes
    for _ in range(10):
        obs, *_ = env.step(a)
    assert obs in env.observation_space
    assert np.abs(obs["image_follow"].astype(int) - first).mean() > 1.0
    depth = obs["depth_overview"]
    assert 0.3 < float(depth.min()) < float(depth.max()) <= 100.0  # metres from the camera


def test_check_env_is_clean_with_images() -> None:
    env = gymnasium.make(ID, obs_cameras=("follow",))
    check_env(env.unwrapped, skip_render_check=True)


def test_without_cameras_the_observation_is_unchanged() -> None:
    env = gymnasium.make(ID)
    assert set(env.observation_space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert env.unwrapped.camera_observer is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"obs_cameras": ("nowhere",)}, "camera names of"),
        ({"obs_cameras": "follow"}, "sequence of camera names"),
        ({"obs_cameras": ("follow", "follow")}, "distinct"),
        ({"obs_cameras": ("follow",), "obs_image_size": (0, 84)}, "obs_image_size"),
        ({"obs_cameras": ("follow",), "obs_image_size": (84.5, 84)}, "obs_image_size"),
        ({"obs_cameras": ("follow",), "obs_depth": "yes"}, "obs_depth"),
    ],
)
def test_bad_camera_arguments_are_reported(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(GantryValueError, match=message):
        gymnasium.make(ID, **kwargs)


def test_vector_env_batches_the_images_as_the_single_env_gives_them() -> None:
    kw = {"obs_cameras": ("follow",), "obs_image_size": (32, 32)}
    venv = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=3)
    assert obs["image_follow"].shape == (2, 32, 32, 3) and obs["image_follow"].dtype == np.uint8
    single = gymnasium.make(ID, **kw)
    o1, _ = single.reset(seed=4)  # world 1 is seeded seed + 1
    np.testing.assert_array_equal(obs["image_follow"][1], o1["image_follow"])
    rng = np.random.default_rng(0)
    for _ in range(3):
        a = rng.uniform(-1, 1, venv.action_space.shape)
        obs, *_ = venv.step(a)
        o1, *_ = single.step(a[1])
    np.testing.assert_array_equal(obs["image_follow"][1], o1["image_follow"])
    venv.close()


def test_sb3_multi_input_policy_trains_on_images() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from gantry_env.sb3 import GantrySB3VecEnv

    venv = VecMonitor(GantrySB3VecEnv("GantryPickAndPlaceDense-v2", num_envs=2, obs_cameras=("follow",)))
    model = PPO("MultiInputPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, device="cpu", seed=0)
    assert "image_follow" in model.policy.features_extractor.extractors  # a CNN on the image
    before = [p.detach().clone() for p in model.policy.features_extractor.parameters()]
    model.learn(64)
    after = list(model.policy.features_extractor.parameters())
    assert any(not np.allclose(b.numpy(), a.detach().numpy()) for b, a in zip(before, after, strict=True))
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (2, 5)
    venv.close()
