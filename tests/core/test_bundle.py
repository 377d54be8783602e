"""Bundle construction (Algorithm 3 of Choi, Brunet & How 2009) and release."""

from __future__ import annotations

import math

from edcbba.core.bundle import build_bundle, release_outbid
from edcbba.core.state import NO_WINNER, AgentState


def test_builds_greedily_in_order(line_score):
    state = AgentState.initial(0, n_agents=1, n_tasks=3)
    assert build_bundle(state, line_score, bundle_size=2)
    # First the best single task (5 m away), then the best marginal gain given it.
    assert state.bundle == [0, 1]
    assert state.path == [0, 1]
    assert math.isclose(state.winning_bids[0], 100 * math.exp(-0.5), rel_tol=1e-12)
    assert math.isclose(state.winning_bids[1], 100 * math.exp(-1.0), rel_tol=1e-12)
    assert state.winners.tolist() == [0, 0, NO_WINNER]
    # Full: a second call adds nothing.
    assert not build_bundle(state, line_score, bundle_size=2)


def test_bundle_never_exceeds_size(line_score):
    state = AgentState.initial(0, 1, 3)
    build_bundle(state, line_score, bundle_size=1)
    assert state.bundle == [0]


def test_skips_tasks_it_cannot_outbid(line_score):
    state = AgentState.initial(0, n_agents=2, n_tasks=3)
    state.winning_bids[0] = 99.0  # agent 1 bids more than 100 e^{-0.5} on task 0
    state.winners[0] = 1
    build_bundle(state, line_score, bundle_size=1)
    # Next best is task 1 from the start: 10 m, 100 e^{-1}.
    assert state.bundle == [1]
    assert state.winners[0] == 1


def test_equal_bid_goes_to_lower_agent_index(line_score):
    bid = 100 * math.exp(-0.5)
    low = AgentState.initial(0, n_agents=2, n_tasks=3)
    low.winning_bids[0], low.winners[0] = bid, 1  # agent 1 holds it with the same bid
    build_bundle(low, line_score, bundle_size=1)
    assert low.bundle == [0]  # 0 < 1: agent 0 takes it

    high = AgentState.initial(1, n_agents=2, n_tasks=3)
    high.winning_bids[0], high.winners[0] = bid, 0
    high.timestamps[:] = 0
    # Agent 1 at the same place would bid the same on task 0 but loses the tie.
    from edcbba.core.score import TimeDiscountedReward
    from tests.conftest import make_world

    score = TimeDiscountedReward(make_world([[0, 0], [0, 0]], [[3, 4], [6, 8], [90, 0]]))
    build_bundle(high, score, bundle_size=1)
    assert high.bundle == [1]


def test_no_bid_when_the_gain_is_not_positive():
    from edcbba.core.score import TimeDiscountedReward
    from tests.conftest import make_world

    # exp(-1000) underflows to 0: the only task is worth nothing, so no bid is placed.
    score = TimeDiscountedReward(make_world([[0, 0]], [[1, 0]], discount=1000.0))
    state = AgentState.initial(0, 1, 1)
    assert score.marginal_gains(0, [])[0][0] == 0.0
    assert not build_bundle(state, score, bundle_size=1)
    assert state.bundle == [] and state.winners[0] == NO_WINNER


def test_release_drops_outbid_task_and_everything_after(line_score):
    state = AgentState.initial(0, n_agents=2, n_tasks=3)
    build_bundle(state, line_score, bundle_size=3)
    assert state.bundle == [0, 1, 2]
    state.winners[1] = 1  # outbid on the second task
    state.winning_bids[1] = 80.0
    assert release_outbid(state)
    assert state.bundle == [0]
    assert state.path == [0]
    assert state.winners.tolist() == [0, 1, NO_WINNER]  # task 2 reset: its bid assumed task 1
    assert state.winning_bids[2] == 0.0
    assert not release_outbid(state)
