"""Exceptions raised by gantry-env.

Every error the library raises on bad input derives from :class:`GantryError`; each also derives
from the builtin a caller would expect (``ValueError`` for bad values and shapes, ``FileNotFoundError``
for missing files), so ``except ValueError`` keeps working.
"""

from __future__ import annotations


class GantryError(Exception):
    """Base class of every gantry-env error."""


class GantryValueError(GantryError, ValueError):
    """An argument had the wrong shape, type, range or value (NaN/inf included)."""


class GantryAssetError(GantryError, FileNotFoundError):
    """A model file could not be found or loaded."""


class GantryModelError(GantryError, RuntimeError):
    """The MuJoCo model lacks an element the library expects (a named joint, site, actuator)."""
