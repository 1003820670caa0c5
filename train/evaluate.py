"""Evaluate a policy (scripted or a Stable-Baselines3 zip) on a gantry env; JSON + Markdown results.

    python -m train.evaluate --env GantryPickAndPlace-v0 --policy scripted --episodes 100 --seed 0 \\
        --out outputs/eval/scripted_pnp.json
    python -m train.evaluate --policy runs/reach_sac_her/policy.zip --episodes 100 --out outputs/eval/reach.json \\
        --video outputs/eval/reach.mp4 [--camera overview]

``--policy PATH``: a Stable-Baselines3 zip, loaded with :func:`train.sb3io.load_sb3_model`; the
algorithm is read from the zip (else ``--algo``, else the sidecar's ``algo``);
the env id, its ``env_kwargs`` and the control type from the sidecar ``PATH`` with suffix ``.json``
(``policy.json`` beside ``policy.zip``, written by ``train.train``) if it is there, else ``--env`` /
``--control-type`` (default ee). Episode i starts from ``reset(seed=S + i)``. ``--video`` is seen
from the model's ``follow`` camera (on the crab, looking at the gripper) unless ``--camera`` names
another one (``overview``: the fixed view of the whole gantry).
Writes ``--out`` (JSON; nothing without it, e.g. ``outputs/eval/NAME.json``: ``outputs/`` is git-ignored)
and the Markdown table beside it (``.md``), both atomically, and prints the table. Bad input (unknown
env id, missing or corrupt model, spaces that do not match the env, an unknown camera): one line on
stderr, exit code 1 (2 for bad command-line syntax), no output file.
``--gate NAME=VALUE`` (``--policy scripted``): a gate of the scripted policy other than its default.
Headless rendering: ``import gantry_env`` picks the GL backend (:mod:`gantry_env.rendering`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gantry_env.envs.robot import ROBOT_VERSIONS, control_types
from gantry_env.model.constants import CAMERA_FOLLOW
from train import cli

PROG = "python -m train.evaluate"
PROGRESS_MIN_EPISODES = 20  # a progress bar from this many episodes on


def build_parser() -> argparse.ArgumentParser:
    p = cli.parser(PROG, __doc__)
    p.add_argument("--env", help="env id (one of gantry_env.ENV_IDS); a model's sidecar JSON can give it")
    p.add_argument("--policy", required=True, help="'scripted' or the path of an SB3 model .zip")
    p.add_argument("--episodes", type=int, default=100, help="number of episodes (default 100)")
    p.add_argument("--seed", type=int, default=0, help="episode i is reset with seed S + i (default 0)")
    p.add_argument(
        "--control-type",
        choices=sorted({ct for v in ROBOT_VERSIONS for ct in control_types(v)}),
        default=None,
        help="action space; for a model default: its sidecar JSON, else ee",
    )
    p.add_argument(
        "--algo",
        default=None,
        help="SB3 algorithm of the model where the zip does not tell (ppo, sac, tqc)",
    )
    p.add_argument("--video", default=None, metavar="FILE", help="MP4 of the first episode (GIF without ffmpeg)")
    p.add_argument(
        "--camera",
        default=CAMERA_FOLLOW,
        metavar="NAME",
        help=f"camera of the video (default {CAMERA_FOLLOW}: on the crab, looking at the gripper; overview: fixed)",
    )
    p.add_argument("--video-size", default="480x480", metavar="WxH", help="video frame size (default 480x480)")
    p.add_argument("--max-steps", type=int, default=None, help="override the registered episode limit")
    p.add_argument(
        "--num-envs", type=int, default=1, help="worlds of the native vector env running the episodes (default 1)"
    )
    p.add_argument("--threads", type=int, default=1, help="threads stepping them (default 1; same results)")
    p.add_argument("--randomize", action="store_true", help="domain randomisation at its default ranges")
    p.add_argument(
        "--gate",
        action="append",
        metavar="NAME=VALUE",
        help="--policy scripted: one of its gates other than the default, e.g. xy_align=0.012 (repeatable)",
    )
    p.add_argument("--out", default=None, metavar="FILE.json", help="results JSON (and FILE.md beside it)")
    p.add_argument("--no-episodes", action="store_true", help="leave the per-episode list out of the JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")
    p.add_argument("--debug", action="store_true", help="show the traceback of an error")
    return p


def _video_size(text: str) -> tuple[int, int]:
    from gantry_env.errors import GantryValueError

    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise GantryValueError(f"--video-size must be WxH, e.g. 480x480; got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise GantryValueError(f"--video-size must be within 16..4096 per side; got {text!r}")
    return w, h


def _gates(items: Sequence[str]) -> dict[str, float]:
    """``--gate NAME=VALUE`` items as {name: value} (the policy checks the names and the ranges)."""
    from gantry_env.errors import GantryValueError

    out: dict[str, float] = {}
    for item in items:
        name, _, value = (part.strip() for part in item.partition("="))
        try:
            number = float(value)  # "": no "=VALUE"
        except ValueError:
            number = None
        if not name or number is None:
            raise GantryValueError(f"--gate must be NAME=VALUE with a number, e.g. xy_align=0.012; got {item!r}")
        out[name] = number
    return out


def run(args: argparse.Namespace) -> int:
    from gantry_env import evaluation as ev
    from gantry_env.errors import GantryValueError
    from train import sb3io

    control_type = args.control_type
    env_id = args.env
    algo = args.algo
    env_kwargs: dict[str, object] = {}
    path: Path | None = None
    if args.policy != "scripted":
        path = sb3io.resolve_model_path(args.policy)  # GantryAssetError if missing
        side = sb3io.read_sidecar(path)
        side_ct = side.get("control_type")
        if side_ct is not None and control_type is not None and side_ct != control_type:
            side_path = path.with_suffix(".json")
            raise GantryValueError(f"--control-type {control_type} contradicts {side_path} (control_type={side_ct!r})")
        control_type = control_type or side_ct
        side_env = side.get("env_id")
        if env_id is None or env_id == side_env:  # the env it was trained on: with its env_kwargs
            env_id = side_env
            env_kwargs = {k: v for k, v in (side.get("env_kwargs") or {}).items() if k != "control_type"}
        algo = algo or side.get("algo")
    if env_id is None:
        raise GantryValueError("--env is required (no sidecar JSON beside the model gives env_id)")
    if args.randomize:
        env_kwargs["randomize"] = True
    ev.check_env_id(env_id)
    if args.episodes < 1:
        raise GantryValueError(f"--episodes must be >= 1; got {args.episodes}")
    if args.out is not None and Path(args.out).suffix.lower() == ".md":
        raise GantryValueError(f"--out is the JSON file (the .md goes beside it); got {args.out!r}")
    video_size = _video_size(args.video_size)
    gates = _gates(args.gate or [])
    if gates and args.policy != "scripted":
        raise GantryValueError(f"--gate is for --policy scripted; got --policy {args.policy}")
    policy: Any = "scripted"
    name = "scripted"
    if path is not None:
        policy, algo_name = sb3io.load_sb3_model(path, algo)
        name = f"{path} ({algo_name})"
    result = ev.evaluate_policy(
        env_id,
        policy,
        episodes=args.episodes,
        seed=args.seed,
        control_type=control_type,  # None: the id's default
        video=args.video,
        env_kwargs=env_kwargs,
        max_episode_steps=args.max_steps,
        video_size=video_size,
        video_camera=args.camera,
        progress=not args.quiet and args.episodes >= PROGRESS_MIN_EPISODES,
        keep_episodes=not args.no_episodes,
        policy_name=name if path is not None else None,  # scripted: named with its gates
        num_envs=args.num_envs,
        num_threads=args.threads,
        gates=gates,
    )
    if args.out is not None:
        json_path, md_path = ev.write_results(result, args.out)
        print(
            f"wrote {json_path} and {md_path}" + (f" and {result.video}" if result.video else ""),
            file=sys.stderr,
        )
    if not args.quiet or args.out is None:
        print(result.to_markdown(), end="")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return cli.run(PROG, lambda: run(args), debug=args.debug)  # every failure one line on stderr


if __name__ == "__main__":
    sys.exit(main())
