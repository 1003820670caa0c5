"""The slow suite's one bar and case list (``-m slow``): seeded expert runs and what they must show.

``SLOW_EPISODES`` seeded episodes per case, and the bar every slow expert run asserts: the lower end
of the success rate's 95 % Wilson interval (:func:`gantry_env.evaluation.wilson_interval`, the one
the evaluation reports) at least ``SLOW_MIN_LOWER_BOUND``, i.e. success >= 98 % at 95 % confidence;
over 300 episodes that is at most one failure (300 of 300: 0.987; 299: 0.981; 298: 0.976).
``check_expert_runs(label, results, limit, what)`` takes each episode's (success at the end, first
successful step or None, counted contacts) as the task files' ``run_expert`` returns them, prints
the rate, the longest time to success and the contacts, and asserts the bar and, where
``max_contacts`` is given, the contact count.

``SPARSE_CASES``: the slow expert runs skip the Dense ids, whose episodes under a policy that reads
only the observation are their sparse twin's step for step (``DENSE_TWINS``; the default suite's
``test_dense_id_runs_its_sparse_twins_episode`` holds it), so a Dense run would repeat its twin's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

import gantry_env
from gantry_env.evaluation import wilson_interval
from gantry_env.registration import control_types_of, sparse_twin

SLOW_EPISODES = 300
SLOW_MIN_LOWER_BOUND = 0.98

_SEE = " (docs/testing.md#slow-tests)"
_EJECTED = "known: a box wedged against the other and the floor leaves at 2-3 m/s" + _SEE
_FINGERS = "known: a finger plate strikes a frame post and the fingers sit 5.9 mm past their stop" + _SEE
#: slow tests that fail on findings left open (docs/testing.md, "Slow tests"): node id -> the finding.
#: conftest marks each ``xfail(strict=True)``: it still runs and must fail as recorded, so a fix (or
#: a change that moves the failure) shows as an unexpected pass; any other slow test failing is new
KNOWN_SLOW_FAILURES = {
    "tests/test_env_fuzz.py::test_fuzz_long[GantryStack-v1-ee]": _EJECTED,
    "tests/test_env_fuzz.py::test_fuzz_long[GantryStack-v2-ee]": _EJECTED,
    **{
        f"tests/test_env_fuzz.py::test_fuzz_long[{i}-joints]": _FINGERS
        for i in (
            "GantryReach-v1",
            "GantryReach-v2",
            "GantryRackRetrieve-v1",
            "GantryRackRetrieve-v2",
            "GantryRackStore-v1",
            "GantryRackStore-v2",
        )
    },
    "tests/test_env_fuzz.py::test_fuzz_long[GantryPickAndPlace-v2-ee]": (
        "known: open fingers driven down onto the box at full speed sink a pad 5.4 mm into it" + _SEE
    ),
    "tests/test_randomization.py::test_scripted_experts_under_the_default_ranges_slow[GantryPickAndPlace-v1-joints]": (
        "known: 298 of 300, the tcp circling 15-25 mm above the box under randomised gains" + _SEE
    ),
}


#: Dense id -> the sparse id of the same task, version and arguments
DENSE_TWINS = {i: t for i in gantry_env.ENV_IDS if (t := sparse_twin(i)) is not None}
SPARSE_IDS = tuple(i for i in gantry_env.ENV_IDS if i not in DENSE_TWINS)
#: (id, control type) of every sparse id
SPARSE_CASES = [(i, ct) for i in SPARSE_IDS for ct in control_types_of(i)]
#: the ids whose slow expert runs are their family's own (``tests/test_stack.py``, ``tests/test_rack.py``:
#: every number of boxes, the contacts counted); ``tests/test_scripted.py``'s slow run leaves them out
FAMILY_SLOW_IDS = ("GantryStack-v1", "GantryRackRetrieve-v1", "GantryRackStore-v1")


def check_rate(label: str, successes: int, n: int, failed: Sequence[int] = ()) -> None:
    """Assert the bar on ``successes`` of ``n`` seeded episodes (``failed``: their seeds, for the message)."""
    low, high = wilson_interval(successes, n)
    assert low >= SLOW_MIN_LOWER_BOUND, (
        f"{label}: {successes} of {n} succeeded, 95 % interval {low:.4f}-{high:.4f}, below "
        f"{SLOW_MIN_LOWER_BOUND} at its lower end; failed seeds: {list(failed)[:20]}"
    )


def check_result(label: str, result: Any) -> None:
    """Assert the bar on an :class:`gantry_env.evaluation.EvalResult` of seeded episodes."""
    failed = [e.seed for e in result.episode_results if not e.success_end]
    n = len(result.episode_results)
    check_rate(label, n - len(failed), n, failed)


def check_expert_runs(
    label: str, results: Sequence[tuple[bool, int | None, int]], limit: int, what: str, max_contacts: int | None = None
) -> None:
    """Print and check a seeded run of the expert (episode i = seed i)."""
    rate = float(np.mean([r[0] for r in results]))
    steps = [r[1] for r in results if r[1] is not None]
    contacts = sum(r[2] for r in results)
    print(
        f"\n{label}: success {rate:.4f} over {len(results)} seeded episodes, steps to success "
        f"max {max(steps, default=None)} of {limit}, {what} {contacts}"
    )
    check_rate(label, sum(bool(r[0]) for r in results), len(results), [s for s, r in enumerate(results) if not r[0]])
    if max_contacts is not None:
        assert contacts <= max_contacts, f"{contacts} {what}"
