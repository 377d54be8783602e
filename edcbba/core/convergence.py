"""The global convergence oracle (no agent can evaluate it; the monitor does)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from edcbba.core.state import NO_WINNER, AgentState


def holders_per_task(states: Sequence[AgentState], n_tasks: int) -> np.ndarray:
    """How many agents hold each task in their bundle."""
    counts = np.zeros(n_tasks, dtype=np.int64)
    for state in states:
        if state.bundle:
            counts[state.bundle] += 1
    return counts


def allocation_conflicts(states: Sequence[AgentState]) -> int:
    """Number of tasks held in the bundles of two or more agents."""
    n_tasks = states[0].winners.shape[0]
    return int(np.count_nonzero(holders_per_task(states, n_tasks) > 1))


def disagreements(states: Sequence[AgentState]) -> int:
    """Number of tasks on which not every agent names the same winner."""
    winners = np.stack([s.winners for s in states])
    return int(np.count_nonzero(np.any(winners != winners[0], axis=0)))


def team_converged(bids: np.ndarray, winners: np.ndarray, states: Sequence[AgentState]) -> bool:
    """:func:`is_converged` for a team whose views are rows of ``bids`` and ``winners``."""
    if not (np.all(winners == winners[0]) and np.all(bids == bids[0])):
        return False
    return is_converged(states)


def is_converged(states: Sequence[AgentState]) -> bool:
    """All agents hold the same winners and bids, each winner holds its task, no task twice."""
    first = states[0]
    for state in states[1:]:
        if not (
            np.array_equal(state.winners, first.winners)
            and np.array_equal(state.winning_bids, first.winning_bids)
        ):
            return False
    n_tasks = first.winners.shape[0]
    holders = holders_per_task(states, n_tasks)
    if np.any(holders > 1):
        return False
    for state in states:
        owned = np.flatnonzero(first.winners == state.index)
        if set(owned.tolist()) != set(state.bundle):
            return False
    assigned = first.winners != NO_WINNER
    return bool(np.all(holders[assigned] == 1))
