"""Exceptions raised by gantry-env.

Every error the library raises on bad input derives from :class:`GantryError`; each also derives
from the builtin a caller would expect (``ValueError`` for bad values and shapes, ``FileNotFoundError``
for missing files), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence


class GantryError(Exception):
    """Base class of every gantry-env error."""


class GantryValueError(GantryError, ValueError):
    """An argument had the wrong shape, type, range or value (NaN/inf included)."""


class GantryAssetError(GantryError, FileNotFoundError):
    """A model file could not be found or loaded."""


class GantryModelError(GantryError, RuntimeError):
    """The MuJoCo model lacks an element the library expects (a named joint, site, actuator)."""


def did_you_mean(unknown: Iterable[object], valid: Iterable[object]) -> str:
    """`` (did you mean 'control_type' for 'contrl_type'?)`` for the unknown names close to a valid one
    (:func:`difflib.get_close_matches`), else ``""``."""
    choices = [str(v) for v in valid]
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(str(name), choices, n=3, cutoff=0.6)
        if close:
            hints.append(f"{' or '.join(repr(c) for c in close)} for {str(name)!r}")
    return f" (did you mean {'; '.join(hints)}?)" if hints else ""


def unknown_names(what: str, unknown: Iterable[object], valid: Sequence[object], where: str = "") -> GantryValueError:
    """The error for names that are not among ``valid``: ``unknown <what> [...]<where> (did you mean ...?);
    valid: [...]`` (``valid: none`` for an empty ``valid``)."""
    names = sorted(str(u) for u in unknown)
    hint = did_you_mean(names, valid)
    return GantryValueError(f"unknown {what} {names}{where}{hint}; valid: {list(valid) or 'none'}")
