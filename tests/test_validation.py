"""The report's circle and the floor line (gantry_env.validation) stay within 1 micrometre."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gantry_env import kinematics as K
from gantry_env.errors import GantryValueError
from gantry_env.model import constants as C
from gantry_env.report import validation as V


@pytest.fixture(scope="module")
def circle() -> V.CircleResult:
    return V.report_circle(720)


@pytest.fixture(scope="module")
def line() -> V.LineResult:
    return V.floor_line(121)


def test_circle_geometry_is_the_reports() -> None:
    centre, radius, p_start = V.circle_geometry()
    assert p_start * 1e3 == pytest.approx([203.28, 11.5, 126.76], abs=0.01)  # the report (docs/robot.md)
    assert centre * 1e3 == pytest.approx([0.0, 11.5, 126.76], abs=0.01)
    assert radius * 1e3 == pytest.approx(203.28, abs=0.01)


@pytest.mark.parametrize("method", ["report", "dls"])
def test_circle_tracked_within_a_micrometre(circle: V.CircleResult, method: str) -> None:
    tr = circle.tracks[method]
    assert tr.plane_dev_max < 1e-6
    assert tr.radial_dev_max < 1e-6
    assert tr.circle_dev_max < 1e-6
    assert tr.in_range
    # recompute independently from the joint values
    p = K.arm_fk(tr.q)[:, :3, 3]
    d = p - circle.centre
    assert np.abs(d[:, 2]).max() < 1e-6
    assert np.abs(np.hypot(d[:, 0], d[:, 1]) - circle.radius).max() < 1e-6
    assert np.all(tr.q >= C.ARM_LOWER) and np.all(tr.q <= C.ARM_UPPER)


def test_circle_is_really_a_full_circle(circle: V.CircleResult) -> None:
    tr = circle.tracks["dls"]
    ang = np.sort(np.mod(np.arctan2(tr.reached[:, 1] - circle.centre[1], tr.reached[:, 0]), 2 * math.pi))
    gaps = np.diff(np.concatenate((ang, [ang[0] + 2 * math.pi])))
    assert gaps.max() < 4 * 2 * math.pi / len(ang)  # no part of the circle is left out
    # joint 1 really sweeps (almost) its whole range, from both ends
    assert tr.q[:, 0].max() > math.pi - 1e-3 and tr.q[:, 0].min() < -math.pi + 1e-3


def test_report_pose_needs_theta2_beyond_its_range(circle: V.CircleResult) -> None:
    """The finding that made the demo start in the other elbow branch, measured, not assumed."""
    tr = circle.tracks["report_pose"]
    assert tr.circle_dev_max < 1e-6  # the report's method tracks it, without limits
    assert not tr.in_range
    assert tr.q_max[1] > math.pi / 2 + 0.05


def test_open_loop_report_update_drifts(circle: V.CircleResult) -> None:
    """The report's update without error feedback leaves the circle by far more than 1 um."""
    assert circle.tracks["report_open_loop"].circle_dev_max > 1e-5


def test_line_tracked_within_a_micrometre(line: V.LineResult) -> None:
    assert line.converged_all and line.in_range
    assert line.line_dev_max < 1e-6
    assert line.track_err_max < 1e-6
    assert line.rot_err_max < 1e-6
    T = K.fk(line.q)
    assert np.abs(T[:, 2, 3] - 0.05).max() < 1e-6  # fixed height
    assert line.start[:2] == pytest.approx(np.array(C.Q_LOWER[:2]) - 0.05)
    assert line.end[:2] == pytest.approx(np.array(C.Q_UPPER[:2]) + 0.05)
    # at the corners the gantry is at the ends of its travel and the arm reaches out
    assert line.q[0, :2] == pytest.approx(C.Q_LOWER[:2], abs=0.06)
    assert line.q[-1, :2] == pytest.approx(C.Q_UPPER[:2], abs=0.06)


def test_bad_arguments() -> None:
    with pytest.raises(GantryValueError):
        V.report_circle(3)
    with pytest.raises(GantryValueError):
        V.floor_line(1)
    with pytest.raises(GantryValueError):
        V.floor_line(10, height=float("nan"))


def test_cli_writes_figures_and_json(tmp_path, capsys) -> None:  # noqa: ANN001
    rc = V.main(["--out", str(tmp_path), "--circle-points", "240", "--line-points", "41"])
    out = capsys.readouterr().out
    assert rc == 0
    for name in ("circle_2d.png", "circle_3d.png", "circle_deviation.png", "line.png"):
        f = tmp_path / name
        assert f.is_file() and f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert str(f) in out
    data = json.loads((tmp_path / "validation.json").read_text())
    assert data["circle"]["tracks"]["dls"]["circle_dev_max_m"] < 1e-6
    assert data["line"]["line_dev_max_m"] < 1e-6
    assert "theta1" in out and "two arcs" in out  # the choice is printed
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temp files
