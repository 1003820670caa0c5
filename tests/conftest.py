"""Shared fixtures of the test suite.

Rendering is headless: ``import gantry_env`` (first, before anything imports mujoco) selects the
GL backend the one way the package does (:mod:`gantry_env.rendering`).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import gantry_env  # noqa: F401  (first: selects the GL backend before mujoco is imported)
from gantry_env.model import constants as C
from gantry_env.model.assets import assets_dir as _assets_dir

SCENES = (C.GANTRY_XML, C.SCENE_XML, C.PICK_AND_PLACE_XML)


@pytest.fixture(scope="session")
def assets_dir() -> Path:
    """The directory the package loads its MJCF from (the repo's ``assets/`` in a checkout)."""
    return _assets_dir()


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
