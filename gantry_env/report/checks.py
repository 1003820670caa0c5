"""The report's forward-kinematics checks, as data, and a table comparing them with :mod:`kinematics`.

Source: the report's "Forward kinematics validation" (five checks) and its inverse-kinematics start
pose, restated in ``docs/robot.md`` (the report's FK checks). Positions are those of frame 6's
origin (the wrist centre) in DH frame 0, in millimetres, as the report's *geometric* checks give
them (a2 = 102.52 mm, which holds). The report's printed program outputs used a2 = 102.5 mm and so
read 0.02 mm lower in places (270.99, 244.99, 128.5, 203.255, 126.75); they are kept here too, as
``printed_mm``, to show the difference.

Rotations: the report printed T06 for every check. the report states two of them in its text (checks 1 and 4); the
printed rotations of checks 2 and 3 are recorded too. The matrix printed for check 5 is a copy of
check 4's (its translation column reads (0, 11.5, 270.99), not the position the report gives next to
it); its rotation happens to be the right one for theta1 = 90 deg as well, but it is not used.

``python -m gantry_env.report.checks`` prints the table in Markdown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gantry_env.kinematics import arm_fk

_PI = np.pi


@dataclass(frozen=True)
class FKCheck:
    """One of the report's checks: arm joint values theta'_1..6 [rad] and the position of frame 6's
    origin in frame 0 [mm] (``position_mm``: the report's geometric value; ``printed_mm``: its program's
    printed output, a2 = 102.5 mm); ``rotation``: the printed R06 where the report gives one."""

    name: str
    q: tuple[float, float, float, float, float, float]  # [rad]
    q_text: str
    position_mm: tuple[float, float, float]  # [mm] in frame 0
    printed_mm: tuple[float, float, float]  # [mm] in frame 0
    rotation: tuple[tuple[float, ...], ...] | None = None  # (3, 3), R06


REPORT_FK_CHECKS: tuple[FKCheck, ...] = (
    FKCheck(
        "check 1 (zero pose)",
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        "0, 0, 0, 0, 0, 0",
        (0.0, 11.5, 271.01),
        (0.0, 11.5, 270.99),
        ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    ),
    FKCheck(
        "check 2",
        (0.0, _PI / 2, 0.0, 0.0, 0.0, 0.0),
        "0, π/2, 0, 0, 0, 0",
        (245.01, 11.5, 26.0),
        (244.99, 11.5, 26.0),
        ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ),
    FKCheck(
        "check 3",
        (0.0, 0.0, _PI / 2, 0.0, 0.0, 0.0),
        "0, 0, π/2, 0, 0, 0",
        (142.49, 11.5, 128.52),
        (142.49, 11.5, 128.5),
        ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ),
    FKCheck(
        "check 4",
        (0.0, 0.0, 0.0, _PI / 2, 0.0, 0.0),
        "0, 0, 0, π/2, 0, 0",
        (0.0, 11.5, 271.01),
        (0.0, 11.5, 270.99),
        ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    ),
    FKCheck(
        "check 5",
        (_PI / 2, 0.0, 0.0, 0.0, 0.0, 0.0),
        "π/2, 0, 0, 0, 0, 0",
        (-11.5, 0.0, 271.01),
        (-11.5, 0.0, 270.99),
        None,  # the printed T06 is a copy of check 4's
    ),
    FKCheck(
        "IK start pose",
        (0.0, _PI / 2, -_PI / 4, _PI / 4, 0.0, 0.0),
        "0, π/2, −π/4, π/4, 0, 0",
        (203.28, 11.5, 126.76),
        (203.255, 11.5, 126.75),
    ),
)

#: The five FK checks (without the IK start pose).
FIVE_CHECKS: tuple[FKCheck, ...] = REPORT_FK_CHECKS[:5]
IK_START_POSE: FKCheck = REPORT_FK_CHECKS[5]

#: The two rotations the report states: R06 at the zero pose and with theta'_4 = 90 deg.
SPEC_ROTATIONS: dict[str, tuple[tuple[float, ...], ...]] = {
    c.name: c.rotation for c in (REPORT_FK_CHECKS[0], REPORT_FK_CHECKS[3]) if c.rotation is not None
}


@dataclass(frozen=True)
class FKCheckRow:
    """One row of :func:`fk_check_table`; positions [mm] in frame 0."""

    check: FKCheck
    computed_mm: np.ndarray  # (3,)
    difference_mm: np.ndarray  # (3,) computed - report (geometric)
    rotation_computed: np.ndarray  # (3, 3)
    rotation_error: float | None  # max |R_computed - R_printed|, None where none was printed

    @property
    def max_abs_difference_mm(self) -> float:
        return float(np.abs(self.difference_mm).max())


def fk_check_table(checks: tuple[FKCheck, ...] = REPORT_FK_CHECKS) -> list[FKCheckRow]:
    """(joint values, report position, computed position, difference) for every check."""
    q = np.array([c.q for c in checks])  # (n, 6)
    T06 = arm_fk(q)  # (n, 4, 4)
    rows = []
    for c, T in zip(checks, T06, strict=True):
        p_mm = T[:3, 3] * 1000.0
        R = T[:3, :3]
        err = None if c.rotation is None else float(np.abs(R - np.array(c.rotation)).max())
        rows.append(FKCheckRow(c, p_mm, p_mm - np.array(c.position_mm), R, err))
    return rows


def _fmt(v: np.ndarray | tuple[float, ...], nd: int = 2) -> str:
    return "(" + ", ".join(f"{float(x) + 0.0:.{nd}f}" for x in v) + ")"


def fk_check_markdown(rows: list[FKCheckRow] | None = None) -> str:
    """The table of :func:`fk_check_table` in Markdown."""
    rows = fk_check_table() if rows is None else rows
    lines = [
        "| check | θ'1..θ'6 | report (mm) | report's printed output, a2 = 102.5 (mm) | computed (mm) "
        "| max abs diff (mm) | R06 vs printed |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        rot = "—" if r.rotation_error is None else f"max err {r.rotation_error:.1e}"
        lines.append(
            f"| {r.check.name} | {r.check.q_text} | {_fmt(r.check.position_mm)} "
            f"| {_fmt(r.check.printed_mm, 3)} | {_fmt(r.computed_mm, 3)} | {r.max_abs_difference_mm:.4f} "
            f"| {rot} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(fk_check_markdown(), end="")
