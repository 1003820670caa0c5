"""The summary that every 1,000-episode scripted-expert test prints and asserts (``-m slow``).

``check_expert_runs(label, results, limit, what)`` takes each episode's (success at the end, first
successful step or None, counted contacts) as the task files' ``run_expert`` returns them, prints the
rate, the longest time to success and the contacts, and asserts the issue's bar (at least 99 %
success; the failed seeds in the message) and, where ``max_contacts`` is given, the contact count.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SLOW_EPISODES = 1000
SLOW_MIN_SUCCESS = 0.99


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
    failed = [seed for seed, r in enumerate(results) if not r[0]]
    assert rate >= SLOW_MIN_SUCCESS, f"failed seeds: {failed[:20]}"
    if max_contacts is not None:
        assert contacts <= max_contacts, f"{contacts} {what}"
