"""Shared fixtures of the test suite.

Rendering is headless: ``import gantry_env`` (first, before anything imports mujoco) selects the
GL backend the one way the package does (:mod:`gantry_env.rendering`).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from expert_runs import KNOWN_SLOW_FAILURES

import gantry_env  # noqa: F401  (first: selects the GL backend before mujoco is imported)
from gantry_env.envs.scene import scene_model
from gantry_env.envs.tasks import TASKS
from gantry_env.envs.tasks.pick_and_place import PickAndPlace
from gantry_env.model import constants as C
from gantry_env.model.assets import assets_dir as _assets_dir

#: the generated MJCF files, and the pick-and-place task's scene (built as the env builds it)
SCENES = (C.GANTRY_XML, C.SCENE_XML, C.GANTRY_V1_XML, C.SCENE_V1_XML, PickAndPlace.name)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests that fail on a recorded finding: expected to fail, strictly (see ``KNOWN_SLOW_FAILURES``)."""
    for item in items:
        reason = KNOWN_SLOW_FAILURES.get(item.nodeid)
        if reason is not None:
            item.add_marker(pytest.mark.xfail(reason=reason, strict=True))


@pytest.fixture(scope="session")
def assets_dir() -> Path:
    """The directory the package loads its MJCF from (the repo's ``assets/`` in a checkout)."""
    return _assets_dir()


@pytest.fixture(scope="session")
def load_model(assets_dir: Path):  # noqa: ANN201
    """Factory: ``load_model(name)`` -> a fresh ``mujoco.MjModel``: of an asset file, or of a task's scene
    (``name`` a task name: ``scene.xml`` plus the task's objects, as the env compiles it)."""
    import mujoco

    def _load(name: str = C.SCENE_XML) -> mujoco.MjModel:
        if name in TASKS:
            return scene_model(name)
        return mujoco.MjModel.from_xml_path(str(assets_dir / name))

    return _load


@pytest.fixture(params=SCENES)
def scene_name(request: pytest.FixtureRequest) -> str:
    """Each scene in turn: the robot alone and its scene (v0, v1), the pick-and-place scene."""
    return request.param
