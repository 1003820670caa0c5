"""Adding a task is one file plus its registration rows, proved twice.

1. ``docs/adding_a_task.md``'s own example, built from the page (its Python block, and its rows of
   ``ENV_TABLE`` registered as written): registered with its limit, gymnasium's ``check_env`` clean,
   its scene object and observation field, bad options refused, its scripted policy succeeding, and
   the generic tests of ``tests/test_envs.py`` on its ids.
2. ``gantry_env/envs/tasks/reach.py`` copied to a new task under a new name, plus its one row in
   ``ENV_TABLE``, with no other edit, in a copy of the tree: once its fingerprints are generated
   (``python -m tests.test_fingerprints --add``), the tests of every file that iterates over the ids
   pass there on the new ids.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
import types
import warnings
from collections.abc import Iterator
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gantry_env
from gantry_env.envs.robot import ROBOT_OBS
from gantry_env.envs.tasks import TASKS
from gantry_env.policies import make_scripted_policy
from gantry_env.registration import ENV_SPECS, control_types_of, register_task
from tests import test_envs as generic

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "adding_a_task.md"
DOC_MODULE = "gantry_env.envs.tasks.press_button"  # where the guide puts the file


def guide_blocks() -> list[str]:
    """The Python blocks of the guide, in order."""
    return re.findall(r"```python\n(.*?)```", GUIDE.read_text(), re.S)


def guide_rows() -> list[tuple[str, str, str, tuple[int, ...]]]:
    """The ``ENV_TABLE`` rows the guide shows (its last Python block, ``...`` for the existing rows)."""
    tree = ast.parse(guide_blocks()[-1])
    rows = tree.body[0].value.elts[1:]  # type: ignore[attr-defined]
    return [ast.literal_eval(r) for r in rows]


@pytest.fixture(scope="module")
def guide() -> Iterator[tuple[types.ModuleType, list[str]]]:
    """The guide's task file as the module it names, and the ids of its rows, registered."""
    module = types.ModuleType(DOC_MODULE)
    sys.modules[DOC_MODULE] = module
    exec(compile(guide_blocks()[0], str(GUIDE), "exec"), module.__dict__)
    ids = [register_task(stem, task, reward, v) for stem, task, reward, versions in guide_rows() for v in versions]
    yield module, ids
    for i in ids:
        gymnasium.registry.pop(i, None)
        ENV_SPECS.pop(i, None)
    TASKS.pop(module.PressButton.name, None)
    sys.modules.pop(DOC_MODULE, None)


def test_the_guides_rows_register_its_ids(guide: tuple[types.ModuleType, list[str]]) -> None:
    module, ids = guide
    assert ids == [f"GantryPressButton{d}-v{v}" for d in ("", "Dense") for v in (0, 1, 2)]
    for eid in ids:
        assert gymnasium.spec(eid).max_episode_steps == module.PressButton.max_episode_steps == 80
    assert gymnasium.spec(ids[3]).kwargs == {"task": "press_button", "reward_type": "dense", "version": 0}


def test_check_env_clean(guide: tuple[types.ModuleType, list[str]]) -> None:
    for env_id in guide[1]:
        for control_type in control_types_of(env_id):
            env = gymnasium.make(env_id, control_type=control_type)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                check_env(env.unwrapped, skip_render_check=True)
            env.close()


def test_scene_object_and_observation_field(guide: tuple[types.ModuleType, list[str]]) -> None:
    module, ids = guide
    env = gymnasium.make(ids[0])
    obs, _ = env.reset(options={"button": [0.3, -0.2, 0.01]})
    u = env.unwrapped
    assert mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_GEOM, "button") >= 0  # the task's own object
    assert obs["observation"].shape == (ROBOT_OBS.size + 3,)
    np.testing.assert_array_equal(u.obs_layout.get(obs["observation"], "button_pos"), [0.3, -0.2, 0.01])
    np.testing.assert_array_equal(obs["desired_goal"], [0.3, -0.2, module.PRESS_HEIGHT])
    with pytest.raises(ValueError, match="button"):
        env.reset(options={"button": [3.0, 0.0, 0.01]})
    with pytest.raises(ValueError, match="distance_weight"):
        gymnasium.make(ids[3], reach_weight=2.0)


def test_scripted_policy_presses_the_button(guide: tuple[types.ModuleType, list[str]]) -> None:
    module, ids = guide
    for env_id in (ids[0], ids[2]):  # v0 and v2
        for control_type in control_types_of(env_id):
            env = gymnasium.make(env_id, control_type=control_type)
            policy = make_scripted_policy(env)
            assert isinstance(policy, module.ScriptedPress)
            for seed in range(2):
                obs, info = env.reset(seed=seed)
                truncated = False
                while not truncated:
                    obs, reward, _, truncated, info = env.step(policy(obs))
                assert info["is_success"] == 1.0 and reward == 0.0, (env_id, control_type, seed, info["distance"])


#: the generic tests of tests/test_envs.py that take (env_id, control_type), and those that take env_id
GENERIC_CASES = (
    "test_spaces",
    "test_reset_options_set_exactly",
    "test_compute_reward_batched_equals_per_sample",
    "test_non_finite_and_misshapen_actions_raise_and_leave_state",
)
GENERIC_IDS = ("test_reset_invalid_options_raise_and_leave_state", "test_render_rgb_array")


def test_the_generic_tests_on_the_guides_ids(guide: tuple[types.ModuleType, list[str]]) -> None:
    for env_id in guide[1]:
        for control_type in control_types_of(env_id):
            for name in GENERIC_CASES:
                getattr(generic, name)(env_id, control_type)
        for name in GENERIC_IDS:
            getattr(generic, name)(env_id)
        if env_id in ("GantryPressButton-v0", "GantryPressButton-v2"):
            generic.test_sparse_reward_and_success(env_id)
            generic.test_success_threshold_boundary(env_id, 0.02)
        if "Dense" in env_id:
            generic.test_dense_reward_is_sum_of_terms(env_id, control_types_of(env_id)[0])


def test_a_task_may_name_its_control_types(guide: tuple[types.ModuleType, list[str]]) -> None:
    """A task that names a subset of the control types: its ids default to the first, others are refused."""

    class PressWithJoints(guide[0].PressButton):  # type: ignore[name-defined,misc]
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


# --------------------------------------------------------------------------------------------------
# reach.py copied under a new name: one file and one row, nothing else
# --------------------------------------------------------------------------------------------------
COPIED = ("gantry_env", "assets", "tests", "train", "pyproject.toml")
#: the test files that run over every registered id
GENERIC_FILES = (
    "tests/test_envs.py",
    "tests/test_spaces.py",
    "tests/test_vector.py",
    "tests/test_fingerprints.py",
    "tests/test_scripted.py",
    "tests/test_env_fuzz.py",
    "tests/test_sb3_vec.py",
    "tests/test_rewards.py",
)
NEW_ROWS = (
    '    ("ReachCopy", "gantry_env.envs.tasks.reach_copy:ReachCopy", "sparse", (0, 1, 2)),\n'
    '    ("ReachCopyDense", "gantry_env.envs.tasks.reach_copy:ReachCopy", "dense", (0, 1, 2)),\n'
)


def copy_reach(tree: Path) -> None:
    """In ``tree`` (a copy of the repository): ``tasks/reach_copy.py`` from ``reach.py`` under new names,
    and its rows at the end of ``ENV_TABLE``."""
    tasks = tree / "gantry_env" / "envs" / "tasks"
    text = (tasks / "reach.py").read_text()
    text = re.sub(r"\b(Scripted)?Reach\b", lambda m: f"{m.group(0)}Copy", text)
    text = text.replace('name = "reach"', 'name = "reach_copy"', 1)
    assert "class ReachCopy(Task)" in text and 'name = "reach_copy"' in text
    (tasks / "reach_copy.py").write_text(text)
    reg = tree / "gantry_env" / "registration.py"
    source = reg.read_text()
    head, table = source.split("ENV_TABLE: ", 1)
    end = table.index("\n)\n") + 1
    reg.write_text(head + "ENV_TABLE: " + table[:end] + NEW_ROWS + table[end:])


def test_a_copy_of_reach_is_one_file_and_one_row(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, tree / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(src, tree / name)
    copy_reach(tree)
    new_ids = [f"GantryReachCopy{d}-v{v}" for v in (0, 1, 2) for d in ("", "Dense")]
    check = "import gantry_env; print(sorted(i for i in gantry_env.ENV_IDS if 'Copy' in i))"
    env = {"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", check], cwd=tree, env=env, capture_output=True, text=True)
    assert out.returncode == 0 and ast.literal_eval(out.stdout.strip()) == sorted(new_ids), out.stderr
    # the new ids' seeded-episode fingerprints: generated, as the docs' tables are (make docs)
    add = subprocess.run([sys.executable, "-m", "tests.test_fingerprints", "--add"], cwd=tree, env=env,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert add.returncode == 0 and add.stdout.count("added GantryReachCopy") == add.stdout.count("added"), add.stderr
    # the generic tests of the new ids (every test file that iterates over the ids), and their
    # hyperparameters (reach's, the family default)
    argv = ["-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *GENERIC_FILES,
            "tests/test_train.py::test_every_id_has_hyperparameters", "-k", "ReachCopy or every_id"]  # fmt: skip
    run = subprocess.run([sys.executable, *argv], cwd=tree, env=env, capture_output=True, text=True, timeout=900)
    tail = run.stdout[-3000:] + run.stderr[-2000:]
    assert run.returncode == 0, tail
    passed = int(re.search(r"(\d+) passed", run.stdout).group(1))  # type: ignore[union-attr]
    assert passed >= 300, tail  # every generic test of the 6 ids, each control type
    assert "failed" not in run.stdout.splitlines()[-1]
