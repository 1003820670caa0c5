"""Adding a task is one file plus one registration row: a tiny example task proves it.

The task below is the one ``docs/adding_a_task.md`` walks through: it puts a button on the floor (its
own scene object, added with ``mujoco.MjSpec``), observes the button's position (its own observation
field), rewards reaching a point just above it, and brings its scripted policy.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Mapping
from typing import Any

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gantry_env
from gantry_env.envs.observation import ObsField, ObsLayout
from gantry_env.envs.robot import ROBOT_OBS
from gantry_env.envs.tasks import TASKS, Task
from gantry_env.envs.tasks.base import FloatArray, goal_distance
from gantry_env.policies import ScriptedPolicy, make_scripted_policy
from gantry_env.registration import ENV_SPECS, register_task

BUTTON_LOW = np.array([-0.8, -0.5])  # [m] floor region of the button (x, y)
BUTTON_HIGH = np.array([0.8, 0.5])
BUTTON_HEIGHT = 0.01  # [m] half height of the button
PRESS_HEIGHT = 0.06  # [m] the goal: the tcp this far above the floor over the button

PRESS_FIELDS = ObsLayout([ObsField("button_pos", 3, -5.0, 5.0, "m", "button position")])


class ScriptedPress(ScriptedPolicy):
    obs = ROBOT_OBS + PRESS_FIELDS  # the env hands the policy its own layout; this is v0's

    def plan(self, obs: dict[str, FloatArray]) -> tuple[FloatArray, float]:
        b = self.obs.get(obs["observation"], "button_pos")
        return np.array([b[0], b[1], PRESS_HEIGHT]), 1.0


class PressButton(Task):
    name = "example_press_button"
    max_episode_steps = 80
    obs_fields = PRESS_FIELDS  # the whole vector, self.obs, is the robot's fields then these
    reward_weights = {"distance": 1.0}
    option_keys = ("button",)
    scripted_policy = ScriptedPress

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(name="button", pos=[0.0, 0.0, BUTTON_HEIGHT])
        body.add_geom(
            name="button",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.03, BUTTON_HEIGHT, 0.0],
            rgba=[0.9, 0.7, 0.1, 1.0],
            contype=0,
            conaffinity=0,
        )
        body.add_site(name="button_top", pos=[0.0, 0.0, BUTTON_HEIGHT])

    def bind(self, sim: Any) -> None:
        super().bind(sim)
        self.body_id = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "button")

    def check_options(self, options: Mapping[str, Any]) -> None:
        self._button(options)

    def _button(self, options: Mapping[str, Any] | None) -> FloatArray | None:
        low, high = np.array([*BUTTON_LOW, BUTTON_HEIGHT]), np.array([*BUTTON_HIGH, BUTTON_HEIGHT])
        return self._option_vector(options, "button", low, high)

    def reset(self, np_random: np.random.Generator, options: Mapping[str, Any] | None) -> None:
        b = self._button(options)
        if b is None:
            b = np.array([*np_random.uniform(BUTTON_LOW, BUTTON_HIGH), BUTTON_HEIGHT])
        self.sim.model.body_pos[self.body_id] = b
        self.goal = np.array([b[0], b[1], PRESS_HEIGHT])
        self.sim.set_target_marker(self.goal)

    def observe(self, obs: FloatArray, p_tcp: FloatArray) -> None:
        obs[self.obs["button_pos"]] = self.sim.model.body_pos[self.body_id]

    def achieved_goal(self, p_tcp: FloatArray) -> FloatArray:
        return p_tcp.copy()

    def step_info(self, obs: FloatArray, achieved: FloatArray) -> dict[str, Any]:
        return {}

    def compute_terms(self, achieved_goal: FloatArray, desired_goal: FloatArray, info: Any) -> dict[str, FloatArray]:
        return {"distance": -self.weights["distance"] * goal_distance(achieved_goal, desired_goal)}


@pytest.fixture(scope="module")
def press_ids() -> Iterator[tuple[str, str]]:
    ids = (
        register_task("ExamplePressButton", PressButton, "sparse"),
        register_task("ExamplePressButtonDense", PressButton, "dense"),
    )
    yield ids
    for i in ids:
        gymnasium.registry.pop(i, None)
        ENV_SPECS.pop(i, None)
    TASKS.pop(PressButton.name, None)


def test_registered_with_the_tasks_limit(press_ids: tuple[str, str]) -> None:
    sparse, dense = press_ids
    assert sparse == "GantryExamplePressButton-v0" and dense == "GantryExamplePressButtonDense-v0"
    assert gymnasium.spec(sparse).max_episode_steps == PressButton.max_episode_steps
    assert gymnasium.spec(dense).kwargs == {"task": PressButton.name, "reward_type": "dense", "version": 0}


@pytest.mark.parametrize("control_type", ["ee", "joints"])
def test_check_env_clean(press_ids: tuple[str, str], control_type: str) -> None:
    for env_id in press_ids:
        env = gymnasium.make(env_id, control_type=control_type)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped, skip_render_check=True)
        env.close()


def test_scene_object_and_observation_field(press_ids: tuple[str, str]) -> None:
    env = gymnasium.make(press_ids[0])
    obs, _ = env.reset(options={"button": [0.3, -0.2, BUTTON_HEIGHT]})
    u = env.unwrapped
    assert mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_GEOM, "button") >= 0  # the task's own object
    assert obs["observation"].shape == (ROBOT_OBS.size + 3,)
    np.testing.assert_array_equal(u.obs_layout.get(obs["observation"], "button_pos"), [0.3, -0.2, BUTTON_HEIGHT])
    np.testing.assert_array_equal(obs["desired_goal"], [0.3, -0.2, PRESS_HEIGHT])
    with pytest.raises(ValueError, match="button"):
        env.reset(options={"button": [3.0, 0.0, BUTTON_HEIGHT]})
    with pytest.raises(ValueError, match="distance_weight"):
        gymnasium.make(press_ids[1], reach_weight=2.0)


@pytest.mark.parametrize("control_type", ["ee", "joints"])
def test_scripted_policy_presses_the_button(press_ids: tuple[str, str], control_type: str) -> None:
    env = gymnasium.make(press_ids[0], control_type=control_type)
    policy = make_scripted_policy(env)
    assert isinstance(policy, ScriptedPress)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        truncated = False
        while not truncated:
            obs, reward, _, truncated, info = env.step(policy(obs))
        assert info["is_success"] == 1.0 and reward == 0.0, (seed, info["distance"])


def test_a_task_may_name_its_control_types() -> None:
    """A task that names a subset of the control types: its ids default to the first, others are refused."""

    class PressWithJoints(PressButton):
        name = "example_press_button_joints"
        control_types = ("joints",)

    eid = register_task("ExamplePressButtonJoints", PressWithJoints, "sparse")
    try:
        assert gantry_env.registration.control_types_of(eid) == ("joints",)
        env = gymnasium.make(eid)
        assert env.unwrapped.control_type == "joints" and env.action_space.shape == (9,)
        env.close()
        with pytest.raises(ValueError, match=r"control_type must be one of \('joints',\) for task"):
            gymnasium.make(eid, control_type="ee")
    finally:
        gymnasium.registry.pop(eid, None)
        ENV_SPECS.pop(eid, None)
        TASKS.pop(PressWithJoints.name, None)
