"""Evaluation of a policy on a gantry env: success with a confidence interval, timing, smoothness.

One function, :func:`evaluate_policy`, used by ``python -m train.evaluate`` (the CLI), by training's
periodic evaluation and by the comparison script. The policy is anything that maps an observation to
an action:

- the string ``"scripted"``: the env's scripted Jacobian-IK policy (:mod:`gantry_env.policies`);
- an object with an SB3-style ``predict(obs, state=None, episode_start=None, deterministic=True)``
  (a Stable-Baselines3 model, a scripted policy), called with ``deterministic=True``;
- a plain callable ``obs -> action``.

Model files are not read here: ``train.sb3io.load_sb3_model`` loads a Stable-Baselines3 zip (and
``python -m train.evaluate --policy PATH.zip`` does it for you); this module imports no
Stable-Baselines3 or torch.

Episode ``i`` starts from ``reset(seed=seed + i)``, so two policies evaluated with the same ``seed``
meet the same boxes and goals. Every episode runs to the registered limit (the envs never
terminate): "success at the end" is ``info["is_success"]`` on the last step (the usual
gymnasium-robotics measure and the headline number), "success at any step" whether it was ever 1.
The video of the first episode is seen from the model's ``follow`` camera by default
(:data:`gantry_env.model.constants.CAMERA_FOLLOW`: it rides on the crab and looks at the gripper).
"""

from __future__ import annotations

import inspect
import json
import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np

import gantry_env  # noqa: F401  (registers the ids)
from gantry_env.envs.robot import DEFAULT_CONTROL_TYPE
from gantry_env.errors import GantryValueError, did_you_mean
from gantry_env.fileio import atomic_path, write_atomic
from gantry_env.model.constants import CAMERA_FOLLOW
from gantry_env.registration import ENV_IDS, ENV_SPECS, check_control_type, control_types_of

if TYPE_CHECKING:
    from gantry_env.envs.vector import GantryVectorEnv

POLICY_KINDS = "policy must be 'scripted', a callable obs -> action or an object with predict()"
LOAD_HINT = "a model file is loaded first: train.sb3io.load_sb3_model, or python -m train.evaluate --policy PATH"
Z95 = 1.959963984540054  # two-sided 95 % normal quantile
#: steps-to-success percentiles reported in the distribution
PERCENTILES = (5, 25, 50, 75, 95, 99, 100)
HISTOGRAM_BINS = 10  # equal bins over [0, episode limit]


# --------------------------------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------------------------------
def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion: (low, high) in [0, 1]; (0, 1) for n = 0."""
    if n < 0 or successes < 0 or successes > n:
        raise GantryValueError(f"need 0 <= successes <= n; got successes={successes}, n={n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def _summary(values: Sequence[float]) -> dict[str, float | int | None]:
    """mean, median, p95, min, max and count of ``values`` (None where there are none)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return {"n": 0, "mean": None, "median": None, "p95": None, "min": None, "max": None}
    return {
        "n": int(v.size),
        "mean": float(v.mean()),
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "min": float(v.min()),
        "max": float(v.max()),
    }


def steps_distribution(steps: Sequence[int], limit: int, n_episodes: int | None = None) -> dict[str, Any]:
    """Distribution of steps to success against the episode ``limit``: percentiles, histogram, margins.

    ``steps``: first successful step of each episode that succeeded; ``n_episodes`` (default
    ``len(steps)``): all episodes, the denominator of ``within_fraction_of_limit``.
    """
    v = np.asarray(steps, dtype=np.float64)
    n = len(steps) if n_episodes is None else int(n_episodes)
    edges = np.linspace(0.0, float(limit), HISTOGRAM_BINS + 1)
    counts, _ = np.histogram(v, bins=edges) if v.size else (np.zeros(HISTOGRAM_BINS, dtype=int), None)
    pct = {f"p{p}": (float(np.percentile(v, p)) if v.size else None) for p in PERCENTILES}
    return {
        "limit": int(limit),
        "percentiles": pct,
        "percentiles_fraction_of_limit": {k: (x / limit if x is not None else None) for k, x in pct.items()},
        "histogram": {"edges": [float(e) for e in edges], "counts": [int(c) for c in counts]},
        # share of *all* episodes that first succeeded within 25/50/75/100 % of the limit
        "within_fraction_of_limit": {
            f"{int(f * 100)}%": (float(np.sum(v <= f * limit)) / n if n else None) for f in (0.25, 0.5, 0.75, 1.0)
        },
    }


def _grasp_summary(grasps: list[int | None]) -> dict[str, Any] | None:
    """Grasps per episode (None where the env reports no grasp): mean, share with none, histogram."""
    g = [x for x in grasps if x is not None]
    if not g:
        return None
    counts = np.bincount(np.minimum(g, 5), minlength=6)
    return {
        "mean": float(np.mean(g)),
        "never": float(np.mean([x == 0 for x in g])),
        "histogram": {(str(i) if i < 5 else "5+"): int(c) for i, c in enumerate(counts)},
    }


# --------------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------------
@dataclass
class EpisodeResult:
    """One episode's numbers."""

    seed: int
    steps: int  # steps taken (the episode limit: the envs never terminate)
    success_end: bool  # info["is_success"] on the last step
    success_any: bool  # info["is_success"] on some step
    steps_to_success: int | None  # first step (1-based) with is_success, None if never
    final_distance: float  # [m] info["distance"] on the last step (achieved to desired goal)
    tcp_path_length: float  # [m] sum over steps of |delta tcp position|
    action_abs_mean: float  # mean |a| over steps and action dimensions (after clipping to [-1, 1])
    action_smoothness: float  # mean |a_t - a_{t-1}| over steps t >= 1 and dimensions
    episode_return: float  # sum of rewards
    grasps: int | None = None  # times info["grasped"] turned true (None: the env reports no grasp)


@dataclass
class EvalResult:
    """Everything :func:`evaluate_policy` measured; ``to_dict`` is the JSON, ``to_markdown`` the table."""

    env_id: str
    control_type: str
    policy: str
    episodes: int
    seed: int
    max_episode_steps: int
    success_rate: float  # success at the end of the episode (headline)
    success_rate_ci95: tuple[float, float]
    success_any_rate: float
    success_any_rate_ci95: tuple[float, float]
    steps_to_success: dict[str, Any]
    steps_to_success_distribution: dict[str, Any]
    final_distance: dict[str, Any]
    tcp_path_length: dict[str, Any]
    action_abs_mean: float
    action_smoothness: float
    return_mean: float
    wall_time_s: float
    steps_per_s: float
    video: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # given to gym.make besides control_type
    episode_results: list[EpisodeResult] = field(default_factory=list)
    #: grasps per episode where the env reports them: {"mean", "never" (share of episodes with none),
    #: "histogram" {"0", "1", "2", ..., "5+"}: episodes}; a policy that drops and picks up again grasps more
    grasps: dict[str, Any] | None = None

    @classmethod
    def from_episodes(
        cls,
        episodes: list[EpisodeResult],
        *,
        env_id: str,
        control_type: str,
        policy: str,
        seed: int,
        max_episode_steps: int,
        wall_time_s: float,
        video: str | None = None,
        env_kwargs: Mapping[str, Any] | None = None,
    ) -> EvalResult:
        n = len(episodes)
        if n == 0:
            raise GantryValueError("no episodes to summarise")
        k_end = sum(e.success_end for e in episodes)
        k_any = sum(e.success_any for e in episodes)
        steps = [e.steps_to_success for e in episodes if e.steps_to_success is not None]
        dist = steps_distribution(steps, max_episode_steps, n)
        total_steps = sum(e.steps for e in episodes)
        return cls(
            env_id=env_id,
            control_type=control_type,
            policy=policy,
            episodes=n,
            seed=seed,
            max_episode_steps=max_episode_steps,
            success_rate=k_end / n,
            success_rate_ci95=wilson_interval(k_end, n),
            success_any_rate=k_any / n,
            success_any_rate_ci95=wilson_interval(k_any, n),
            steps_to_success=_summary(steps),
            steps_to_success_distribution=dist,
            final_distance=_summary([e.final_distance for e in episodes]),
            tcp_path_length=_summary([e.tcp_path_length for e in episodes]),
            action_abs_mean=float(np.mean([e.action_abs_mean for e in episodes])),
            action_smoothness=float(np.mean([e.action_smoothness for e in episodes])),
            return_mean=float(np.mean([e.episode_return for e in episodes])),
            wall_time_s=float(wall_time_s),
            steps_per_s=float(total_steps / wall_time_s) if wall_time_s > 0 else float("inf"),
            video=video,
            env_kwargs=dict(env_kwargs or {}),
            episode_results=list(episodes),
            grasps=_grasp_summary([e.grasps for e in episodes]),
        )

    def to_dict(self, per_episode: bool = True) -> dict[str, Any]:
        """JSON-ready dict (NaN/inf become None); ``per_episode=False`` drops the per-episode list."""
        d = asdict(self)
        d["success_rate_ci95"] = list(self.success_rate_ci95)
        d["success_any_rate_ci95"] = list(self.success_any_rate_ci95)
        if not per_episode:
            d.pop("episode_results")
        return _json_clean(d)

    def to_markdown(self) -> str:
        """A Markdown summary: one metrics table and the steps-to-success distribution."""

        def f(x: float | None, nd: int = 3) -> str:
            return "-" if x is None else f"{x:.{nd}f}"

        s, fd, pl = self.steps_to_success, self.final_distance, self.tcp_path_length
        lo, hi = self.success_rate_ci95
        alo, ahi = self.success_any_rate_ci95
        lines = [
            f"### {self.env_id} ({self.control_type}), policy `{self.policy}`",
            "",
            f"{self.episodes} episodes, seeds {self.seed}..{self.seed + self.episodes - 1}, "
            f"limit {self.max_episode_steps} steps",
            "",
            "| metric | value |",
            "|---|---|",
            f"| success at the end | {self.success_rate:.3f} (95% CI {lo:.3f}-{hi:.3f}) |",
            f"| success at any step | {self.success_any_rate:.3f} (95% CI {alo:.3f}-{ahi:.3f}) |",
            f"| steps to success: mean / median / p95 | {f(s['mean'], 1)} / {f(s['median'], 1)} / "
            f"{f(s['p95'], 1)} (of {self.max_episode_steps}) |",
            f"| final distance [m]: mean / median / p95 | {f(fd['mean'], 4)} / {f(fd['median'], 4)} / "
            f"{f(fd['p95'], 4)} |",
            f"| tcp path length [m]: mean / median | {f(pl['mean'])} / {f(pl['median'])} |",
            f"| mean \\|action\\| | {self.action_abs_mean:.3f} |",
            f"| action smoothness (mean \\|a_t - a_t-1\\|) | {self.action_smoothness:.3f} |",
            f"| mean return | {self.return_mean:.2f} |",
            f"| wall time [s] | {self.wall_time_s:.1f} ({self.steps_per_s:.0f} steps/s) |",
        ]
        g = self.grasps
        if g:
            lines.append(f"| grasps per episode: mean / share with none | {g['mean']:.2f} / {g['never']:.3f} |")
        dist = self.steps_to_success_distribution
        pct = dist["percentiles"]
        edges = dist["histogram"]["edges"]
        bins = [f"{int(a)}-{int(b)}" for a, b in zip(edges[:-1], edges[1:], strict=True)]
        lines += [
            "",
            "Steps to success (episodes that succeeded at some step):",
            "",
            "| | " + " | ".join(pct) + " |",
            "|---|" + "---|" * len(pct),
            "| steps | " + " | ".join(f(v, 0) for v in pct.values()) + " |",
            "| fraction of the limit | "
            + " | ".join(f(v, 2) for v in dist["percentiles_fraction_of_limit"].values())
            + " |",
            "",
            "| steps | " + " | ".join(bins) + " |",
            "|---|" + "---|" * HISTOGRAM_BINS,
            "| episodes | " + " | ".join(str(c) for c in dist["histogram"]["counts"]) + " |",
        ]
        if self.video:
            lines += ["", f"Video of the first episode: `{self.video}`"]
        return "\n".join(lines) + "\n"


def _json_clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# --------------------------------------------------------------------------------------------------
# atomic writing
# --------------------------------------------------------------------------------------------------
def write_results(result: EvalResult, out: str | os.PathLike[str], markdown: bool = True) -> tuple[Path, Path | None]:
    """Write ``out`` (JSON) and, if ``markdown``, ``out`` with suffix ``.md`` beside it; both atomic."""
    out = Path(out)
    json_path = write_atomic(out, json.dumps(result.to_dict(), indent=2) + "\n")
    md_path = write_atomic(out.with_suffix(".md"), result.to_markdown()) if markdown else None
    return json_path, md_path


def ffmpeg_available() -> bool:
    """Whether imageio can write MP4 (the imageio-ffmpeg plugin and its binary)."""
    try:
        import imageio_ffmpeg

        return bool(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError, OSError):  # not installed, or no binary for this platform
        return False


def write_video(path: str | os.PathLike[str], frames: Sequence[np.ndarray], fps: int) -> Path:
    """Write ``frames`` (H, W, 3) uint8 as MP4 (imageio-ffmpeg) or, without ffmpeg, as GIF.

    Without ffmpeg a ``.mp4`` path becomes ``.gif`` (the returned path says which was written).
    """
    import imageio.v2 as imageio  # lazy: only video needs it

    if not frames:
        raise GantryValueError("no frames to write")
    path = Path(path)
    if path.suffix.lower() != ".gif" and not ffmpeg_available():
        path = path.with_suffix(".gif")
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            imageio.mimsave(tmp, list(frames), format="GIF", duration=1000.0 / fps, loop=0)
        else:
            imageio.mimsave(tmp, list(frames), fps=fps, macro_block_size=1)
    return path


# --------------------------------------------------------------------------------------------------
# policies
# --------------------------------------------------------------------------------------------------
def check_env_id(env_id: str) -> None:
    if env_id not in ENV_IDS:
        raise GantryValueError(f"unknown env id {env_id!r}{did_you_mean([env_id], ENV_IDS)}; valid: {list(ENV_IDS)}")


def _space_summary(space: gymnasium.Space) -> str:
    if isinstance(space, gymnasium.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {_space_summary(s)}" for k, s in space.spaces.items()) + ")"
    if isinstance(space, gymnasium.spaces.Box):
        return f"Box{tuple(space.shape)}"
    return type(space).__name__


def _spaces_match(a: gymnasium.Space, b: gymnasium.Space) -> bool:
    if isinstance(a, gymnasium.spaces.Dict) or isinstance(b, gymnasium.spaces.Dict):
        return (
            isinstance(a, gymnasium.spaces.Dict)
            and isinstance(b, gymnasium.spaces.Dict)
            and set(a.spaces) == set(b.spaces)
            and all(_spaces_match(a[k], b[k]) for k in a.spaces)
        )
    if isinstance(a, gymnasium.spaces.Box) and isinstance(b, gymnasium.spaces.Box):
        return a.shape == b.shape
    return type(a) is type(b) and a == b


def check_model_spaces(model: Any, env: gymnasium.Env, name: str = "model") -> None:
    """Raise GantryValueError if ``model``'s observation or action space does not fit ``env``'s."""
    for what in ("observation_space", "action_space"):
        ms, es = getattr(model, what, None), getattr(env, what)
        if ms is None:
            continue
        if not _spaces_match(ms, es):
            env_id = env.spec.id if env.spec else "?"
            ct = getattr(env.unwrapped, "control_type", "?")
            raise GantryValueError(
                f"{name}'s {what} {_space_summary(ms)} does not match the env's {_space_summary(es)} "
                f"({env_id}, control_type={ct!r})"
            )


class _Actor:
    """Uniform ``act(obs)`` over SB3-style ``predict`` objects and plain callables."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.predict = getattr(policy, "predict", None)
        self.takes_state = False
        if self.predict is not None:
            try:
                params = inspect.signature(self.predict).parameters
                self.takes_state = "state" in params and "episode_start" in params
            except (TypeError, ValueError):
                pass
        elif not callable(policy):
            raise GantryValueError(f"{POLICY_KINDS}; got {type(policy).__name__}")
        self.state: Any = None
        self.start = True

    def reset(self) -> None:
        self.state, self.start = None, True
        reset = getattr(self.policy, "reset", None)
        if callable(reset) and not hasattr(self.policy, "learn"):  # scripted policies; not an SB3 model
            reset()

    def __call__(self, obs: Any) -> np.ndarray:
        if self.predict is None:
            return np.asarray(self.policy(obs))
        if self.takes_state:
            action, self.state = self.predict(
                obs, state=self.state, episode_start=np.array([self.start]), deterministic=True
            )
        else:
            action, _ = self.predict(obs, deterministic=True)
        self.start = False
        return np.asarray(action)


def describe_policy(policy: Any) -> str:
    """A policy's name in the results: ``"scripted"`` or its type's name."""
    if isinstance(policy, str):
        return policy
    return type(policy).__name__


def camera_names(env: gymnasium.Env) -> list[str]:
    """The names of the cameras of ``env``'s MuJoCo model, in model order."""
    model = env.unwrapped.model  # type: ignore[attr-defined]
    return [model.camera(i).name for i in range(model.ncam)]


# --------------------------------------------------------------------------------------------------
# the evaluation loop
# --------------------------------------------------------------------------------------------------
def make_env(
    env_id: str,
    control_type: str = DEFAULT_CONTROL_TYPE,
    *,
    render_mode: str | None = None,
    video_size: tuple[int, int] = (480, 480),
    camera: str = CAMERA_FOLLOW,
    max_episode_steps: int | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> gymnasium.Env:
    """``gymnasium.make(env_id)`` with these settings; ``camera`` (a camera name of the model) renders."""
    check_env_id(env_id)
    check_control_type(control_type, env_id)
    kw: dict[str, Any] = dict(env_kwargs or {})
    kw["control_type"] = control_type
    if render_mode is not None:
        kw.update(render_mode=render_mode, width=int(video_size[0]), height=int(video_size[1]), camera_name=camera)
    if max_episode_steps is not None:
        if not (isinstance(max_episode_steps, int | np.integer) and max_episode_steps >= 1):
            raise GantryValueError(f"max_episode_steps must be a positive integer; got {max_episode_steps!r}")
        kw["max_episode_steps"] = int(max_episode_steps)
    return gymnasium.make(env_id, **kw)


class _Episode:
    """One episode's running numbers (the one bookkeeping of both evaluation loops)."""

    def __init__(self, seed: int, p0: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
        self.seed, self.low, self.high = seed, low, high
        self.p_prev = np.array(p0)  # (3,) tcp position [m]
        self.a_prev: np.ndarray | None = None
        self.path = self.abs_sum = self.smooth_sum = self.ret = 0.0
        self.first: int | None = None
        self.steps = 0
        self.success = False
        self.distance = float("nan")
        self.grasps: int | None = None  # onsets of info["grasped"] (None until an info reports it)
        self.grasped = False

    def step(self, a: np.ndarray, p: np.ndarray, reward: float, info: Mapping[str, Any]) -> None:
        """After one env step: its action ``a``, the new tcp position ``p`` (3,), reward and info."""
        self.steps += 1
        ac = np.clip(a, self.low, self.high)
        self.abs_sum += float(np.mean(np.abs(ac)))
        if self.a_prev is not None:
            self.smooth_sum += float(np.mean(np.abs(ac - self.a_prev)))
        self.a_prev = ac
        self.path += float(np.linalg.norm(p - self.p_prev))
        self.p_prev = np.array(p)
        self.ret += float(reward)
        self.success = bool(info.get("is_success", 0.0))
        self.distance = float(info.get("distance", float("nan")))
        if self.success and self.first is None:
            self.first = self.steps
        if "grasped" in info:
            g = bool(info["grasped"])
            self.grasps = (self.grasps or 0) + int(g and not self.grasped)
            self.grasped = g

    def result(self) -> EpisodeResult:
        steps = self.steps
        return EpisodeResult(
            seed=self.seed,
            steps=steps,
            success_end=self.success,
            success_any=self.first is not None,
            steps_to_success=self.first,
            final_distance=self.distance,
            tcp_path_length=self.path,
            action_abs_mean=self.abs_sum / steps,
            action_smoothness=self.smooth_sum / (steps - 1) if steps > 1 else 0.0,
            episode_return=self.ret,
            grasps=self.grasps,
        )


def _world_actors(venv: GantryVectorEnv, policy: Any, gates: Mapping[str, float] | None) -> list[_Actor]:
    """One actor per world of ``venv``: a scripted policy of its own (``gates`` given), else ``policy``."""
    if gates is not None:  # scripted: one per world (a scripted policy may keep per-episode state)
        from gantry_env.policies import make_scripted_policy

        return [_Actor(make_scripted_policy(w, **gates)) for w in venv.envs]
    # called on each world's observation as one env calls it: a network's batched float32 forward
    # pass differs in the last bits
    return [_Actor(policy) for _ in range(len(venv.envs))]


def _reset_world(venv: GantryVectorEnv, obs: dict[str, np.ndarray], w: int, seed: int) -> None:
    """Reset world ``w`` of ``venv`` alone with ``seed``, its new observation written into ``obs``."""
    n = len(venv.envs)
    mask = np.arange(n) == w
    seeds: list[int | None] = [None] * n
    seeds[w] = seed
    new, _ = venv.reset_worlds(mask, seeds, None)
    for k in obs:
        obs[k][w] = new[k][w]


def _run_vector(
    env_id: str,
    control_type: str,
    policy: Any,
    gates: Mapping[str, float] | None,
    episodes: int,
    seed: int,
    num_envs: int,
    num_threads: int,
    record: bool,
    frames: list[np.ndarray],
    tcp: slice,
    low: np.ndarray,
    high: np.ndarray,
    env_kwargs: Mapping[str, Any],
) -> list[EpisodeResult]:
    """The episodes of :func:`evaluate_policy` on the native vector env (world 0 records episode 0).

    Each world runs one episode at a time; when its episode ends it takes the next one, seeded as one
    env would seed it (episode i from ``seed + i``), until all ``episodes`` have run.
    """
    from gantry_env.envs.vector import GantryVectorEnv

    n = min(num_envs, episodes)
    venv = gymnasium.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", num_threads=num_threads,
        control_type=control_type, **env_kwargs,
    )  # fmt: skip
    assert isinstance(venv, GantryVectorEnv)
    try:
        actors = _world_actors(venv, policy, gates)
        shape: tuple[int, ...] = tuple(venv.single_action_space.shape or ())
        episode_of = list(range(n))  # world -> episode index it runs (or -1: idle)
        obs, _ = venv.reset_worlds(np.ones(n, dtype=bool), [seed + i for i in range(n)], None)
        tracks = [_Episode(seed + i, obs["observation"][i, tcp], low, high) for i in range(n)]
        for a in actors:
            a.reset()
        if record:
            frames.append(np.asarray(venv.envs[0].render()))
        done: dict[int, EpisodeResult] = {}
        next_episode = n
        while len(done) < episodes:
            actions = np.zeros((n, *shape))
            for w in range(n):
                if episode_of[w] >= 0:
                    actions[w] = np.asarray(actors[w]({k: v[w] for k, v in obs.items()})).reshape(shape)
            obs, rewards, terminated, truncated, infos, _ = venv.step_worlds(actions)
            if record and episode_of[0] == 0:
                frames.append(np.asarray(venv.envs[0].render()))
            for w in range(n):
                if episode_of[w] < 0:
                    continue
                tracks[w].step(actions[w], obs["observation"][w, tcp], float(rewards[w]), infos[w])
                if not (terminated[w] or truncated[w]):
                    continue
                done[episode_of[w]] = tracks[w].result()
                episode_of[w] = -1
                if next_episode < episodes:  # this world takes the next episode
                    _reset_world(venv, obs, w, seed + next_episode)
                    tracks[w] = _Episode(seed + next_episode, obs["observation"][w, tcp], low, high)
                    actors[w].reset()
                    episode_of[w] = next_episode
                    next_episode += 1
    finally:
        venv.close()
    return [done[i] for i in range(episodes)]


def _run_episode(
    env: gymnasium.Env, actor: _Actor, seed: int, tcp: slice, low: np.ndarray, high: np.ndarray,
    frames: list[np.ndarray] | None,
) -> EpisodeResult:  # fmt: skip
    """One episode on ``env`` from ``reset(seed=seed)`` to its end; ``frames``: where to add its video."""
    obs, _ = env.reset(seed=seed)
    actor.reset()
    if frames is not None:
        frames.append(np.asarray(env.render()))
    ep = _Episode(seed, obs["observation"][tcp], low, high)
    while True:
        a = np.asarray(actor(obs), dtype=np.float64).reshape(env.action_space.shape)
        obs, reward, terminated, truncated, info = env.step(a)
        ep.step(a, obs["observation"][tcp], float(reward), info)
        if frames is not None:
            frames.append(np.asarray(env.render()))
        if terminated or truncated:
            return ep.result()


def _run_single(
    env: gymnasium.Env, actor: _Actor, episodes: Iterable[int], seed: int, record: bool,
    frames: list[np.ndarray], tcp: slice, low: np.ndarray, high: np.ndarray,
) -> list[EpisodeResult]:  # fmt: skip
    """The episodes of :func:`evaluate_policy` on one env, episode i from ``reset(seed=seed + i)``.

    ``episodes``: the episode indices (a range, or a tqdm bar over it, which then shows the success rate
    so far); ``record``: the first episode's frames go into ``frames``.
    """
    results: list[EpisodeResult] = []
    for i in episodes:
        results.append(_run_episode(env, actor, seed + i, tcp, low, high, frames if record and i == 0 else None))
        if hasattr(episodes, "set_postfix"):
            episodes.set_postfix(success=f"{sum(r.success_end for r in results) / len(results):.3f}", refresh=False)
    return results


def _episode_indices(episodes: int, progress: bool, label: str) -> Iterable[int]:
    """``range(episodes)``, in a tqdm progress bar (labelled ``label``) with ``progress``."""
    if not progress:
        return range(episodes)
    from tqdm.auto import tqdm

    return tqdm(range(episodes), desc=label, unit="ep", leave=False, mininterval=1.0)


def _vector_env_kwargs(
    env_kwargs: Mapping[str, Any],
    max_episode_steps: int | None,
    video: str | os.PathLike[str] | None,
    video_size: tuple[int, int],
    video_camera: str,
) -> dict[str, Any]:
    """The vector env's keyword arguments: ``env_kwargs``, the episode limit if given, rendering for a video."""
    kw = dict(env_kwargs)
    if max_episode_steps:
        kw["max_episode_steps"] = int(max_episode_steps)
    if video is not None:
        kw.update(render_mode="rgb_array", width=int(video_size[0]), height=int(video_size[1]))
        kw["camera_name"] = video_camera
    return kw


def _check_counts(episodes: int, seed: int, num_envs: int, num_threads: int) -> None:
    """GantryValueError unless episodes, num_envs and num_threads are positive integers and seed an integer."""
    if not (isinstance(episodes, int | np.integer) and episodes >= 1):
        raise GantryValueError(f"episodes must be a positive integer; got {episodes!r}")
    for arg, v in (("num_envs", num_envs), ("num_threads", num_threads)):
        if isinstance(v, bool) or not (isinstance(v, int | np.integer) and v >= 1):
            raise GantryValueError(f"{arg} must be a positive integer; got {v!r}")
    if not isinstance(seed, int | np.integer):
        raise GantryValueError(f"seed must be an integer; got {seed!r}")


def _resolve_control_type(
    env_id: str, control_type: str | None, env_kwargs: Mapping[str, Any] | None
) -> tuple[str, dict[str, Any]]:
    """(control type, env_kwargs without it): ``control_type``, else ``env_kwargs``'s, else the id's default.

    GantryValueError for an unknown id, a control type the id has not, or two that disagree.
    """
    check_env_id(env_id)
    kwargs = dict(env_kwargs or {})
    ct_kw = kwargs.pop("control_type", None)
    if control_type is None:
        control_type = ct_kw if ct_kw is not None else control_types_of(env_id)[0]  # the id's default
    elif ct_kw is not None and ct_kw != control_type:
        raise GantryValueError(f"control_type={control_type!r} contradicts env_kwargs['control_type']={ct_kw!r}")
    check_control_type(control_type, env_id)
    return control_type, kwargs


def _policy_name(policy: Any, policy_name: str | None, gates: Mapping[str, float]) -> str:
    """The policy's name in the results: ``policy_name``, else its description with the gates given."""
    if policy_name is not None:
        return str(policy_name)
    name = describe_policy(policy)
    if gates:
        name += " (" + ", ".join(f"{k}={v}" for k, v in gates.items()) + ")"
    return name


def _env_layout(env: gymnasium.Env, env_id: str) -> tuple[int, slice, np.ndarray, np.ndarray]:
    """(episode limit, slice of the tcp position in ``obs["observation"]``, action bounds low, high)."""
    spec = env.spec
    limit = int(spec.max_episode_steps) if spec and spec.max_episode_steps else ENV_SPECS[env_id][1]
    tcp = env.unwrapped.obs_layout["tcp_pos"]  # type: ignore[attr-defined]
    action_space = env.action_space
    assert isinstance(action_space, gymnasium.spaces.Box)
    return limit, tcp, action_space.low, action_space.high


def _ready_policy(env: gymnasium.Env, policy: Any, gates: Mapping[str, float], name: str, camera: str) -> Any:
    """The policy to run on ``env`` (``"scripted"`` becomes the env's scripted policy with ``gates``).

    GantryValueError, before any episode, for a camera the model has not, a bad gate or a model whose
    spaces do not fit the env's.
    """
    cameras = camera_names(env)
    if camera not in cameras:
        raise GantryValueError(f"unknown camera {camera!r}; the model's cameras: {', '.join(cameras)}")
    if isinstance(policy, str):  # "scripted"
        from gantry_env.policies import make_scripted_policy

        policy = make_scripted_policy(env, **gates)  # checks the names and values before any episode
    check_model_spaces(policy, env, name)
    return policy


def evaluate_policy(
    env_id: str,
    policy: Any,
    episodes: int = 100,
    seed: int = 0,
    control_type: str | None = None,
    video: str | os.PathLike[str] | None = None,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    max_episode_steps: int | None = None,
    video_size: tuple[int, int] = (480, 480),
    video_camera: str = CAMERA_FOLLOW,
    progress: bool = False,
    keep_episodes: bool = True,
    policy_name: str | None = None,
    num_envs: int = 1,
    num_threads: int = 1,
    gates: Mapping[str, float] | None = None,
) -> EvalResult:
    """Run ``episodes`` episodes of ``policy`` on ``env_id`` (episode i from ``reset(seed=seed + i)``).

    ``num_envs`` > 1 runs them on the native vector env, ``num_threads`` threads stepping its worlds
    (a world takes the next episode when its own ends; an SB3 model acts on the whole batch at once,
    a scripted policy is one per world): the same episodes and numbers as one env (``tests/test_evaluate.py``).

    ``policy``: ``"scripted"``, an object with SB3 ``predict`` or a callable obs -> action
    (``policy_name``: its name in the results, default ``"scripted"`` or the type's name). ``video``:
    write the first episode there (MP4, or GIF without ffmpeg; the path written is ``result.video``),
    seen from the model's camera ``video_camera`` (``"follow"``, on the crab looking at the gripper;
    ``"overview"``, the fixed view of the whole gantry; an unknown name raises GantryValueError
    listing the model's cameras). ``env_kwargs`` go to ``gym.make``
    (e.g. ``reward_type``, ``distance_threshold``); ``max_episode_steps`` overrides the registered
    limit. ``control_type`` (default: ``env_kwargs["control_type"]`` if there, else the id's default) must
    agree with ``env_kwargs``'s. A model whose spaces do not fit the env raises GantryValueError
    before any episode runs. ``gates`` (``"scripted"`` only): the scripted policy's gates other than its
    defaults (``make_scripted_policy(env, **gates)``; an unknown name raises GantryValueError listing them),
    named in the results' policy name.
    """
    if gates and policy != "scripted":
        raise GantryValueError(f"gates are the scripted policy's; got policy {describe_policy(policy)!r}")
    gates = dict(gates or {})
    _check_counts(episodes, seed, num_envs, num_threads)
    control_type, env_kwargs = _resolve_control_type(env_id, control_type, env_kwargs)
    if isinstance(policy, str | os.PathLike) and policy != "scripted":
        raise GantryValueError(f"{POLICY_KINDS}; got {str(policy)!r} ({LOAD_HINT})")
    if not isinstance(video_camera, str):
        raise GantryValueError(f"video_camera must be a camera name (str); got {video_camera!r}")
    name = _policy_name(policy, policy_name, gates)
    render_mode = "rgb_array" if video is not None else None
    env = make_env(
        env_id, control_type, render_mode=render_mode, video_size=video_size, camera=video_camera,
        max_episode_steps=max_episode_steps, env_kwargs=env_kwargs,
    )  # fmt: skip
    try:
        scripted = isinstance(policy, str)  # "scripted"
        policy = _ready_policy(env, policy, gates, name, video_camera)
        actor = _Actor(policy)
        limit, tcp, low, high = _env_layout(env, env_id)
        frames: list[np.ndarray] = []
        indices = _episode_indices(episodes, progress and num_envs == 1, f"{env_id} {control_type}")
        t0 = time.perf_counter()
        if num_envs > 1:
            vector_kwargs = _vector_env_kwargs(env_kwargs, max_episode_steps, video, video_size, video_camera)
            results = _run_vector(
                env_id, control_type, policy, gates if scripted else None, episodes, int(seed), num_envs, num_threads,
                video is not None, frames, tcp, low, high, vector_kwargs,
            )  # fmt: skip
        else:
            results = _run_single(env, actor, indices, int(seed), video is not None, frames, tcp, low, high)
        wall = time.perf_counter() - t0
        video_path = None
        if video is not None:
            video_path = str(write_video(video, frames, int(env.metadata.get("render_fps", 25))))
    finally:
        env.close()
    result = EvalResult.from_episodes(
        results, env_id=env_id, control_type=control_type, policy=name, seed=int(seed), max_episode_steps=limit,
        wall_time_s=wall, video=video_path, env_kwargs=env_kwargs,
    )  # fmt: skip
    if not keep_episodes:
        result.episode_results = []
    return result


__all__ = [
    "EpisodeResult",
    "EvalResult",
    "camera_names",
    "check_control_type",
    "check_env_id",
    "check_model_spaces",
    "evaluate_policy",
    "make_env",
    "steps_distribution",
    "wilson_interval",
    "write_results",
    "write_video",
]
