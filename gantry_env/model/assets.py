"""Where the generated MJCF files live: inside the package in a wheel, ``assets/`` in the source tree."""

from __future__ import annotations

from pathlib import Path

from gantry_env.errors import GantryAssetError
from gantry_env.model.constants import ASSETS_DIR_NAME, GANTRY_XML, SCENE_XML

_PACKAGE = Path(__file__).resolve().parent.parent  # gantry_env/
WHEEL_ASSETS = _PACKAGE / ASSETS_DIR_NAME  # gantry_env/assets in an installed wheel
SOURCE_ASSETS = _PACKAGE.parent / ASSETS_DIR_NAME  # assets/ at the root of the source tree


def assets_dir() -> Path:
    """Directory holding the MJCF files (the wheel's copy first, then the source tree's)."""
    for candidate in (WHEEL_ASSETS, SOURCE_ASSETS):
        if (candidate / GANTRY_XML).is_file():
            return candidate
    raise GantryAssetError(
        f"gantry-env's MJCF files ({GANTRY_XML}, {SCENE_XML}) were found neither in "
        f"{WHEEL_ASSETS} (installed wheel) nor in {SOURCE_ASSETS} (source tree)"
    )
