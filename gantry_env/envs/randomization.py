"""Domain randomisation: named ranges, drawn per world at each reset from the env's seeded generator.

``GantryEnv(randomize=True)`` (every range at its default), ``randomize={"object_mass": (0.5, 2.0)}``
(only the named ranges, each ``(low, high)``), or ``randomize=None`` / ``False`` (off, the default).
The table :data:`RANGES` is the one list: name, default range, unit, what it changes and why.

How it is applied (robosuite's ``DomainRandomizationWrapper`` does the same): the model's nominal
values are kept when the env is built; every reset first restores them, then draws each range once
from ``env.np_random`` (in the table's order) and scales that world's own ``MjModel`` (one model per
env: a vector env's worlds never share one); after changing masses and inertias it calls
``mujoco.mj_setConst``, as MuJoCo's documentation asks for changes of ``body_mass``/``body_inertia``
(without it, a 4x box mass made 14 of 15 episodes unstable). The draws of the current episode are in
``env.unwrapped.randomization``. Rewards and infos are computed from the true state (observation
noise is added to the returned observation only, drawn from ``env.np_random`` at each step).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from gantry_env.envs.observation import ObsLayout
from gantry_env.errors import GantryValueError, unknown_names
from gantry_env.model import constants as C

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Range:
    """One randomised quantity: drawn uniform in [low, high] (an integer range for ``integer``)."""

    name: str
    low: float
    high: float
    unit: str
    what: str
    why: str
    integer: bool = False


#: the ranges, in the order they are drawn; ``randomize=True`` uses these defaults
RANGES: tuple[Range, ...] = (
    Range("object_mass", 0.5, 2.0, "x nominal", "mass of every box, its inertia scaled alike (the same size)",
          "the report does not fix the material handled: hollow and full boxes"),
    Range("object_friction", 0.6, 1.4, "x nominal", "sliding friction of every box (with the floor and other boxes)",
          "floor and box surfaces differ across a shop floor"),
    Range("pad_friction", 0.8, 1.2, "x nominal", "sliding friction of the fingertip pads on the boxes",
          "pad wear and dust"),
    Range("servo_kp", 0.95, 1.05, "x nominal", "position gain of each servo (one draw per actuator)",
          "tuning tolerance of the drives"),
    Range("servo_kv", 0.95, 1.05, "x nominal", "velocity (damping) gain of each servo (one draw per actuator)",
          "tuning tolerance of the drives"),
    Range("force_limit", 0.85, 1.0, "x nominal", "force/torque limit of each joint (one draw per joint)",
          "drives below their rating (temperature, supply)"),
    Range("action_latency", 0, 0, "control steps", "the action applied is the one given this many steps before",
          "controller, bus and drive delays; (0, 2) is 0-80 ms. Default 0: the scripted experts (proportional "
          "laws on the observed targets) oscillate with any delay (0 of 10 episodes at 1-2 steps)", integer=True),
    Range("obs_noise", 0.0, 1.0, "x OBS_NOISE_STD", "scale of Gaussian noise on the measured observation fields",
          "encoder and camera-tracking noise"),
)  # fmt: skip
RANGE_NAMES = tuple(r.name for r in RANGES)
#: standard deviation of the observation noise at scale 1, per observation field (fields not named are exact)
OBS_NOISE_STD: dict[str, float] = {
    "q": 0.0005,  # [m, rad] encoders
    "qd": 0.005,  # [m/s, rad/s]
    "tcp_pos": 0.0005,  # [m]
    "tcp_vel": 0.005,  # [m/s]
    "object_pos": 0.001,  # [m] tracking of the box
    "object_linvel": 0.01,  # [m/s]
    "object_angvel": 0.05,  # [rad/s]
    "object_rel_tcp": 0.001,  # [m]
}


def check_randomize(randomize: Any) -> dict[str, tuple[float, float]]:
    """The ranges to draw, by name: ``True`` -> every default, a mapping -> those named (checked), off -> {}."""
    if randomize is None or randomize is False:
        return {}
    defaults = {r.name: (float(r.low), float(r.high)) for r in RANGES}
    if randomize is True:
        return defaults
    if not isinstance(randomize, Mapping):
        raise GantryValueError(
            f"randomize must be None, True or a dict of name -> (low, high); got {type(randomize).__name__}"
        )
    unknown = sorted(set(randomize) - set(defaults))
    if unknown:
        raise unknown_names("randomize range(s)", unknown, RANGE_NAMES)
    out = {}
    for r in RANGES:
        if r.name not in randomize:
            continue
        v = randomize[r.name]
        try:
            lo, hi = (float(x) for x in v)
        except (TypeError, ValueError):
            raise GantryValueError(f"randomize[{r.name!r}] must be (low, high) [{r.unit}]; got {v!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise GantryValueError(f"randomize[{r.name!r}] needs finite low <= high [{r.unit}]; got {v!r}")
        if r.unit.startswith("x") and lo < 0.0:
            raise GantryValueError(f"randomize[{r.name!r}] is a scale factor: low must be >= 0; got {v!r}")
        if r.integer and not (lo.is_integer() and hi.is_integer() and lo >= 0):
            raise GantryValueError(f"randomize[{r.name!r}] must be whole numbers of {r.unit} >= 0; got {v!r}")
        out[r.name] = (lo, hi)
    return out


class DomainRandomizer:
    """Nominal values of one world's model, and their randomised copies drawn at each reset."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, ranges: Mapping[str, tuple[float, float]],
                 obs: ObsLayout) -> None:  # fmt: skip
        self.model, self.data = model, data
        self.ranges = dict(ranges)
        body_of = model.geom_bodyid
        names = [model.body(i).name for i in range(model.nbody)]
        # the boxes: free bodies named C.BODY_OBJECT (+ suffix) by the tasks
        boxes = [i for i, n in enumerate(names) if n == C.BODY_OBJECT or n.startswith(C.BODY_OBJECT + "_")]
        self.boxes = np.array(boxes, dtype=int)
        self.box_geoms = np.flatnonzero(np.isin(body_of, self.boxes))
        self.pad_pairs = np.array(
            [p for p in range(model.npair) if model.pair(p).name.startswith(C.PAD_GEOMS)], dtype=int
        )
        self.limited = np.flatnonzero(model.jnt_actfrclimited)
        self.nominal = {
            "body_mass": model.body_mass.copy(),
            "body_inertia": model.body_inertia.copy(),
            "geom_friction": model.geom_friction.copy(),
            "pair_friction": model.pair_friction.copy(),
            "gainprm": model.actuator_gainprm.copy(),
            "biasprm": model.actuator_biasprm.copy(),
            "jnt_actfrcrange": model.jnt_actfrcrange.copy(),
        }
        self.noise_std = np.zeros(obs.size)  # (obs size,) at scale 1
        for name, std in OBS_NOISE_STD.items():
            if name in obs:
                self.noise_std[obs[name]] = std
        self.values: dict[str, Any] = {}
        self.latency = 0  # [control steps]
        self.noise_scale = 0.0

    def restore(self) -> None:
        """The model's nominal values (what it was built with)."""
        m, nom = self.model, self.nominal
        m.body_mass[:] = nom["body_mass"]
        m.body_inertia[:] = nom["body_inertia"]
        m.geom_friction[:] = nom["geom_friction"]
        m.pair_friction[:] = nom["pair_friction"]
        m.actuator_gainprm[:] = nom["gainprm"]
        m.actuator_biasprm[:] = nom["biasprm"]
        m.jnt_actfrcrange[:] = nom["jnt_actfrcrange"]

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """Restore the nominal model, draw every range (table order) and apply it; returns the draws."""
        self.restore()
        m, nom = self.model, self.nominal
        values: dict[str, Any] = {}
        for r in RANGES:
            if r.name not in self.ranges:
                continue
            lo, hi = self.ranges[r.name]
            if r.name == "object_mass":
                f = float(rng.uniform(lo, hi))
                m.body_mass[self.boxes] = nom["body_mass"][self.boxes] * f
                m.body_inertia[self.boxes] = nom["body_inertia"][self.boxes] * f  # same size: inertia ~ mass
                values[r.name] = f
            elif r.name == "object_friction":
                f = float(rng.uniform(lo, hi))
                m.geom_friction[self.box_geoms, 0] = nom["geom_friction"][self.box_geoms, 0] * f
                values[r.name] = f
            elif r.name == "pad_friction":
                f = float(rng.uniform(lo, hi))
                m.pair_friction[self.pad_pairs, :2] = nom["pair_friction"][self.pad_pairs, :2] * f
                values[r.name] = f
            elif r.name == "servo_kp":
                kp = rng.uniform(lo, hi, m.nu)  # (nu,)
                m.actuator_gainprm[:, 0] = nom["gainprm"][:, 0] * kp
                m.actuator_biasprm[:, 1] = nom["biasprm"][:, 1] * kp
                values[r.name] = kp.tolist()
            elif r.name == "servo_kv":
                kv = rng.uniform(lo, hi, m.nu)  # (nu,)
                m.actuator_biasprm[:, 2] = nom["biasprm"][:, 2] * kv
                values[r.name] = kv.tolist()
            elif r.name == "force_limit":
                fl = rng.uniform(lo, hi, len(self.limited))  # (joints with a force limit,)
                m.jnt_actfrcrange[self.limited] = nom["jnt_actfrcrange"][self.limited] * fl[:, None]
                values[r.name] = fl.tolist()
            elif r.name == "action_latency":
                values[r.name] = int(rng.integers(int(lo), int(hi) + 1))
            elif r.name == "obs_noise":
                values[r.name] = float(rng.uniform(lo, hi))
        if "object_mass" in values:
            mujoco.mj_setConst(m, self.data)  # masses and inertias changed: MuJoCo's derived constants
        self.latency = int(values.get("action_latency", 0))
        self.noise_scale = float(values.get("obs_noise", 0.0))
        self.values = values
        return values

    def noise(self, rng: np.random.Generator) -> FloatArray | None:
        """(obs size,) noise to add to this step's observation, or None without noise."""
        if self.noise_scale == 0.0:
            return None
        return rng.normal(0.0, 1.0, self.noise_std.shape) * (self.noise_std * self.noise_scale)


__all__ = ["OBS_NOISE_STD", "RANGES", "RANGE_NAMES", "DomainRandomizer", "Range", "check_randomize"]
