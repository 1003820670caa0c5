"""gantry_env.workspace: its numbers agree with fk, and it writes its figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gantry_env.errors import GantryValueError
from gantry_env.kinematics import arm_fk, fk
from gantry_env.model.constants import (
    ARM_LOWER,
    ARM_UPPER,
    CRAB_Y_RANGE,
    DH_D,
    DH_ZERO_LENGTH,
    GIRDER_X_RANGE,
    TCP_ZERO_CLEARANCE,
)
from gantry_env.report import workspace as W

DOWN = np.array([0.0, 0.0, -1.0])


def _q8(qa: np.ndarray, x: float = 0.0, y: float = 0.0) -> np.ndarray:
    qa = np.atleast_2d(qa)
    return np.concatenate([np.tile([x, y], (len(qa), 1)), qa], axis=1)


def test_gripper_down_family_points_down_and_stays_in_height_range() -> None:
    rng = np.random.default_rng(0)
    n = 4000
    q2 = rng.uniform(ARM_LOWER[1], ARM_UPPER[1], n)
    q3 = rng.uniform(ARM_LOWER[2], ARM_UPPER[2], n)
    keep = np.abs(q2 + q3) <= np.pi / 2
    lo, hi = W.tcp_height_range_gripper_down()
    for wrist in (1, -1):
        qa = W.gripper_down_arm_q(rng.uniform(-3, 3, n), q2, q3, rng.uniform(-3, 3, n), wrist=wrist)[keep]
        assert np.all((qa >= ARM_LOWER - 1e-12) & (qa <= ARM_UPPER + 1e-12))
        T = fk(_q8(qa, 0.3, -0.2))
        np.testing.assert_allclose(T[:, :3, 2], np.broadcast_to(DOWN, (len(qa), 3)), atol=1e-12)
        z = T[:, 2, 3]
        assert z.min() >= lo - 1e-12 and z.max() <= hi + 1e-12
        assert z.max() > hi - 0.01  # random samples come close to the top: the range is not loose


def test_height_range_extremes_are_fk_of_the_closed_form_poses() -> None:
    lo, hi = W.tcp_height_range_gripper_down()
    assert lo == pytest.approx(TCP_ZERO_CLEARANCE, abs=1e-12)
    assert lo == pytest.approx(fk(np.zeros(8))[2, 3], abs=1e-12)
    # Upper arm and forearm horizontal, the wrist bent 90 deg down.
    q_top = W.gripper_down_arm_q(0.0, np.pi / 2, 0.0)
    T_top = fk(_q8(q_top))[0]
    assert hi == pytest.approx(T_top[2, 3], abs=1e-12)
    np.testing.assert_allclose(T_top[:3, 2], DOWN, atol=1e-12)
    # The lift equals the wrist's rise: from the zero pose's depth to d1 under frame 0.
    assert hi - lo == pytest.approx(DH_ZERO_LENGTH - DH_D[0], abs=1e-12)  # a2 + d4


def test_wrist_cannot_point_down_once_the_forearm_is_past_horizontal() -> None:
    excess = np.radians(20.0)
    q4, q5 = np.meshgrid(np.linspace(-np.pi, np.pi, 181), np.linspace(ARM_LOWER[4], ARM_UPPER[4], 91))
    n = q4.size
    qa = np.column_stack([np.zeros(n), np.full(n, np.pi / 2), np.full(n, excess), q4.ravel(), q5.ravel(), np.zeros(n)])
    cos_to_down = fk(_q8(qa))[:, :3, 2] @ DOWN
    best = np.arccos(np.clip(cos_to_down.max(), -1, 1))
    assert best == pytest.approx(excess, abs=np.radians(1.0))


@pytest.mark.parametrize("height", [0.0225, 0.05, 0.1, 0.2])
def test_reach_at_height_matches_fk(height: float) -> None:
    r_min, r_max, qa = W.reach_gripper_down(height)
    T = fk(_q8(qa))[0]
    assert T[2, 3] == pytest.approx(height, abs=1e-9)
    np.testing.assert_allclose(T[:3, 2], DOWN, atol=1e-12)
    assert math.hypot(T[0, 3], T[1, 3]) == pytest.approx(r_max, abs=1e-12)
    assert r_min <= r_max
    # No gripper-down sample near that height reaches farther (grid of the whole family).
    _, p = W.gripper_down_grid(301)
    near = np.abs(p[:, 2] - height) < 5e-4
    assert near.any()
    assert np.hypot(p[near, 0], p[near, 1]).max() <= r_max + 2e-3


def test_reach_rejects_heights_out_of_range() -> None:
    lo, hi = W.tcp_height_range_gripper_down()
    for bad in (lo - 0.01, hi + 0.01, float("nan")):
        with pytest.raises(GantryValueError, match="height must lie"):
            W.reach_gripper_down(bad)
    with pytest.raises(GantryValueError, match="wrist"):
        W.gripper_down_arm_q(0, 0, 0, wrist=2)


def test_numbers_consistent() -> None:
    nums = W.workspace_numbers(n_samples=20000)
    lo, hi = W.tcp_height_range_gripper_down()
    assert nums["tcp_height_gripper_down_min_m"] == lo and nums["tcp_height_gripper_down_max_m"] == hi
    assert nums["tcp_height_any_orientation_sampled_min_m"] >= lo - 1e-12  # the zero pose is the lowest
    assert nums["tcp_height_any_orientation_sampled_max_m"] > hi
    # Under the arm base: the configuration's tcp is the lateral offset from joint 1's axis, gripper down.
    T = fk(_q8(np.array(nums["under_arm_base_config_rad"])))[0]
    assert T[2, 3] == pytest.approx(nums["tcp_height_gripper_down_max_under_arm_base_m"], abs=1e-12)
    assert math.hypot(T[0, 3], T[1, 3]) == pytest.approx(nums["wrist_lateral_offset_m"], abs=1e-6)
    np.testing.assert_allclose(T[:3, 2], DOWN, atol=1e-12)
    assert lo < nums["tcp_height_gripper_down_max_under_arm_base_m"] < hi
    # Floor area: the travel rectangle grown by the reach, counted on a 5 mm grid.
    r = nums["reach_radius_at_grasp_height_max_m"]
    xs = np.arange(-1.1, 1.1, 0.005) + 0.0025
    ys = np.arange(-0.75, 0.75, 0.005) + 0.0025
    X, Y = np.meshgrid(xs, ys)
    dx = np.maximum(np.abs(X) - GIRDER_X_RANGE[1], 0.0)
    dy = np.maximum(np.abs(Y) - CRAB_Y_RANGE[1], 0.0)
    counted = np.count_nonzero(np.hypot(dx, dy) <= r) * 0.005**2
    assert counted == pytest.approx(nums["floor_area_at_grasp_height_m2"], rel=5e-3)
    assert 0 < nums["floor_fraction_at_grasp_height"] < 1


def test_figure10_points() -> None:
    p = W.figure10_points(37, 19)
    assert p.shape == (37 * 19, 3)
    # theta2 = 0 (the middle row): the zero pose turned about z0, at 271.01 mm; theta2 = +-90 deg: d1.
    assert p[:, 2].max() == pytest.approx(arm_fk(np.zeros(6))[2, 3], abs=1e-12)
    assert p[:, 2].min() == pytest.approx(DH_D[0], abs=1e-12)


def test_writes_figures_and_numbers(tmp_path) -> None:  # noqa: ANN001
    paths = W.write_all(tmp_path / "figs")
    names = {p.name for p in paths}
    assert names == {W.FIGURE10_PNG, W.GANTRY_PNG, W.NUMBERS_JSON}
    for p in paths:
        assert p.is_file() and p.stat().st_size > 1000
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list((tmp_path / "figs").glob("*.tmp"))
    nums = json.loads((tmp_path / "figs" / W.NUMBERS_JSON).read_text())
    assert nums["tcp_height_gripper_down_max_m"] == pytest.approx(W.tcp_height_range_gripper_down()[1])


def test_cli_prints_paths(tmp_path, capsys) -> None:  # noqa: ANN001
    W.main(["--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert str(tmp_path / W.GANTRY_PNG) in out and str(tmp_path / W.FIGURE10_PNG) in out


#: the committed numbers that docs/kinematics.md's workspace table prints (``make docs``)
COMMITTED = Path(__file__).resolve().parents[1] / "docs" / "figures" / W.NUMBERS_JSON


def test_the_committed_workspace_numbers_are_what_workspace_numbers_computes() -> None:
    """docs/figures/workspace.json, which the docs' workspace table prints, is what ``workspace_numbers``
    computes today (its 100,000 orientations sampled from a fixed seed)."""
    committed = json.loads(COMMITTED.read_text())
    nums = W.workspace_numbers(n_samples=committed["any_orientation_samples"])
    assert set(nums) == set(committed)
    for key, value in committed.items():
        assert nums[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
