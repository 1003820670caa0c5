"""Published ids stay bit-identical: seeded episodes of every id and control type against committed hashes.

A change of reward, reset distribution or dynamics of a published id is a new version of it; this test
is what holds the old versions to that. ``tests/data/fingerprints.json`` holds, per id and control type,
the SHA-256 of a seeded episode (two resets, random actions, every observation, reward, termination,
truncation and numeric info value, as raw float64 bytes). A new id adds its rows with::

    python -m tests.test_fingerprints --add

which writes the rows of the ids that have none and never rewrites an existing one.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import gantry_env
from gantry_env.fileio import write_json_atomic
from gantry_env.registration import control_types_of

DATA = Path(__file__).parent / "data" / "fingerprints.json"
STEPS = 60  # per episode, two episodes (the second after a reset with a new seed)


def fingerprint(env_id: str, control_type: str) -> str:
    env = gymnasium.make(env_id, control_type=control_type)
    rng = np.random.default_rng(7)
    h = hashlib.sha256()

    def add(obs: dict[str, np.ndarray], info: dict[str, object]) -> None:
        for k in sorted(obs):
            h.update(np.ascontiguousarray(obs[k], dtype=np.float64).tobytes())
        for k in sorted(info):
            v = info[k]
            if isinstance(v, bool | int | float | np.number):
                h.update(k.encode())
                h.update(np.float64(v).tobytes())

    for seed in (11, 12):
        obs, info = env.reset(seed=seed)
        add(obs, info)
        for _ in range(STEPS):
            a = rng.uniform(-1.0, 1.0, env.action_space.shape)
            obs, reward, terminated, truncated, info = env.step(a)
            add(obs, info)
            h.update(np.array([reward, terminated, truncated], dtype=np.float64).tobytes())
    env.close()
    return h.hexdigest()


def cases() -> list[tuple[str, str]]:
    return [(eid, ct) for eid in gantry_env.ENV_IDS for ct in control_types_of(eid)]


def committed() -> dict[str, str]:
    return json.loads(DATA.read_text()) if DATA.exists() else {}


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # gymnasium: "v0 is out of date"
@pytest.mark.parametrize(("env_id", "control_type"), cases())
def test_seeded_episode_is_bit_identical_to_the_committed_one(env_id: str, control_type: str) -> None:
    key = f"{env_id}/{control_type}"
    table = committed()
    assert key in table, f"no committed fingerprint for {key}: add it with python -m tests.test_fingerprints --add"
    assert fingerprint(env_id, control_type) == table[key], (
        f"{key}: a seeded episode differs from the committed one. A published id's reward, reset "
        "distribution and dynamics must not change: make a new version of the id instead"
    )


def test_every_committed_fingerprint_is_of_a_registered_id() -> None:
    keys = {f"{e}/{c}" for e, c in cases()}
    stale = sorted(set(committed()) - keys)
    assert not stale, f"fingerprints of ids or control types no longer registered: {stale}"


if __name__ == "__main__":
    if sys.argv[1:] != ["--add"]:
        sys.exit("usage: python -m tests.test_fingerprints --add")
    table = committed()
    for eid, ct in cases():
        key = f"{eid}/{ct}"
        if key not in table:
            table[key] = fingerprint(eid, ct)
            print("added", key)
    write_json_atomic(DATA, dict(sorted(table.items())))
