"""Observation layouts: named slices with their bounds, declared once and read by name everywhere.

The robot declares its part (:data:`gantry_env.envs.robot.ROBOT_OBS`); a task declares the whole
vector as ``ROBOT_OBS + ObsLayout(<its fields>)``. The env builds its observation space from the
layout, fills the vector by name, and the scripted policies and the training code read it by name:
no offset arithmetic anywhere else.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gantry_env.errors import GantryValueError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ObsField:
    """One named part of the observation: ``size`` numbers within [low, high] (scalars or (size,) arrays)."""

    name: str
    size: int
    low: Any
    high: Any
    unit: str = ""
    doc: str = ""


class ObsLayout:
    """An ordered list of :class:`ObsField`; ``layout["name"]`` is the field's slice of the whole vector."""

    def __init__(self, fields: Sequence[ObsField]) -> None:
        self.fields: tuple[ObsField, ...] = tuple(fields)
        names = [f.name for f in self.fields]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise GantryValueError(f"observation fields must have unique names; repeated: {dup}")
        self.slices: dict[str, slice] = {}
        lows, highs, start = [], [], 0
        for f in self.fields:
            if f.size < 0:
                raise GantryValueError(f"observation field {f.name!r} has a negative size {f.size}")
            self.slices[f.name] = slice(start, start + f.size)
            lows.append(np.broadcast_to(np.asarray(f.low, dtype=np.float64), (f.size,)))
            highs.append(np.broadcast_to(np.asarray(f.high, dtype=np.float64), (f.size,)))
            start += f.size
        self.size = start
        self.low: FloatArray = np.concatenate(lows) if lows else np.zeros(0)  # (size,)
        self.high: FloatArray = np.concatenate(highs) if highs else np.zeros(0)  # (size,)
        if np.any(self.low > self.high):
            raise GantryValueError("every observation field needs low <= high")

    def __add__(self, other: ObsLayout) -> ObsLayout:
        return ObsLayout(self.fields + other.fields)

    def __getitem__(self, name: str) -> slice:
        try:
            return self.slices[name]
        except KeyError:
            raise GantryValueError(f"no observation field {name!r}; fields: {list(self.slices)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.slices

    def __iter__(self) -> Iterator[ObsField]:
        return iter(self.fields)

    def get(self, obs: Any, name: str) -> FloatArray:
        """The field ``name`` of an observation vector or batch (..., size) (a view)."""
        return np.asarray(obs)[..., self[name]]

    def markdown(self) -> str:
        """A Markdown table of the layout (index range, field, unit, meaning)."""
        rows = ["| index | field | unit | meaning |", "| --- | --- | --- | --- |"]
        for f in self.fields:
            s = self.slices[f.name]
            idx = f"{s.start}" if f.size == 1 else f"{s.start}–{s.stop - 1}"
            rows.append(f"| {idx} | `{f.name}` | {f.unit} | {f.doc} |")
        return "\n".join(rows)
