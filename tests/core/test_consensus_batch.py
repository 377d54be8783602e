"""The batched consensus step equals applying each message on its own."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edcbba.core.consensus import apply_message, apply_messages_batch
from edcbba.core.state import NO_WINNER, AgentState, TeamState

N_AGENTS, N_TASKS = 5, 7


def _random_view(rng: np.random.Generator):
    # Few distinct values, so that equal bids, equal stamps and shared winners are common.
    bids = rng.choice([0.0, 1.0, 2.0, 3.0], N_TASKS)
    winners = rng.integers(-1, N_AGENTS, N_TASKS)
    bids[winners == NO_WINNER] = 0.0
    stamps = rng.choice([0.0, 1.0, 2.0], N_AGENTS)
    return bids, winners, stamps


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_batch_step_equals_sequential_messages(seed):
    rng = np.random.default_rng(seed)
    team = TeamState.initial(N_AGENTS, N_TASKS)
    for i in range(N_AGENTS):
        team.winning_bids[i], team.winners[i], team.timestamps[i] = _random_view(rng)
    receivers = rng.permutation(N_AGENTS)[: rng.integers(1, N_AGENTS + 1)]
    senders = np.array([rng.choice([a for a in range(N_AGENTS) if a != r]) for r in receivers])
    messages = [_random_view(rng) for _ in receivers]
    received = rng.choice([2.0, 3.0], receivers.size)

    expected = []
    for r, k, (y, z, s), t in zip(receivers, senders, messages, received, strict=True):
        # No bundles: apply_message's release step has nothing to do.
        state = AgentState(
            int(r), team.winning_bids[r].copy(), team.winners[r].copy(), team.timestamps[r].copy()
        )
        apply_message(state, int(k), y, z, s, float(t))
        expected.append(state)

    apply_messages_batch(
        team.winning_bids,
        team.winners,
        team.timestamps,
        receivers,
        senders,
        np.stack([m[0] for m in messages]),
        np.stack([m[1] for m in messages]),
        np.stack([m[2] for m in messages]),
        received,
    )
    for state in expected:
        np.testing.assert_array_equal(team.winning_bids[state.index], state.winning_bids)
        np.testing.assert_array_equal(team.winners[state.index], state.winners)
        np.testing.assert_array_equal(team.timestamps[state.index], state.timestamps)


def test_team_rows_are_the_agents_views():
    team = TeamState.initial(3, 4)
    team.agents[1].winning_bids[2] = 5.0
    assert team.winning_bids[1, 2] == 5.0
    team.winners[2, 0] = 1
    assert team.agents[2].winners[0] == 1
