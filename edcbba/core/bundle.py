"""Bundle construction and release (Algorithm 3 of Choi, Brunet & How 2009)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import NO_WINNER, AgentState, TeamState


def build_bundle(state: AgentState, score: TimeDiscountedReward, bundle_size: int) -> bool:
    """Add tasks to the bundle greedily until it is full or nothing is worth bidding on.

    A task is eligible when the agent's bid beats the best bid it knows of (equal bids go
    to the lower agent index); the best eligible task is taken (ties to the lower task
    index) unless its bid is not positive.

    Returns:
        True if a task was added.
    """
    i = state.index
    y, z = state.winning_bids, state.winners
    added = False
    # A score that plans start times (`edcbba.core.window_score`) records each insertion.
    inserted = getattr(score, "inserted", None)
    while len(state.bundle) < bundle_size:
        gains, positions = score.marginal_gains(i, state.path)
        beats = (gains > y) | ((gains == y) & (z != NO_WINNER) & (i < z))
        if state.bundle:
            beats[state.bundle] = False
        candidates = np.where(beats, gains, -np.inf)
        j = int(np.argmax(candidates))
        if not beats[j] or gains[j] <= 0.0:
            break
        state.bundle.append(j)
        state.path.insert(int(positions[j]), j)
        if inserted is not None:
            inserted(i, j)
        y[j] = gains[j]
        z[j] = i
        added = True
    return added


def build_bundles(
    team: TeamState, agents: Sequence[int], score: TimeDiscountedReward, bundle_size: int
) -> None:
    """`build_bundle` for several agents of a team, their gains computed together.

    Each agent adds tasks by the same rule and in the same order as `build_bundle`; the
    agents only read and write their own rows, so building them side by side is
    building them one by one. Where the score batches them (`batches_bundles`: the
    default score and the time-window score), each iteration's gains and choice come
    from its `best_additions` (its gains bit for bit `marginal_gains`'); any other score
    (missions, a subclass) is built agent by agent.
    """
    batches = getattr(score, "batches_bundles", None)
    if batches is None or not batches():
        for i in agents:
            build_bundle(team.agents[i], score, bundle_size)
        return
    bids, winners = team.winning_bids, team.winners
    inserted = getattr(score, "inserted", None)
    active = [team.agents[i] for i in agents if len(team.agents[i].bundle) < bundle_size]
    while active:
        tasks, gains, positions = score.best_additions(
            [state.index for state in active], [state.path for state in active], bids, winners
        )
        still = []
        for a in np.flatnonzero(tasks >= 0).tolist():
            state, j = active[a], int(tasks[a])
            state.bundle.append(j)
            state.path.insert(int(positions[a]), j)
            if inserted is not None:
                inserted(state.index, j)
            state.winning_bids[j] = gains[a]
            state.winners[j] = state.index
            if len(state.bundle) < bundle_size:
                still.append(state)
        active = still


def release_outbid(state: AgentState) -> bool:
    """Drop the first task the agent no longer wins and everything added after it.

    The bids on the tasks after it were computed on a path that no longer exists, so
    those that still name this agent are reset (no bid, no winner).

    Returns:
        True if any task left the bundle.
    """
    i = state.index
    lost = next((n for n, task in enumerate(state.bundle) if state.winners[task] != i), None)
    if lost is None:
        return False
    dropped = state.bundle[lost:]
    for task in dropped[1:]:
        if state.winners[task] == i:
            state.winning_bids[task] = 0.0
            state.winners[task] = NO_WINNER
    del state.bundle[lost:]
    gone = set(dropped)
    state.path = [task for task in state.path if task not in gone]
    return True
