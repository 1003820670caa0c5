"""The report's inverse-kinematics validation, redone: its circle, and a straight tcp line for the gantry.

``python -m gantry_env.report.validation --out DIR`` runs both, prints the deviations and writes
``circle_2d.png`` / ``circle_3d.png`` (like the report's figures 8 and 9), ``circle_deviation.png``,
``line.png`` and ``validation.json`` to DIR (each written atomically).

The circle (the report's section 7, its inverse kinematics; see docs/robot.md)
------------------------------------------------------------------------------
Frame 6's origin (the wrist centre) in frame 0 draws a circle centred on (0, 11.5 mm) in the plane
z = z_start, where the start point is ``arm_fk(0, pi/2, -pi/4, pi/4, 0, 0)`` (203.28, 11.5, 126.76) mm
and the radius is the start point's distance to the centre (203.28 mm). It is tracked point by point
with the Jacobian IK (:func:`gantry_env.ik.arm_ik_track`, no closed form), with both the report's
plain-inverse method and damped least squares.

Two joint limits stand in the way, and this is how the demo handles them (printed by the CLI):

- theta1: the circle asks joint 1 for a full turn, past its +-180 deg range. The circle is drawn as
  two arcs from the start point in opposite directions (counter-clockwise and clockwise), which meet
  at the point where theta1 = +-180 deg (each arc stops 1e-9 rad short of it, 0.2 nm).
- theta2: the report's own start pose has theta2 = +90 deg, at its limit, and on this circle that
  elbow branch needs theta2 up to 95.7 deg. The demo therefore starts at the same start point in the
  other elbow branch of the closed form, q = (0, 37.27 deg, +45 deg, 45 deg, 0, 0), which keeps every
  joint in range all the way round. The report's own pose is tracked too ("report_pose": the report's
  method without limits, as the report ran it) so that the violation is measured, not assumed.

The report's trajectory left the plane by up to 0.05 mm; the closed-loop tracking here (each point's
iterations run until the error is below 1e-9 m) stays within about 1e-12 m. The open-loop version of
the report's update (``dx`` = next point minus this point, no error feedback), also reported, drifts.

The line
--------
A straight tcp line across the floor, gripper pointing down (:data:`gantry_env.ik.R_WORLD_TCP_DOWN`)
at a fixed height, from one corner of the gantry's reach to the opposite one: the corners are where
the tcp is when the gantry is at the ends of both its axes and the arm reaches ``reach_margin``
further out along both. It is tracked with :func:`gantry_env.ik.gantry_ik`, each point from the
previous solution: the gantry carries the long move, the arm reaches out at the ends.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gantry_env import kinematics as K
from gantry_env.errors import GantryValueError
from gantry_env.fileio import savefig_atomic, write_json_atomic
from gantry_env.kinematics.ik import Q_HOME, R_WORLD_TCP_DOWN, arm_ik_analytic, arm_ik_track, gantry_ik, rotation_error
from gantry_env.model.constants import ARM_LOWER, ARM_UPPER, DH_D, Q_LOWER, Q_UPPER

FloatArray = NDArray[np.float64]

REPORT_START_Q = np.array([0.0, np.pi / 2, -np.pi / 4, np.pi / 4, 0.0, 0.0])  # (6,) [rad] the report's
REPORT_START_Q.setflags(write=False)
TOLERANCE = 1e-6  # [m] what the validations must meet
_ARC_MARGIN = 1e-9  # [rad] each arc stops this short of the theta1 = +-180 deg meeting point

CIRCLE_HANDLING = (
    "theta1 would need a full turn (beyond +-180 deg): the circle is drawn as two arcs from the start "
    "point in opposite directions that meet where theta1 = +-180 deg. theta2: the report's start pose "
    "(theta2 = +90 deg, at its limit) would need theta2 up to ~95.7 deg on this circle, so the arm starts "
    "at the same start point in the other elbow branch (theta2 = 37.27 deg, theta3 = +45 deg), in range "
    "all the way; the report's own pose is tracked too, without limits, as the report did."
)


# ----------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CircleTrack:
    """One tracking of the circle. Arrays are in path order: the counter-clockwise arc, then the other."""

    method: str  # "report", "dls", "report_pose" (report's method, report's pose, no limits), ...
    q_start: FloatArray  # (6,) [rad]
    phi: FloatArray  # (N,) [rad] angle of each target on the circle
    arc: NDArray[np.int_]  # (N,) 0 = counter-clockwise arc, 1 = clockwise arc
    targets: FloatArray  # (N, 3) [m] in frame 0
    q: FloatArray  # (N, 6) [rad]
    reached: FloatArray  # (N, 3) [m] arm_fk(q) origin of frame 6 in frame 0
    plane_dev_max: float  # [m] max |z - z_plane|
    radial_dev_max: float  # [m] max | |xy - centre| - radius |
    circle_dev_max: float  # [m] max distance from the circle (both combined)
    track_err_max: float  # [m] max |reached - target|
    in_range: bool  # every q within the joint ranges
    q_min: FloatArray  # (6,) [rad]
    q_max: FloatArray  # (6,) [rad]

    def summary(self) -> dict[str, object]:
        return {
            "method": self.method,
            "points": int(len(self.phi)),
            "q_start_rad": self.q_start.tolist(),
            "plane_dev_max_m": self.plane_dev_max,
            "radial_dev_max_m": self.radial_dev_max,
            "circle_dev_max_m": self.circle_dev_max,
            "track_err_max_m": self.track_err_max,
            "in_joint_ranges": self.in_range,
            "q_min_rad": self.q_min.tolist(),
            "q_max_rad": self.q_max.tolist(),
        }


@dataclass(frozen=True)
class CircleResult:
    centre: FloatArray  # (3,) [m] in frame 0
    radius: float  # [m]
    handling: str
    tracks: dict[str, CircleTrack] = field(default_factory=dict)

    def summary(self) -> dict[str, object]:
        return {
            "centre_m": self.centre.tolist(),
            "radius_m": self.radius,
            "handling": self.handling,
            "tracks": {k: v.summary() for k, v in self.tracks.items()},
        }


@dataclass(frozen=True)
class LineResult:
    start: FloatArray  # (3,) [m] world
    end: FloatArray  # (3,) [m] world
    targets: FloatArray  # (N, 3) [m]
    q: FloatArray  # (N, 8)
    reached: FloatArray  # (N, 3) [m] tcp from fk(q)
    line_dev_max: float  # [m] max distance of the reached tcp from the straight line
    track_err_max: float  # [m] max |reached - target|
    rot_err_max: float  # [rad] max angle from gripper-down
    max_joint_step: float  # [m or rad] largest change of one joint between neighbouring points
    converged_all: bool
    in_range: bool

    def summary(self) -> dict[str, object]:
        return {
            "start_m": self.start.tolist(),
            "end_m": self.end.tolist(),
            "points": int(len(self.targets)),
            "line_dev_max_m": self.line_dev_max,
            "track_err_max_m": self.track_err_max,
            "rot_err_max_rad": self.rot_err_max,
            "max_joint_step": self.max_joint_step,
            "converged_all": self.converged_all,
            "in_joint_ranges": self.in_range,
        }


# ----------------------------------------------------------------------------------------------
# The report's circle
# ----------------------------------------------------------------------------------------------
def circle_geometry() -> tuple[FloatArray, float, FloatArray]:
    """(centre (3,), radius [m], start point (3,)) of the report's circle, in frame 0."""
    p_start = K.arm_fk(REPORT_START_Q)[:3, 3]
    centre = np.array([0.0, float(DH_D[1] + DH_D[2]), float(p_start[2])])  # (0, 11.5 mm, z_start)
    return centre, float(np.linalg.norm(p_start - centre)), p_start


def _arcs(n_points: int, centre: FloatArray, radius: float) -> tuple[FloatArray, NDArray[np.int_]]:
    """Angles (N,) of the two arcs and the arc index (N,); they meet where theta1 = +-180 deg."""
    dy = float(centre[1])
    # theta1 = +-pi puts the wrist at Rz(pi) (px, dy) = (-px, -dy): on the circle when
    # px^2 + (2 dy)^2 = r^2
    px = math.sqrt(radius * radius - 4.0 * dy * dy)
    phi_meet = math.atan2(-2.0 * dy - 0.0, -px)  # in (-pi, -pi/2)
    n_ccw = n_points // 2 + 1
    n_cw = n_points - n_ccw + 1
    ccw = np.linspace(0.0, phi_meet + 2.0 * math.pi - _ARC_MARGIN, n_ccw)
    cw = np.linspace(0.0, phi_meet + _ARC_MARGIN, n_cw)[1:]  # the start point once
    phi = np.concatenate((ccw, cw))
    arc = np.concatenate((np.zeros(len(ccw), dtype=int), np.ones(len(cw), dtype=int)))
    return phi, arc


def _open_loop_report(targets: FloatArray, q0: FloatArray) -> FloatArray:
    """The report's update as printed, q <- q + J^-1 dx with dx = next target - this target (no feedback)."""
    q = q0.copy()
    out = np.empty((len(targets), 6))
    out[0] = q
    for k in range(1, len(targets)):
        J = K.arm_jacobian(q)
        q = q.copy()
        q[:3] += np.linalg.solve(J[:3, :3], targets[k] - targets[k - 1])
        out[k] = q
    return out


def _track(
    method: str,
    q_start: FloatArray,
    phi: FloatArray,
    arc: NDArray[np.int_],
    centre: FloatArray,
    radius: float,
) -> CircleTrack:
    targets = np.stack(
        (centre[0] + radius * np.cos(phi), centre[1] + radius * np.sin(phi), np.full_like(phi, centre[2])),
        axis=1,
    )  # (N, 3)
    base = "report" if method in ("report", "report_pose", "report_open_loop") else "dls"
    Q = np.empty((len(phi), 6))
    for a in (0, 1):
        sel = np.flatnonzero(arc == a)
        idx = sel if a == 0 else np.concatenate(([0], sel))  # both arcs start at the start point
        if method == "report_open_loop":
            Qa = _open_loop_report(targets[idx], q_start)
        else:
            Qa, _, _ = arm_ik_track(targets[idx], q_start, method=base, tol_pos=1e-9)  # type: ignore[arg-type]
        Q[idx] = Qa
    reached = K.arm_fk(Q)[:, :3, 3]
    d = reached - centre
    plane = np.abs(d[:, 2])
    radial = np.abs(np.hypot(d[:, 0], d[:, 1]) - radius)
    return CircleTrack(
        method=method,
        q_start=q_start.copy(),
        phi=phi,
        arc=arc,
        targets=targets,
        q=Q,
        reached=reached,
        plane_dev_max=float(plane.max()),
        radial_dev_max=float(radial.max()),
        circle_dev_max=float(np.hypot(plane, radial).max()),
        track_err_max=float(np.linalg.norm(reached - targets, axis=1).max()),
        in_range=bool((Q >= ARM_LOWER).all() and (Q <= ARM_UPPER).all()),
        q_min=Q.min(axis=0),
        q_max=Q.max(axis=0),
    )


def report_circle(n_points: int = 3600, *, include_report_pose: bool = True) -> CircleResult:
    """Track the report's circle (see the module docstring) with ``n_points`` targets in all.

    Tracks: ``"report"`` and ``"dls"`` from the in-range start (the other elbow branch of the report's
    start point); with ``include_report_pose`` also ``"report_pose"`` (the report's method from the
    report's own start pose, no limits) and ``"report_open_loop"`` (the report's update as printed,
    without error feedback, from the in-range start).
    """
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 8:
        raise GantryValueError(f"n_points must be an integer >= 8; got {n_points!r}")
    centre, radius, p_start = circle_geometry()
    branches = arm_ik_analytic(p_start, REPORT_START_Q)  # nearest the report's pose first
    # the elbow branch with theta3 > 0 and theta1 = 0: same start point, in range all the way
    q_in = next(b for b in branches if b[2] > 0.0 and abs(b[0]) < 1e-9)
    phi, arc = _arcs(int(n_points), centre, radius)
    tracks = {m: _track(m, q_in, phi, arc, centre, radius) for m in ("report", "dls")}
    if include_report_pose:
        tracks["report_pose"] = _track("report_pose", REPORT_START_Q.copy(), phi, arc, centre, radius)
        tracks["report_open_loop"] = _track("report_open_loop", q_in, phi, arc, centre, radius)
    return CircleResult(centre=centre, radius=radius, handling=CIRCLE_HANDLING, tracks=tracks)


# ----------------------------------------------------------------------------------------------
# The straight line across the floor
# ----------------------------------------------------------------------------------------------
def floor_line(n_points: int = 1001, *, height: float = 0.05, reach_margin: float = 0.05) -> LineResult:
    """Track a straight tcp line, gripper down at ``height`` [m], corner to corner, with gantry_ik.

    Corners: (Q_LOWER[girder_x] - reach_margin, Q_LOWER[crab_y] - reach_margin, height) to
    (Q_UPPER[girder_x] + reach_margin, Q_UPPER[crab_y] + reach_margin, height) [m], i.e. the gantry at
    both ends of its travel and the arm reaching ``reach_margin`` further out along x and y.
    """
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise GantryValueError(f"n_points must be an integer >= 2; got {n_points!r}")
    for name, v in (("height", height), ("reach_margin", reach_margin)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise GantryValueError(f"{name} must be a finite number [m]; got {v!r}")
    start = np.array([Q_LOWER[0] - reach_margin, Q_LOWER[1] - reach_margin, height])
    end = np.array([Q_UPPER[0] + reach_margin, Q_UPPER[1] + reach_margin, height])
    s = np.linspace(0.0, 1.0, int(n_points))
    targets = start + s[:, None] * (end - start)  # (N, 3)
    T = np.tile(np.eye(4), (len(s), 1, 1))
    T[:, :3, :3] = R_WORLD_TCP_DOWN
    T[:, :3, 3] = targets
    Q = np.empty((len(s), 8))
    q_prev = Q_HOME.copy()
    ok = True
    for k in range(len(s)):
        res = gantry_ik(T[k], q_prev)
        ok &= res.converged
        Q[k] = q_prev = np.array(res.q)
    Tr = K.fk(Q)
    reached = Tr[:, :3, 3]
    u = (end - start) / np.linalg.norm(end - start)
    rel = reached - start
    perp = rel - (rel @ u)[:, None] * u
    rot = max(rotation_error(R_WORLD_TCP_DOWN, R) for R in Tr[:, :3, :3])
    return LineResult(
        start=start,
        end=end,
        targets=targets,
        q=Q,
        reached=reached,
        line_dev_max=float(np.linalg.norm(perp, axis=1).max()),
        track_err_max=float(np.linalg.norm(reached - targets, axis=1).max()),
        rot_err_max=float(rot),
        max_joint_step=float(np.abs(np.diff(Q, axis=0)).max()) if len(s) > 1 else 0.0,
        converged_all=bool(ok),
        in_range=bool((Q >= Q_LOWER).all() and (Q <= Q_UPPER).all()),
    )


# ----------------------------------------------------------------------------------------------
# Files and figures
# ----------------------------------------------------------------------------------------------
def _atomic_savefig(fig, path: Path) -> Path:  # noqa: ANN001
    return savefig_atomic(fig, path, dpi=120)


def _figure(size: tuple[float, float]):  # noqa: ANN202
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # Agg, no pyplot, no window
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def plot_circle(result: CircleResult, out_dir: str | os.PathLike[str], method: str = "dls") -> list[Path]:
    """Figures like the report's 8 (x-y) and 9 (3D), and the deviation along the path; PNG paths."""
    out = Path(out_dir)
    tr = result.tracks[method]
    mm = 1e3
    c, r = result.centre, result.radius
    t = np.linspace(0.0, 2.0 * math.pi, 721)
    paths = []

    fig = _figure((6.0, 6.0))
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(mm * (c[0] + r * np.cos(t)), mm * (c[1] + r * np.sin(t)), "k--", lw=1, label="circle to draw")
    for a, col, lab in ((0, "tab:blue", "arc 1 (counter-clockwise)"), (1, "tab:orange", "arc 2 (clockwise)")):
        sel = tr.arc == a
        ax.plot(mm * tr.reached[sel, 0], mm * tr.reached[sel, 1], ".", color=col, ms=2, label=lab)
    ax.plot(mm * tr.reached[0, 0], mm * tr.reached[0, 1], "ko", label="start")
    ax.plot(mm * c[0], mm * c[1], "k+", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x0 [mm]")
    ax.set_ylabel("y0 [mm]")
    ax.set_title(f"Frame 6 origin in frame 0 ({method}), radial dev. max {tr.radial_dev_max:.1e} m")
    ax.legend(loc="upper right", fontsize=8)
    paths.append(_atomic_savefig(fig, out / "circle_2d.png"))

    fig = _figure((7.0, 6.0))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.plot(mm * (c[0] + r * np.cos(t)), mm * (c[1] + r * np.sin(t)), mm * np.full_like(t, c[2]), "k--", lw=1)
    ax.plot(mm * tr.reached[:, 0], mm * tr.reached[:, 1], mm * tr.reached[:, 2], ".", ms=2)
    ax.set_xlabel("x0 [mm]")
    ax.set_ylabel("y0 [mm]")
    ax.set_zlabel("z0 [mm]")
    ax.set_zlim(mm * c[2] - 1.0, mm * c[2] + 1.0)
    ax.set_title(f"3D ({method}): plane dev. max {tr.plane_dev_max:.1e} m (report: 5e-5 m)")
    paths.append(_atomic_savefig(fig, out / "circle_3d.png"))

    fig = _figure((8.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for name, trk in result.tracks.items():
        d = trk.reached - c
        dev = np.hypot(np.abs(d[:, 2]), np.abs(np.hypot(d[:, 0], d[:, 1]) - r))
        order = np.argsort(np.unwrap(trk.phi))
        ax.semilogy(np.degrees(trk.phi[order]), np.maximum(dev[order], 1e-16), ".", ms=2, label=name)
    ax.axhline(TOLERANCE, color="r", lw=1, label="1 um")
    ax.axhline(5e-5, color="k", lw=1, ls=":", label="report, 0.05 mm")
    ax.set_xlabel("angle on the circle [deg]")
    ax.set_ylabel("distance from the circle [m]")
    ax.legend(fontsize=8)
    paths.append(_atomic_savefig(fig, out / "circle_deviation.png"))
    return paths


def plot_line(result: LineResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Top view of the tcp line and the gantry's path, and the deviation along it; PNG paths."""
    from gantry_env.model.constants import GIRDER_LENGTH, RUNWAY_LENGTH

    out = Path(out_dir)
    fig = _figure((12.0, 5.0))
    ax = fig.add_subplot(1, 2, 1)
    L, W = RUNWAY_LENGTH / 2, GIRDER_LENGTH / 2
    ax.plot([-L, L, L, -L, -L], [-W, -W, W, W, -W], "k-", lw=1, label="frame")
    gx, gy = Q_LOWER[:2], Q_UPPER[:2]
    ax.plot(
        [gx[0], gy[0], gy[0], gx[0], gx[0]],
        [gx[1], gx[1], gy[1], gy[1], gx[1]],
        "k:",
        lw=1,
        label="gantry travel",
    )
    ax.plot(result.reached[:, 0], result.reached[:, 1], "b-", lw=2, label="tcp")
    ax.plot(result.q[:, 0], result.q[:, 1], "g--", lw=1, label="arm base (girder_x, crab_y)")
    ax.set_aspect("equal")
    ax.set_xlabel("world x [m]")
    ax.set_ylabel("world y [m]")
    ax.set_title(f"tcp line at z = {result.start[2]:.3f} m, gripper down")
    ax.legend(fontsize=8, loc="lower right")
    ax2 = fig.add_subplot(1, 2, 2)
    u = (result.end - result.start) / np.linalg.norm(result.end - result.start)
    rel = result.reached - result.start
    along = rel @ u
    perp = np.linalg.norm(rel - along[:, None] * u, axis=1)
    ax2.semilogy(along, np.maximum(perp, 1e-17), "b.", ms=2, label="distance from the line")
    ax2.axhline(TOLERANCE, color="r", lw=1, label="1 um")
    ax2.set_xlabel("distance along the line [m]")
    ax2.set_ylabel("[m]")
    ax2.set_title(f"max deviation {result.line_dev_max:.1e} m")
    ax2.legend(fontsize=8)
    return [_atomic_savefig(fig, out / "line.png")]


# ----------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gantry_env.report.validation", description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="folder for the PNG files and validation.json")
    ap.add_argument("--circle-points", type=int, default=3600, help="targets on the circle (both arcs)")
    ap.add_argument("--line-points", type=int, default=1001, help="targets on the line")
    args = ap.parse_args(argv)
    out = Path(args.out)

    circle = report_circle(args.circle_points)
    print("The report's circle (frame 6 origin in frame 0)")
    print(f"  centre {np.round(circle.centre * 1e3, 3).tolist()} mm, radius {circle.radius * 1e3:.3f} mm")
    print(f"  handling: {circle.handling}")
    print(f"  {'method':18s} {'plane dev [m]':>14s} {'radial dev [m]':>15s} {'tracking [m]':>13s}  in range")
    for name, tr in circle.tracks.items():
        print(
            f"  {name:18s} {tr.plane_dev_max:14.2e} {tr.radial_dev_max:15.2e} {tr.track_err_max:13.2e}  "
            f"{tr.in_range}  (theta2 max {math.degrees(tr.q_max[1]):.2f} deg)"
        )
    line = floor_line(args.line_points)
    print("Straight tcp line across the floor (gantry_ik)")
    print(
        f"  from {np.round(line.start, 4).tolist()} to {np.round(line.end, 4).tolist()} m, {len(line.targets)} points"
    )
    print(
        f"  max deviation from the line {line.line_dev_max:.2e} m, tracking {line.track_err_max:.2e} m, "
        f"orientation {line.rot_err_max:.2e} rad, all converged {line.converged_all}, "
        f"in range {line.in_range}"
    )
    paths = plot_circle(circle, out) + plot_line(line, out)
    js = write_json_atomic(out / "validation.json", {"circle": circle.summary(), "line": line.summary()})
    for p in (*paths, js):
        print(f"  wrote {p}")
    ok = (
        all(circle.tracks[m].circle_dev_max <= TOLERANCE and circle.tracks[m].in_range for m in ("report", "dls"))
        and line.line_dev_max <= TOLERANCE
        and line.track_err_max <= TOLERANCE
        and line.converged_all
    )
    print("PASS: both below 1 um" if ok else "FAIL: a deviation is above 1 um")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
