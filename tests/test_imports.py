"""The layers import downwards only: any module imported first, in a fresh interpreter, imports cleanly,
and no package needs a lazy ``__getattr__`` to dodge a cycle."""

from __future__ import annotations

import subprocess
import sys

import pytest

import gantry_env.envs
import gantry_env.policies

FIRST = ["gantry_env.rotations", "gantry_env.model.mjcf", "gantry_env.envs.tasks.reach", "gantry_env.policies",
         "gantry_env.envs", "gantry_env.evaluation"]  # fmt: skip


@pytest.mark.parametrize("module", FIRST)
def test_imported_first(module: str) -> None:
    p = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr


def test_no_lazy_getattr() -> None:
    for package in (gantry_env.envs, gantry_env.policies):
        assert not hasattr(package, "__getattr__"), package.__name__
