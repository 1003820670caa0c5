"""The package works when installed from its wheel, not only from the source tree.

The MJCF lives in the repo's ``assets/``; hatchling's force-include puts it into the wheel as
``gantry_env/assets/`` and ``gantry_env.model.assets.assets_dir()`` looks there first. These tests build the wheel,
install it into a bare folder and load the model from it in a fresh interpreter whose working
directory is outside the repo, so a wheel without the assets (or an ``assets_dir()`` that only
knows the source tree) fails them.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import gantry_env
from gantry_env.model import constants as C

REPO = Path(__file__).resolve().parent.parent
MJCF_FILES = (C.GANTRY_XML, C.SCENE_XML, C.GANTRY_V1_XML, C.SCENE_V1_XML)
HEAVY_MODULES = (
    "torch",
    "stable_baselines3",
    "sb3_contrib",
    "tensorboard",
    "matplotlib",
    "imageio",
    "ray",
    "minari",
    "jax",
    "h5py",
    "pyarrow",
)

# Run in the installed copy: where the package and its assets are, and whether mujoco loads them.
PROBE = f"""
import json, sys
import mujoco
import gantry_env
from gantry_env.model import constants as C
from gantry_env.model.assets import assets_dir
d = assets_dir()
heavy = [n for n in {list(HEAVY_MODULES)!r} if n in sys.modules]  # after `import gantry_env` alone
loaded = {{}}
for name in {list(MJCF_FILES)!r}:
    m = mujoco.MjModel.from_xml_path(str(d / name))
    data = mujoco.MjData(m)
    mujoco.mj_step(m, data)
    loaded[name] = [m.nq, m.nu]
import gymnasium
for env_id in gantry_env.ENV_IDS:  # every id's scene (the tasks add their objects to the installed scene)
    env = gymnasium.make(env_id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    loaded[env_id] = [env.unwrapped.model.nq, env.unwrapped.model.nu]
print(json.dumps({{"package": gantry_env.__file__, "assets": str(d), "loaded": loaded,
                  "heavy": heavy}}))
"""


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of this checkout, built by pip (hatchling backend)."""
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "-q", "-w", str(out)]
    if importlib.util.find_spec("hatchling") is not None:
        cmd.append("--no-build-isolation")  # no download of the backend when it is installed
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=out, env=_clean_env())
    assert r.returncode == 0, f"pip wheel failed:\n{r.stdout}\n{r.stderr}"
    wheels = list(out.glob("gantry_env-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_contains_the_assets(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in MJCF_FILES:
        assert f"gantry_env/{C.ASSETS_DIR_NAME}/{name}" in names, f"{name} missing from {wheel.name}"
    assert "gantry_env/__init__.py" in names and "gantry_env/model/constants.py" in names
    # The committed files, byte for byte (the wheel ships what tests/test_model.py checked).
    with zipfile.ZipFile(wheel) as z:
        for name in MJCF_FILES:
            assert z.read(f"gantry_env/{C.ASSETS_DIR_NAME}/{name}") == (REPO / "assets" / name).read_bytes()


def test_installed_wheel_loads_its_own_model(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        capture_output=True,
        text=True,
        timeout=120,
        env=_clean_env(),
    )
    assert r.returncode == 0, f"pip install failed:\n{r.stdout}\n{r.stderr}"
    assert (target / "gantry_env" / C.ASSETS_DIR_NAME / C.SCENE_XML).is_file()
    workdir = tmp_path / "elsewhere"  # not the repo: no ./assets, no ./gantry_env to fall back on
    workdir.mkdir()
    r = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=workdir,
        env=_clean_env(PYTHONPATH=str(target), MUJOCO_GL="egl"),
    )
    assert r.returncode == 0, f"the installed package failed:\n{r.stdout}\n{r.stderr}"
    info = json.loads(r.stdout.strip().splitlines()[-1])
    root = target.resolve()
    assert Path(info["package"]).resolve().is_relative_to(root), info["package"]  # not the repo's copy
    assert Path(info["assets"]).resolve() == root / "gantry_env" / C.ASSETS_DIR_NAME
    assert sorted(info["loaded"]) == sorted([*MJCF_FILES, *gantry_env.ENV_IDS])
    assert info["loaded"][C.SCENE_XML][1] == len(C.ACTUATORS) + 1
    assert info["heavy"] == []


def test_import_is_light() -> None:
    """``import gantry_env`` pulls in no training stack (torch, SB3, matplotlib ...)."""
    code = f"import sys, gantry_env; print(','.join(n for n in {list(HEAVY_MODULES)!r} if n in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "", f"import gantry_env imported {r.stdout.strip()}"
