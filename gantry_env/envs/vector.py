"""N gantry worlds: a native ``gymnasium.vector.VectorEnv``, its physics on threads or its worlds in worker processes.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", num_threads=T)`` builds
a :class:`GantryVectorEnv` for every registered id. It holds N :class:`~gantry_env.envs.gantry.GantryEnv`
worlds, each with its own ``MjModel``/``MjData`` (so that domain randomisation can change one world's
model without touching the others). A step is the single env's step in its three parts: the command
law (``GantryEnv.command``) and the outcome (``GantryEnv.outcome``: observation, reward, info) of
every world on the calling thread, the physics (``GantryEnv.advance``: MuJoCo only, which releases the
GIL) of all worlds on T persistent threads, each looping over its own contiguous share of the worlds,
while the calling thread waits (Python running beside the physics threads holds the GIL they need
between their MuJoCo calls: measured slower with 2 threads than with 1).

``num_workers=W`` puts the worlds in W worker processes instead, each holding a contiguous share of
them in a vector env of its own and stepping them one after another; the calling process sends each
worker its share of the actions and gathers the batches (one message each way per worker and step).
Each process has its own GIL, so the command laws and outcomes run in parallel too, not only the
physics. World i's code is the same in either case, so the batches are bit-identical (tested). The
worlds are then reached through :meth:`GantryVectorEnv.call`, ``get_attr`` and ``set_attr`` (as in
gymnasium's ``AsyncVectorEnv``); ``envs`` is for worlds in this process. The workers start with
``forkserver`` (``spawn`` where there is none): a script that makes one must guard its top level with
``if __name__ == "__main__":``, as for any ``multiprocessing`` program.

One implementation: world i *is* the single env (the robot, task and reward code are the same
objects, not a batched copy), so env i of the vector env gives exactly what ``gymnasium.make(id)``
gives for the same seed and actions (``tests/test_vector.py`` checks every id and control type
through episode ends and autoresets). What the vector env adds is what ``gymnasium.make`` adds to
one env (the episode limit, the autoreset) and the batching of actions, observations and infos.
Batched numpy for the command law and the observation would need a second implementation of them
whose per-world arithmetic matches the single env's to the last bit (contact-rich episodes amplify a
1e-16 difference to centimetres within a few hundred steps); the speeds of both ways are in
``benchmarks/vector_throughput.py`` and the performance docs.

Autoreset: ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP`` by default (gymnasium's own
default: the step after an episode's last one resets that world and returns its first observation,
reward 0, not terminated or truncated); ``autoreset_mode="same_step"`` resets in the same step and
puts the last observation and info into ``info["final_obs"]`` / ``info["final_info"]`` (what the SB3
adapter, :mod:`gantry_env.sb3`, uses).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from gantry_env.envs.gantry import GantryEnv
from gantry_env.envs.robot import checked_actions
from gantry_env.errors import GantryValueError

AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


def _check_count(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < 1:
        raise GantryValueError(f"{name} must be a positive integer; got {value!r}")
    return int(value)


class GantryVectorEnv(VectorEnv):
    """``num_envs`` gantry worlds of one id in one process, physics on ``num_threads`` threads.

    Arguments: ``num_envs``, ``num_threads`` (default 1; more than ``num_envs`` is capped),
    ``max_episode_steps`` (the id's limit, passed by ``gymnasium.make_vec``; None: the task's),
    ``autoreset_mode`` ("next_step" (default) or "same_step", or a ``gymnasium.vector.AutoresetMode``),
    ``num_workers`` (0, the default: the worlds in this process; W: in W worker processes, each with
    ``num_threads`` physics threads; more than ``num_envs`` is capped), and every argument of
    :class:`~gantry_env.envs.gantry.GantryEnv` (the same for every world).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array", "depth_array"]}

    def __init__(
        self,
        num_envs: int = 1,
        num_threads: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        num_workers: int = 0,
        **env_kwargs: Any,
    ) -> None:
        self.num_envs = _check_count(num_envs, "num_envs")
        self.num_threads = min(_check_count(num_threads, "num_threads"), self.num_envs)
        if isinstance(num_workers, bool) or not isinstance(num_workers, int | np.integer) or num_workers < 0:
            raise GantryValueError(
                f"num_workers must be 0 (the worlds in this process) or a positive integer; got {num_workers!r}"
            )
        self.num_workers = min(int(num_workers), self.num_envs)
        if isinstance(autoreset_mode, str):
            if autoreset_mode not in AUTORESET_MODES:
                raise GantryValueError(f"autoreset_mode must be one of {list(AUTORESET_MODES)}; got {autoreset_mode!r}")
            autoreset_mode = AUTORESET_MODES[autoreset_mode]
        if autoreset_mode not in AUTORESET_MODES.values():
            raise GantryValueError(f"autoreset_mode must be one of {list(AUTORESET_MODES)}; got {autoreset_mode!r}")
        self.autoreset_mode = autoreset_mode
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise GantryValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']} (a vector env never opens "
                f"a window); got {render_mode!r}"
            )
        first = GantryEnv(render_mode=render_mode, **env_kwargs)  # bad arguments raise here, once
        self._worlds: list[GantryEnv] = [first]
        if not self.num_workers:
            self._worlds += [GantryEnv(render_mode=render_mode, **env_kwargs) for _ in range(self.num_envs - 1)]
        limit = first.task.max_episode_steps if max_episode_steps is None else max_episode_steps
        self.max_episode_steps = _check_count(limit, "max_episode_steps")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "autoreset_mode": autoreset_mode, "render_fps": first.metadata["render_fps"]}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.control_type = first.control_type
        n = self.num_envs
        obs_space: spaces.Dict = first.observation_space  # type: ignore[assignment]
        self._keys = tuple(obs_space.spaces)  # observation, achieved_goal, desired_goal
        self._obs = {k: np.zeros((n, *(obs_space[k].shape or ())), dtype=obs_space[k].dtype) for k in self._keys}
        self._rewards = np.zeros(n)
        self._terminations = np.zeros(n, dtype=bool)
        self._truncations = np.zeros(n, dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._has_reset = False
        self._chunks = _shares(n, self.num_threads)
        self._pool: ThreadPoolExecutor | None = None
        self._workers: _Workers | None = None
        if self.num_workers:  # world 0 here is the template of the spaces and checks, never stepped
            world_kwargs = {
                "num_threads": num_threads, "max_episode_steps": self.max_episode_steps,
                "autoreset_mode": autoreset_mode, "render_mode": render_mode, **env_kwargs,
            }  # fmt: skip
            self._workers = _Workers(_shares(n, self.num_workers), world_kwargs)
        elif self.num_threads > 1:
            self._pool = ThreadPoolExecutor(self.num_threads)

    @property
    def envs(self) -> list[GantryEnv]:
        """The N worlds, when they live in this process (``num_workers=0``)."""
        if self._workers is not None:
            raise GantryValueError(
                f"the worlds live in {self.num_workers} worker processes (num_workers={self.num_workers}): "
                "reach them with call(), get_attr() and set_attr(), or use num_workers=0"
            )
        return self._worlds

    # --- the VectorEnv API ----------------------------------------------------------------------
    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every world (or those of ``options["reset_mask"]``); world i is seeded ``seed + i``.

        Other options go to every world's ``reset`` (the task's options, e.g. ``goal``); they are checked
        first, and a bad one raises without changing any world.
        """
        seeds = self._seeds(seed)
        options = dict(options) if options is not None else {}
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
            raise GantryValueError(
                f"options['reset_mask'] must be a bool array of shape ({self.num_envs},); got {mask!r}"
            )
        obs, infos = self.reset_worlds(mask, seeds, options or None)
        return obs, self._batch_infos(infos)

    def reset_worlds(
        self, mask: np.ndarray, seeds: Sequence[int | None], options: Mapping[str, Any] | None
    ) -> tuple[dict[str, np.ndarray], list[dict[str, Any] | None]]:
        """Reset the worlds of ``mask`` (num_envs,) with their ``seeds``: the batch and each world's info
        (None where not reset). The options are checked first: a bad one raises and changes nothing."""
        self._worlds[0].check_reset_options(options)
        if self._workers is not None:
            parts = self._workers.run("reset_worlds", lambda w, r: (mask[r], list(seeds[r.start : r.stop]), options))
            self._has_reset = True
            return _concat_obs([p[0] for p in parts]), [info for p in parts for info in p[1]]
        infos: list[dict[str, Any] | None] = [None] * self.num_envs
        for i in np.flatnonzero(mask).tolist():
            obs, info = self.envs[i].reset(seed=seeds[i], options=dict(options) if options is not None else None)
            self._write_obs(i, obs)
            infos[i] = info
        self._elapsed[mask] = 0
        self._terminations[mask] = False
        self._truncations[mask] = False
        self._autoreset[mask] = False
        self._has_reset = True
        return self._copy_obs(), infos

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        obs, rewards, terminations, truncations, infos, finals = self.step_worlds(actions)
        batched = self._batch_infos(infos)
        ended = np.array([f is not None for f in finals])
        if ended.any():  # same_step: the worlds that ended this step, as gymnasium's SyncVectorEnv gives them
            fo = np.full(self.num_envs, None, dtype=object)
            fi = np.full(self.num_envs, None, dtype=object)
            for i, final in enumerate(finals):
                if final is not None:
                    fo[i], fi[i] = final
            batched.update({"final_obs": fo, "_final_obs": ended, "final_info": fi, "_final_info": ended})
        return obs, rewards, terminations, truncations, batched

    def step_worlds(
        self, actions: Any
    ) -> tuple[
        dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]], list[tuple[Any, Any] | None]
    ]:
        """One step of every world: the batch (observations, rewards, terminations, truncations), each
        world's info, and per world the (last observation, info) of an episode that ended this step in
        same_step mode (else None). :meth:`step` and the SB3 adapter are built on it."""
        if not self._has_reset:
            raise GantryValueError("call reset() before step()")
        a = checked_actions(actions, self.action_space.shape, self.control_type)
        if self._workers is not None:  # each worker steps its own worlds: this process waits
            parts = self._workers.run("step_worlds", lambda w, r: (a[r],))
            return (
                _concat_obs([p[0] for p in parts]),
                *(np.concatenate([p[k] for p in parts]) for k in (1, 2, 3)),
                [info for p in parts for info in p[4]],
                [final for p in parts for final in p[5]],
            )  # type: ignore[return-value]
        # the command law and the outcome of every world on this thread, the physics of all of them on
        # the pool's threads while this one waits: Python running beside the physics threads would
        # hold the GIL they need between their MuJoCo calls (measured: slower than one thread)
        stepping = ~self._autoreset
        for i in np.flatnonzero(stepping).tolist():
            self.envs[i].command(a[i])
        if self._pool is None:
            self._advance(range(self.num_envs), stepping)
        else:
            for f in [self._pool.submit(self._advance, c, stepping) for c in self._chunks]:
                f.result()
        infos: list[dict[str, Any]] = []
        finals: list[tuple[Any, Any] | None] = []
        for i, (obs, reward, terminated, truncated, info, final) in enumerate(self._finish(stepping)):
            self._write_obs(i, obs)
            self._rewards[i] = reward
            self._terminations[i] = terminated
            self._truncations[i] = truncated
            infos.append(info)
            finals.append(final)
        self._autoreset = self._terminations | self._truncations
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            self._autoreset[:] = False  # already reset
        return (
            self._copy_obs(),
            self._rewards.copy(),
            self._terminations.copy(),
            self._truncations.copy(),
            infos,
            finals,
        )

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """Every world's ``compute_reward`` (they are the same function of their arguments): batched, for HER."""
        return self._worlds[0].compute_reward(achieved_goal, desired_goal, info)

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            return None
        if self._workers is not None:
            return tuple(frame for part in self._workers.run("render", lambda w, r: ()) for frame in part)
        return tuple(env.render() for env in self._worlds)  # type: ignore[misc]

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Every world's method ``name`` called with the arguments (or its attribute ``name`` if it is
        not callable), as gymnasium's ``SyncVectorEnv.call``: one result per world."""
        return tuple(self.call_worlds(range(self.num_envs), name, args, kwargs))

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Every world's attribute ``name``."""
        return tuple(self.get_attr_worlds(range(self.num_envs), name))

    def set_attr(self, name: str, values: Any) -> None:
        """Set every world's attribute ``name``: ``values`` a list or tuple with one value per world, or
        any other value for all of them."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        self.set_attr_worlds(range(self.num_envs), name, list(values))  # it checks one value per world

    def call_worlds(
        self, indices: Sequence[int], name: str, args: Sequence[Any] = (), kwargs: Mapping[str, Any] | None = None
    ) -> list[Any]:
        """:meth:`call` on the worlds ``indices`` only (the SB3 adapter's ``env_method``)."""
        return self._on_worlds(indices, "call", name, [(tuple(args), dict(kwargs or {}))] * len(indices))

    def get_attr_worlds(self, indices: Sequence[int], name: str) -> list[Any]:
        """Attribute ``name`` of the worlds ``indices``."""
        return self._on_worlds(indices, "get", name, [None] * len(indices))

    def set_attr_worlds(self, indices: Sequence[int], name: str, values: Sequence[Any]) -> None:
        """Set attribute ``name`` of the worlds ``indices`` to ``values`` (one each)."""
        if len(values) != len(indices):
            raise GantryValueError(f"set_attr needs one value per world ({len(indices)}); got {len(values)}")
        self._on_worlds(indices, "set", name, list(values))

    def world_op(self, indices: Sequence[int], op: str, name: str, payloads: Sequence[Any]) -> list[Any]:
        """Per world of ``indices`` (of this process's worlds): ``op`` "call" (payload (args, kwargs)),
        "get" or "set" (payload the value) on its attribute ``name``; the results in order."""
        out: list[Any] = []
        for i, payload in zip(indices, payloads, strict=True):
            world = self._worlds[i]
            if op == "set":
                setattr(world, name, payload)
                out.append(None)
            elif op == "get":
                out.append(getattr(world, name))
            else:
                attr = getattr(world, name)
                out.append(attr(*payload[0], **payload[1]) if callable(attr) else attr)
        return out

    def _on_worlds(self, indices: Sequence[int], op: str, name: str, payloads: list[Any]) -> list[Any]:
        idx = self._indices(indices)
        if self._workers is None:
            return self.world_op(idx, op, name, payloads)
        mine = [[k for k, i in enumerate(idx) if i in share] for share in self._workers.shares]
        parts = self._workers.run(
            "world_op",
            lambda w, r: ([idx[k] - r.start for k in mine[w]], op, name, [payloads[k] for k in mine[w]]),
        )
        out: list[Any] = [None] * len(idx)
        for ks, part in zip(mine, parts, strict=True):
            for k, v in zip(ks, part, strict=True):
                out[k] = v
        return out

    def close_extras(self, **kwargs: Any) -> None:
        if self._workers is not None:
            self._workers.close()
            self._workers = None
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        for env in self._worlds:
            env.close()

    # --- internals -------------------------------------------------------------------------------
    def _advance(self, worlds: range, stepping: np.ndarray) -> None:
        for i in worlds:
            if stepping[i]:
                self._worlds[i].advance()

    def _finish(self, stepping: np.ndarray) -> list[tuple[Any, float, bool, bool, dict[str, Any], Any]]:
        """Per world (obs, reward, terminated, truncated, info, same_step's final (obs, info) or None):
        the outcome of the step just advanced, or the next_step autoreset of a world that was not stepping."""
        limit = self.max_episode_steps
        same_step = self.autoreset_mode == AutoresetMode.SAME_STEP
        results: list[tuple[Any, float, bool, bool, dict[str, Any], Any]] = []
        for i, env in enumerate(self._worlds):
            if not stepping[i]:  # next_step: this step is the reset of the world whose episode ended
                obs, info = env.reset()
                self._elapsed[i] = 0
                results.append((obs, 0.0, False, False, info, None))
                continue
            obs, reward, terminated, truncated, info = env.outcome()
            self._elapsed[i] += 1
            truncated = truncated or bool(self._elapsed[i] >= limit)
            final = None
            if same_step and (terminated or truncated):
                final = (obs, info)
                obs, info = env.reset()
                self._elapsed[i] = 0
            results.append((obs, reward, terminated, truncated, info, final))
        return results

    def _indices(self, indices: Sequence[int]) -> list[int]:
        idx = [int(i) for i in indices]
        bad = [i for i in idx if not 0 <= i < self.num_envs]
        if bad:
            raise GantryValueError(f"world indices must be in [0, {self.num_envs}); got {bad}")
        return idx

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        if isinstance(seed, Sequence) and len(seed) == self.num_envs:
            return list(seed)
        raise GantryValueError(
            f"seed must be None, an int (world i gets seed + i) or a list of {self.num_envs} seeds; got {seed!r}"
        )

    def _write_obs(self, i: int, obs: Mapping[str, np.ndarray]) -> None:
        for k in self._keys:
            self._obs[k][i] = obs[k]

    def _copy_obs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._obs.items()}

    def _batch_infos(self, infos: Sequence[Mapping[str, Any] | None]) -> dict[str, Any]:
        """Gymnasium's vector info format: ``info[key]`` (num_envs,) and the mask ``info["_" + key]``."""
        out: dict[str, Any] = {}
        present = [info for info in infos if info is not None]
        if not present:
            return out
        first = present[0]
        # the usual case: every world has an info with the same keys (one pass per key)
        same = len(present) == len(infos) and all(info.keys() == first.keys() for info in present)
        keys = first.keys() if same else dict.fromkeys(k for info in present for k in info)
        for key in keys:
            if same:
                mask = np.ones(len(infos), dtype=bool)
                values = [info[key] for info in present]
            else:
                mask = np.array([info is not None and key in info for info in infos])
                values = [info[key] if info is not None and key in info else None for info in infos]
            out[key] = _batch_values(values)
            out["_" + key] = mask
        return out


def _batch_values(values: list[Any]) -> np.ndarray:
    """One info key's values of every world as an array (None: a world without it, 0 / False there)."""
    sample = next(v for v in values if v is not None)
    full = not any(v is None for v in values)
    if isinstance(sample, bool | np.bool_):
        return np.array(values, dtype=bool) if full else np.array([bool(v) if v is not None else False for v in values])
    if isinstance(sample, int | float | np.number):
        if full:
            return np.array(values, dtype=np.float64)
        return np.array([float(v) if v is not None else 0.0 for v in values])
    if isinstance(sample, np.ndarray):
        return np.stack([v if v is not None else np.zeros_like(sample) for v in values])
    return np.array(values, dtype=object)


def _shares(n: int, parts: int) -> list[range]:
    """``parts`` contiguous ranges of n worlds, as equal as can be."""
    bounds = np.linspace(0, n, parts + 1).round().astype(int)
    return [range(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _concat_obs(parts: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


class _Workers:
    """Worker processes, each holding a contiguous share of the worlds in a ``GantryVectorEnv`` of its own
    (its worlds in-process, stepped one after another by the single env's code), driven over pipes."""

    def __init__(self, shares: list[range], world_kwargs: Mapping[str, Any]) -> None:
        ctx: Any = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
        self.shares = shares
        self._conns: list[Connection] = []
        self._procs: list[BaseProcess] = []
        for share in shares:
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker_main, args=(child, len(share), dict(world_kwargs)), daemon=True)
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        try:
            self._gather()  # each worker's worlds built (or its error)
        except BaseException:
            self.close()
            raise

    def run(self, command: str, args_of: Callable[[int, range], tuple[Any, ...]]) -> list[Any]:
        """Send ``command`` to every worker with its arguments ``args_of(worker, share)``; their results."""
        for w, (conn, share) in enumerate(zip(self._conns, self.shares, strict=True)):
            conn.send((command, args_of(w, share)))
        return self._gather()

    def _gather(self) -> list[Any]:
        results, error = [], None
        for w, conn in enumerate(self._conns):
            try:
                status, value = conn.recv()
            except EOFError:
                self._procs[w].join(timeout=5)
                status, value = (
                    "error",
                    GantryValueError(f"vector env worker {w} died (exit code {self._procs[w].exitcode})"),
                )
            if status == "error" and error is None:
                error = value
            results.append(value)
        if error is not None:
            raise error
        return results

    def close(self) -> None:
        for conn, proc in zip(self._conns, self._procs, strict=True):
            if proc.is_alive():
                try:
                    conn.send(("close", ()))
                    conn.recv()
                except (BrokenPipeError, EOFError):
                    pass
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
            conn.close()
        self._conns, self._procs = [], []


def _worker_main(conn: Connection, num_envs: int, world_kwargs: dict[str, Any]) -> None:
    """A worker process: its worlds, then one command at a time until ``close``."""
    try:
        venv = GantryVectorEnv(num_envs=num_envs, **world_kwargs)
    except BaseException as e:  # noqa: BLE001 - the parent re-raises it
        conn.send(("error", e))
        return
    conn.send(("ok", None))
    while True:
        try:
            command, args = conn.recv()
        except (EOFError, KeyboardInterrupt):
            break
        if command == "close":
            venv.close()
            conn.send(("ok", None))
            break
        try:
            conn.send(("ok", getattr(venv, command)(*args)))
        except Exception as e:  # noqa: BLE001 - the parent re-raises it
            conn.send(("error", e))
    conn.close()


__all__ = ["AUTORESET_MODES", "GantryVectorEnv"]
