"""README.md's tables as data, for the tests that hold the README to what the code does.

``readme_table(heading)`` returns the first Markdown table under a heading as a list of rows
({column header: cell text}); ``printed_number(cell)`` reads a number as README prints it, with the
half unit of its last printed digit, so a test can ask "does the measured value, rounded as README
rounds it, read as README's text?" without restating README's numbers.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import NamedTuple

README = Path(__file__).resolve().parents[1] / "README.md"

# "105 000", "2000", "0.212", "-0.5", "−1": a digit group separated by spaces, or a plain number.
_NUMBER = re.compile(r"[-−]?(?:\d{1,3}(?: \d{3})+|\d+)(?:\.\d+)?")


class Printed(NamedTuple):
    """A number as printed: its value (in the unit the caller asked for) and half a unit of its last digit."""

    value: float
    half_unit: float

    def holds(self, measured: float, slack: float = 1e-3) -> bool:
        """True if ``measured`` rounds to the printed text: within half a unit of the last printed digit.

        ``slack`` (a fraction of that half unit, default 0.1 %) lets a value that sits on the rounding
        tie (47.49999 mm printed "48 mm", a settling time of 0.2125 s printed "0.212 s") read as printed.
        """
        return abs(measured - self.value) <= self.half_unit * (1.0 + slack)

    def check(self, measured: float, what: str) -> None:
        """Assert :meth:`holds`, saying what was measured and what README prints."""
        assert self.holds(measured), (
            f"{what}: measured {measured:.6g}, README prints {self.value:.6g} (+-{self.half_unit:.2g})"
        )


@cache
def readme_lines() -> tuple[str, ...]:
    """README.md's lines, read once."""
    return tuple(README.read_text(encoding="utf-8").splitlines())


def table_cells(line: str) -> list[str]:
    """The cells of a README table row, stripped of spaces and of the backticks around them."""
    return [c.strip().strip("`").strip() for c in line.strip().strip("|").split("|")]


@cache
def readme_table(heading: str) -> tuple[dict[str, str], ...]:
    """The rows of the first table after the Markdown heading whose text starts with ``heading``.

    Cells are stripped of spaces and backticks. A blank cell in the first column repeats the cell
    above it (README's continuation rows, e.g. the action table's second row per control type).
    """
    lines = readme_lines()
    start = next(
        (i for i, ln in enumerate(lines) if ln.startswith("#") and ln.lstrip("#").strip().startswith(heading)), None
    )
    assert start is not None, f"README.md has no heading starting with {heading!r}"
    i = start + 1
    while i < len(lines) and not lines[i].startswith("|"):
        assert not lines[i].startswith("#"), f"README.md: no table under {heading!r} before the next heading"
        i += 1
    header = table_cells(lines[i])
    assert set(lines[i + 1].replace("|", "").strip()) <= set("-: "), f"README.md: bad table under {heading!r}"
    rows: list[dict[str, str]] = []
    for ln in lines[i + 2 :]:
        if not ln.startswith("|"):
            break
        cells = table_cells(ln)
        assert len(cells) == len(header), f"README.md: row {ln!r} under {heading!r} has {len(cells)} cells"
        row = dict(zip(header, cells, strict=True))
        if not row[header[0]] and rows:
            row[header[0]] = rows[-1][header[0]]
        rows.append(row)
    assert rows, f"README.md: empty table under {heading!r}"
    return tuple(rows)


def readme_lines_under(heading: str) -> tuple[str, ...]:
    """README's lines after the heading whose text starts with ``heading``, up to the next heading."""
    lines = readme_lines()
    start = next(
        (i for i, ln in enumerate(lines) if ln.startswith("#") and ln.lstrip("#").strip().startswith(heading)), None
    )
    assert start is not None, f"README.md has no heading starting with {heading!r}"
    out = []
    for ln in lines[start + 1 :]:
        if ln.startswith("#"):
            break
        out.append(ln)
    return tuple(out)


def printed_numbers(cell: str, scale: float = 1.0) -> list[Printed]:
    """Every number in a cell, as printed, times ``scale`` (e.g. 1e-3 for a cell in mm)."""
    out = []
    for m in _NUMBER.finditer(cell):
        text = m.group().replace(" ", "").replace("−", "-")
        decimals = len(text.split(".")[1]) if "." in text else 0
        out.append(Printed(float(text) * scale, 0.5 * 10.0**-decimals * scale))
    return out


def printed_number(cell: str, scale: float = 1.0) -> Printed:
    """The first number in a cell, as printed (see :func:`printed_numbers`)."""
    nums = printed_numbers(cell, scale)
    assert nums, f"README.md: no number in the cell {cell!r}"
    return nums[0]


def index_range(cell: str) -> range:
    """README's index column: "0–7" -> range(0, 8), "22" -> range(22, 23)."""
    m = re.fullmatch(r"(\d+)(?:\s*[–-]\s*(\d+))?", cell.strip())
    assert m, f"README.md: {cell!r} is not an index or an index range"
    lo = int(m.group(1))
    hi = int(m.group(2)) if m.group(2) else lo
    return range(lo, hi + 1)


def obs_index(content: str) -> slice:
    """The slice of the observation vector README's "Observation space" table gives to the row whose
    content starts with ``content`` (e.g. "tcp position", "pick-and-place: box position")."""
    rows = [r for r in readme_table("Observation space") if r["content"].startswith(content)]
    assert len(rows) == 1, f"README's observation table: {len(rows)} rows start with {content!r}"
    r = index_range(rows[0]["slice"])
    return slice(r.start, r.stop)
