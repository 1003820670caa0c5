"""A curriculum over the reset distribution: training starts on near boxes and goals and widens as success rises.

In a hyperparameter entry (``train/hyperparams/<algo>.yml``), the name of one of :data:`PRESETS`
(``curriculum: pick_and_place``) or a mapping of the same form::

    curriculum:
      window: 200         # training episodes whose success rate decides
      advance_at: 0.5     # next stage once that rate reaches this
      stages:             # the env's set_reset_distribution arguments of each stage, easiest first
        - {object_region: [[0.05, -0.15], [0.35, 0.15]], goal_separation: [0.08, 0.15], object_yaw_range: [-0.2, 0.2]}

After the last listed stage comes the id's registered distribution (all arguments left to their
defaults), where training then stays. Only the training env follows the curriculum: validation and
the held-out evaluation always run on the registered distribution. The stage in force is saved in the
run's checkpoint state (``--resume`` goes on from it) and in every ``curve.json`` row.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

from gantry_env.errors import GantryError

KEYS = ("window", "advance_at", "stages")
#: named curricula. pick_and_place: the box first within 15 cm of the point under the gripper's home
#: position (x 0.2 m), lined up with the gripper within 0.2 rad, and the goal 8-15 cm from it; then a
#: 1.0 x 0.7 m region, any of the box's distinct yaws (a quarter turn looks the same: +-pi/4) and
#: 10-40 cm; then the whole floor and 30 cm-1 m; then the registered distribution (the whole floor,
#: any yaw, 0.5 m and more)
PRESETS: dict[str, dict[str, Any]] = {
    "pick_and_place": {
        "window": 200,
        "advance_at": 0.5,
        "stages": [
            {
                "object_region": [[0.05, -0.15], [0.35, 0.15]],
                "goal_separation": [0.08, 0.15],
                "object_yaw_range": [-0.2, 0.2],
            },
            {
                "object_region": [[-0.3, -0.35], [0.7, 0.35]],
                "goal_separation": [0.1, 0.4],
                "object_yaw_range": [-0.7854, 0.7854],
            },
            {"goal_separation": [0.3, 1.0]},
        ],
    },
}
#: the held share of every stage of ``pick_and_place_held``
HELD_SHARE = 0.5
# pick_and_place's stages with half the episodes starting with the box held (the HER paper's start for
# pick-and-place), then the registered distribution with them; a held start needs a median 22 steps,
# and the stage advances once 70 % succeed, so at least 40 % of the other half, picked up from the floor
PRESETS["pick_and_place_held"] = {
    "window": PRESETS["pick_and_place"]["window"],
    "advance_at": 0.7,
    "stages": [{**s, "held_start_probability": HELD_SHARE} for s in [*PRESETS["pick_and_place"]["stages"], {}]],
}


class CurriculumError(ValueError):
    """A curriculum entry that cannot be followed (reported before any training)."""


class Curriculum:
    """Stages of the reset distribution, advanced on the success rate of the last ``window`` episodes."""

    def __init__(self, config: Mapping[str, Any] | str, stage: int = 0) -> None:
        if isinstance(config, str):
            if config not in PRESETS:
                raise CurriculumError(f"unknown curriculum {config!r}; named ones: {list(PRESETS)}")
            config = PRESETS[config]
        if not isinstance(config, Mapping):
            raise CurriculumError(
                f"curriculum must be a name of {list(PRESETS)} or a mapping with keys {list(KEYS)}; got {config!r}"
            )
        unknown = sorted(set(config) - set(KEYS))
        if unknown:
            raise CurriculumError(f"unknown curriculum key(s) {unknown}; valid: {list(KEYS)}")
        window, advance_at, stages = config.get("window", 100), config.get("advance_at", 0.5), config.get("stages")
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise CurriculumError(f"curriculum window must be a positive integer (episodes); got {window!r}")
        if isinstance(advance_at, bool) or not isinstance(advance_at, int | float) or not 0.0 < advance_at <= 1.0:
            raise CurriculumError(f"curriculum advance_at must be a success rate in (0, 1]; got {advance_at!r}")
        if not isinstance(stages, list) or not stages or not all(isinstance(s, Mapping) for s in stages):
            raise CurriculumError(f"curriculum stages must be a non-empty list of mappings; got {stages!r}")
        #: the stages, the registered distribution ({}) last
        self.stages: list[dict[str, Any]] = [dict(s) for s in stages] + [{}]
        if isinstance(stage, bool) or not isinstance(stage, int) or not 0 <= stage < len(self.stages):
            raise CurriculumError(f"curriculum stage must be 0..{len(self.stages) - 1}; got {stage!r}")
        self.window = window
        self.advance_at = float(advance_at)
        self.stage = stage
        self.recent: deque[float] = deque(maxlen=window)

    @property
    def last(self) -> bool:
        return self.stage == len(self.stages) - 1

    def check(self, env: Any) -> None:
        """Every stage set once on the training env (a bad one raises, naming it), then the current one."""
        for k, s in enumerate(self.stages):
            try:
                env.env_method("set_reset_distribution", **s)
            except GantryError as e:
                raise CurriculumError(f"curriculum stage {k} {s}: {e}") from None
        self.apply(env)

    def apply(self, env: Any) -> None:
        env.env_method("set_reset_distribution", **self.stages[self.stage])

    def record(self, success: float) -> bool:
        """One training episode's end; True when the curriculum moves to its next stage."""
        self.recent.append(float(success))
        if self.last or len(self.recent) < self.window or sum(self.recent) / self.window < self.advance_at:
            return False
        self.stage += 1
        self.recent.clear()
        return True
