"""Shared fixtures of the test suite.

Rendering is headless: ``MUJOCO_GL=egl`` is set (unless the caller chose a backend) before anything
imports mujoco.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from gantry_env import constants as C  # noqa: E402

SCENES = (C.GANTRY_XML, C.SCENE_XML, C.PICK_AND_PLACE_XML)


@pytest.fixture(scope="session")
def assets_dir() -> Path:
    """The directory the package loads its MJCF from (the repo's ``assets/`` in a checkout)."""
    return C.assets_dir()


@pytest.fixture(scope="session")
def load_model(assets_dir: Path):  # noqa: ANN201
    """Factory: ``load_model(file_name)`` -> a fresh ``mujoco.MjModel`` of one of the assets."""
    import mujoco

    def _load(name: str = C.SCENE_XML) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_path(str(assets_dir / name))

    return _load


@pytest.fixture(params=SCENES)
def scene_name(request: pytest.FixtureRequest) -> str:
    """Each of the three MJCF files in turn."""
    return request.param
