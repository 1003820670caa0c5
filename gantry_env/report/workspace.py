"""Workspace of the arm and of the whole gantry: the numbers, and figures like the report's.

    python -m gantry_env.report.workspace [--out DIR]

writes ``DIR/figure10_arm_workspace.png`` (the report's figure 10: theta1 and theta2 swept over their
ranges, the other joints 0, the crab fixed: frame 6's origin in frame 0), ``DIR/gantry_workspace.png``
(top view: the floor the tcp reaches with the gripper pointing down; side view: the tcp's reach in
the arm's vertical plane) and ``DIR/workspace.json`` (the numbers of :func:`workspace_numbers`).

Gripper pointing down
---------------------
Joint 1 turns about the vertical, joints 2 and 3 pitch in one vertical plane, and the forearm (joint
4's axis) points ``q2 + q3`` away from straight down. The spherical wrist tilts the gripper by at most
|q5| <= 90 deg from the forearm, so the gripper can point straight down only while |q2 + q3| <= 90 deg;
one such wrist is ``q4 = +-90 deg, q5 = -+(q2 + q3)`` (:func:`gripper_down_arm_q`). The tcp then
sits ``TOOL_LENGTH`` under the wrist centre, whose depth under frame 0 is ``d1 + a2 cos q2 + d4 cos(q2
+ q3)``: lowest at the zero pose (``TCP_ZERO_CLEARANCE`` above the floor), highest with the upper arm
horizontal and the forearm horizontal too (q2 = +-90 deg, q3 = 0, q5 = -+90 deg). Collisions of the
arm with itself or the crab are not modelled here (MuJoCo's collision geoms are capsules on the upper
arm and forearm only).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gantry_env.errors import GantryValueError
from gantry_env.fileio import savefig_atomic, write_json_atomic
from gantry_env.kinematics import arm_fk, fk
from gantry_env.model.constants import (
    ARM_BASE_HEIGHT,
    ARM_LOWER,
    ARM_UPPER,
    CRAB_Y_RANGE,
    DH_A,
    DH_D,
    FRAME_HEIGHT,
    GIRDER_LENGTH,
    GIRDER_X_RANGE,
    OBJECT_HALF_SIZE,
    POST_SIZE,
    RUNWAY_LENGTH,
    TOOL_LENGTH,
)

FIGURE10_PNG = "figure10_arm_workspace.png"
GANTRY_PNG = "gantry_workspace.png"
NUMBERS_JSON = "workspace.json"
DEFAULT_OUT = Path("outputs") / "workspace"  # the docs' figures: --out docs/figures


def gripper_down_arm_q(q1: Any, q2: Any, q3: Any, q6: Any = 0.0, wrist: int = 1) -> np.ndarray:
    """Arm joints (..., 6) [rad] with the gripper pointing straight down: q4 = wrist * 90 deg,
    q5 = -wrist * (q2 + q3). Within the joint ranges only where |q2 + q3| <= 90 deg."""
    if wrist not in (1, -1):
        raise GantryValueError(f"wrist must be +1 or -1 (the sign of q4 = +-90 deg); got {wrist!r}")
    q1, q2, q3, q6 = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (q1, q2, q3, q6)))
    q4 = np.full(q1.shape, wrist * np.pi / 2)
    return np.stack([q1, q2, q3, q4, -wrist * (q2 + q3), q6], axis=-1)


def _gantry_q(q_arm: np.ndarray, x: float = 0.0, y: float = 0.0) -> np.ndarray:
    """Whole-robot q (..., 8) from arm joints (..., 6) and the gantry axes [m]."""
    lead = q_arm.shape[:-1]
    return np.concatenate([np.broadcast_to([x, y], lead + (2,)), q_arm], axis=-1)


def _in_range(q_arm: np.ndarray) -> np.ndarray:
    return np.all((q_arm >= ARM_LOWER - 1e-12) & (q_arm <= ARM_UPPER + 1e-12), axis=-1)


def gripper_down_grid(n: int = 181) -> tuple[np.ndarray, np.ndarray]:
    """In-range gripper-down arm configurations on an n x n grid of (q2, q3) (endpoints included),
    q1 = q6 = 0: (q_arm (m, 6), tcp positions relative to the arm base's world xy and the floor (m, 3))."""
    q2, q3 = np.meshgrid(
        np.linspace(ARM_LOWER[1], ARM_UPPER[1], n), np.linspace(ARM_LOWER[2], ARM_UPPER[2], n), indexing="ij"
    )
    qa = gripper_down_arm_q(0.0, q2.ravel(), q3.ravel())
    qa = qa[_in_range(qa)]
    return qa, fk(_gantry_q(qa))[:, :3, 3]


@functools.lru_cache(maxsize=1)
def tcp_height_range_gripper_down() -> tuple[float, float]:
    """(lowest, highest) world height [m] of the tcp with the gripper pointing straight down.

    From the closed form (see the module doc), checked against fk on a grid in the tests."""
    _, p = gripper_down_grid(181)  # the grid holds both extremes: (0, 0) and (+-90 deg, 0)
    return float(p[:, 2].min()), float(p[:, 2].max())


def reach_gripper_down(height: float, n: int = 20001) -> tuple[float, float, np.ndarray]:
    """Horizontal reach of the tcp at world ``height`` [m] with the gripper down, the crab fixed.

    Returns (smallest, largest) horizontal distance [m] of the tcp from joint 1's axis and the arm
    configuration (6,) of the largest. GantryValueError outside :func:`tcp_height_range_gripper_down`.
    """
    lo, hi = tcp_height_range_gripper_down()
    if not (math.isfinite(height) and lo - 1e-12 <= height <= hi + 1e-12):
        raise GantryValueError(
            f"height must lie in the tcp's height range with the gripper down, [{lo:.5f}, {hi:.5f}] m; got {height!r}"
        )
    # height = ARM_BASE_HEIGHT - TOOL_LENGTH - d1 - (a2 cos q2 + d4 cos(q2 + q3)): solve for q3 along q2.
    a2, d4 = float(DH_A[1]), float(DH_D[3])  # the two links that pitch
    depth = float(ARM_BASE_HEIGHT - TOOL_LENGTH - DH_D[0]) - height  # a2 cos q2 + d4 cos(q2 + q3) [m]
    q2 = np.linspace(ARM_LOWER[1], ARM_UPPER[1], n)
    c = np.clip((depth - a2 * np.cos(q2)) / d4, -1.0, 1.0)
    ok = (depth - a2 * np.cos(q2)) / d4 <= 1.0 + 1e-12
    cand = []
    for sign in (1.0, -1.0):
        phi = sign * np.arccos(c)  # q2 + q3, |phi| <= 90 deg where c >= 0
        cand.append(gripper_down_arm_q(0.0, q2, phi - q2)[ok & (c >= 0.0)])
    qa = np.concatenate(cand)
    qa = qa[_in_range(qa)]
    if len(qa) == 0:  # only at the extremes, where the grid of q2 may miss the single solution
        qa, p = gripper_down_grid(181)
        qa = qa[np.argsort(np.abs(p[:, 2] - height))[:1]]
    p = fk(_gantry_q(qa))[:, :3, 3]
    r = np.hypot(p[:, 0], p[:, 1])
    i = int(np.argmax(r))
    return float(r.min()), float(r[i]), qa[i]


def lift_on_axis_gripper_down(n: int = 20001) -> tuple[float, np.ndarray]:
    """Highest tcp height [m] with the gripper down while the tcp stays on joint 1's vertical plane
    offset only by the fixed lateral d2 + d3 (no reach in the pitch plane: a2 sin q2 + d4 sin(q2 + q3)
    = 0), i.e. straight under the arm base; and that arm configuration (6,)."""
    a2, d4 = float(DH_A[1]), float(DH_D[3])
    q2 = np.linspace(ARM_LOWER[1], ARM_UPPER[1], n)
    phi = np.arcsin(np.clip(-a2 * np.sin(q2) / d4, -1.0, 1.0))  # q2 + q3, |phi| <= 90 deg
    qa = gripper_down_arm_q(0.0, q2, phi - q2)
    qa = qa[_in_range(qa)]
    p = fk(_gantry_q(qa))[:, :3, 3]
    i = int(np.argmax(p[:, 2]))
    return float(p[i, 2]), qa[i]


def _rounded_rectangle_area(w: float, h: float, r: float) -> float:
    """Area of a w x h rectangle grown by a disc of radius r (Minkowski sum) [m^2]."""
    return w * h + 2.0 * (w + h) * r + math.pi * r * r


def figure10_points(n1: int = 73, n2: int = 37) -> np.ndarray:
    """Frame 6's origin in frame 0 [m] over theta1 x theta2 (full ranges), other joints 0: (n1 * n2, 3)."""
    t1, t2 = np.meshgrid(
        np.linspace(ARM_LOWER[0], ARM_UPPER[0], n1),
        np.linspace(ARM_LOWER[1], ARM_UPPER[1], n2),
        indexing="ij",
    )
    q = np.zeros((t1.size, 6))
    q[:, 0], q[:, 1] = t1.ravel(), t2.ravel()
    return arm_fk(q)[:, :3, 3]


def _sample_arm(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(ARM_LOWER, ARM_UPPER, size=(n, 6))


def workspace_numbers(grasp_height: float = OBJECT_HALF_SIZE, n_samples: int = 100_000) -> dict[str, Any]:
    """The workspace in numbers [m, m^2]; ``grasp_height``: tcp height for the floor area (default: the
    centre of the pick-and-place box resting on the floor). ``n_samples`` random arm configurations
    estimate the any-orientation height range."""
    z_lo, z_hi = tcp_height_range_gripper_down()
    r_min, r_max, q_rmax = reach_gripper_down(grasp_height)
    p10 = figure10_points()
    travel_w = GIRDER_X_RANGE[1] - GIRDER_X_RANGE[0]
    travel_h = CRAB_Y_RANGE[1] - CRAB_Y_RANGE[0]
    floor = RUNWAY_LENGTH * GIRDER_LENGTH  # between the runway beams' centre lines, posts to posts
    area = _rounded_rectangle_area(travel_w, travel_h, r_max)
    p_any = fk(_gantry_q(_sample_arm(n_samples)))[:, :3, 3]
    z_axis, q_axis = lift_on_axis_gripper_down()
    return {
        "tcp_height_gripper_down_min_m": z_lo,
        "tcp_height_gripper_down_max_m": z_hi,
        "gripper_down_lift_m": z_hi - z_lo,
        "tcp_height_gripper_down_max_under_arm_base_m": z_axis,
        "gripper_down_lift_under_arm_base_m": z_axis - z_lo,
        "under_arm_base_config_rad": [float(x) for x in q_axis],
        "wrist_lateral_offset_m": float(np.hypot(*arm_fk(np.zeros(6))[:2, 3])),  # d2 + d3, off joint 1
        "arm_base_height_m": float(ARM_BASE_HEIGHT),
        "tcp_height_any_orientation_sampled_min_m": float(p_any[:, 2].min()),
        "tcp_height_any_orientation_sampled_max_m": float(p_any[:, 2].max()),
        "any_orientation_samples": n_samples,
        "grasp_height_m": float(grasp_height),
        "reach_radius_at_grasp_height_min_m": r_min,
        "reach_radius_at_grasp_height_max_m": r_max,
        "reach_radius_config_rad": [float(x) for x in q_rmax],
        "gantry_travel_x_m": list(GIRDER_X_RANGE),
        "gantry_travel_y_m": list(CRAB_Y_RANGE),
        "gantry_travel_area_m2": travel_w * travel_h,
        "floor_area_at_grasp_height_m2": area,
        "floor_x_range_at_grasp_height_m": [GIRDER_X_RANGE[0] - r_max, GIRDER_X_RANGE[1] + r_max],
        "floor_y_range_at_grasp_height_m": [CRAB_Y_RANGE[0] - r_max, CRAB_Y_RANGE[1] + r_max],
        "frame_floor_area_m2": floor,
        "floor_fraction_at_grasp_height": area / floor,
        "figure10_distance_from_frame0_m": [
            float(np.linalg.norm(p10, axis=1).min()),
            float(np.linalg.norm(p10, axis=1).max()),
        ],
        "figure10_z0_range_m": [float(p10[:, 2].min()), float(p10[:, 2].max())],
    }


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------
def _pyplot():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save_atomic(fig: Any, path: Path) -> Path:
    return savefig_atomic(fig, path, dpi=130, bbox_inches="tight")


def plot_figure10(path: Path) -> Path:
    """The report's figure 10: frame 6's origin in frame 0 [mm], theta1 and theta2 swept."""
    plt = _pyplot()
    n1, n2 = 73, 37
    p = figure10_points(n1, n2).reshape(n1, n2, 3) * 1000.0
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    t2 = np.degrees(np.linspace(ARM_LOWER[1], ARM_UPPER[1], n2))
    sc = ax.scatter(p[..., 0], p[..., 1], p[..., 2], c=np.broadcast_to(t2, (n1, n2)), cmap="viridis", s=6)
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.12, label="θ2 [deg]")
    ax.set_xlabel("x0 [mm]")
    ax.set_ylabel("y0 [mm]")
    ax.set_zlabel("z0 [mm] (z0 points down in the world)")
    ax.set_title("Arm workspace (report fig. 10): θ1, θ2 over their ranges,\nθ3..θ6 = 0, crab fixed; frame 6 origin")
    plt.close(fig)
    return _save_atomic(fig, path)


def plot_gantry_workspace(path: Path, numbers: dict[str, Any] | None = None) -> Path:
    """Top view (floor reached with the gripper down) and side view (tcp reach in the arm's plane)."""
    plt = _pyplot()
    from matplotlib.patches import FancyBboxPatch, Rectangle

    nums = workspace_numbers() if numbers is None else numbers
    r = nums["reach_radius_at_grasp_height_max_m"]
    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 5.2), gridspec_kw={"width_ratios": [1.35, 1]})

    # Top view (world x, y)
    L, W = RUNWAY_LENGTH, GIRDER_LENGTH
    top.add_patch(Rectangle((-L / 2, -W / 2), L, W, fill=False, ec="goldenrod", lw=2, label="frame (runway beams)"))
    for sx in (-1, 1):
        for sy in (-1, 1):
            top.add_patch(
                Rectangle((sx * (L / 2 - POST_SIZE / 2) - POST_SIZE / 2, sy * W / 2 - POST_SIZE / 2),
                          POST_SIZE, POST_SIZE, color="goldenrod")
            )  # fmt: skip
    (x0, x1), (y0, y1) = GIRDER_X_RANGE, CRAB_Y_RANGE
    label = (
        f"tcp, gripper down, at z = {nums['grasp_height_m'] * 1000:.1f} mm: "
        f"{nums['floor_area_at_grasp_height_m2']:.2f} m²"
    )
    top.add_patch(
        FancyBboxPatch((x0, y0), x1 - x0, y1 - y0, boxstyle=f"round,pad={r}", fc="tab:green", alpha=0.35,
                       ec="tab:green", label=label)
    )  # fmt: skip
    top.add_patch(
        Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="tab:blue", ls="--",
                  label=f"arm base (gantry travel): {nums['gantry_travel_area_m2']:.2f} m²")
    )  # fmt: skip
    top.set_xlim(-L / 2 - 0.1, L / 2 + 0.1)
    top.set_ylim(-W / 2 - 0.1, W / 2 + 0.35)
    top.set_aspect("equal")
    top.set_xlabel("world x [m] (girder_x)")
    top.set_ylabel("world y [m] (crab_y)")
    top.set_title(
        f"Top view: floor reached, {100 * nums['floor_fraction_at_grasp_height']:.0f}% of the "
        f"{nums['frame_floor_area_m2']:.2f} m² under the frame"
    )
    top.legend(loc="upper center", fontsize=8, ncol=1)

    # Side view: horizontal distance from joint 1's axis vs height
    p_any = fk(_gantry_q(_sample_arm(20000, seed=1)))[:, :3, 3]
    _, p_down = gripper_down_grid(121)
    side.scatter(np.hypot(p_any[:, 0], p_any[:, 1]), p_any[:, 2], s=1, c="0.75", label="tcp, any orientation")
    side.scatter(np.hypot(p_down[:, 0], p_down[:, 1]), p_down[:, 2], s=2, c="tab:green", label="tcp, gripper down")
    lo, hi = nums["tcp_height_gripper_down_min_m"], nums["tcp_height_gripper_down_max_m"]
    for z, txt in ((lo, "lowest"), (hi, "highest")):
        side.axhline(z, color="tab:green", ls="--", lw=1)
        side.text(0.42, z, f"{txt}, gripper down: {z * 1000:.0f} mm", va="bottom", ha="right", fontsize=8)
    side.axhline(0.0, color="k", lw=1.5)
    side.axhline(ARM_BASE_HEIGHT, color="tab:blue", ls=":", lw=1)
    side.text(0.42, ARM_BASE_HEIGHT, "arm base (frame 0)", va="bottom", ha="right", fontsize=8, color="tab:blue")
    side.axhline(FRAME_HEIGHT, color="goldenrod", lw=1)
    side.text(0.42, FRAME_HEIGHT, "top of the frame", va="bottom", ha="right", fontsize=8, color="goldenrod")
    side.set_xlim(0, 0.43)
    side.set_ylim(-0.02, FRAME_HEIGHT + 0.2)
    side.set_aspect("equal")
    side.set_xlabel("horizontal distance of the tcp from joint 1's axis [m]")
    side.set_ylabel("tcp height above the floor [m]")
    side.set_title(f"Side view: lift with the gripper down {1000 * (hi - lo):.0f} mm")
    z_axis = nums["tcp_height_gripper_down_max_under_arm_base_m"]
    r_axis = nums["wrist_lateral_offset_m"]
    side.plot([r_axis, r_axis], [lo, z_axis], color="tab:red", lw=2.5, label="straight under the arm base")
    side.legend(loc="upper right", fontsize=8, markerscale=4, framealpha=0.9)
    plt.close(fig)
    return _save_atomic(fig, path)


def write_all(out: Path) -> list[Path]:
    """Write both figures and the numbers into ``out``; returns the paths."""
    out = Path(out)
    nums = workspace_numbers()
    paths = [plot_figure10(out / FIGURE10_PNG), plot_gantry_workspace(out / GANTRY_PNG, nums)]
    js = out / NUMBERS_JSON
    write_json_atomic(js, nums)
    return [*paths, js]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Workspace figures and numbers of the gantry robot.")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory (default: %(default)s)")
    args = ap.parse_args(argv)
    for p in write_all(args.out):
        print(p)
    nums = json.loads((Path(args.out) / NUMBERS_JSON).read_text())
    for k, v in nums.items():
        print(f"  {k}: {v}")


if __name__ == "__main__":
    main()
