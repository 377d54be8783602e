"""The drivers' extra work for some protocols: self-pruned relays and stale evidence.

Self-pruned relays: when may an agent that changed stay silent?

An agent changed only by taking entries exactly as some neighbours sent them may skip its
broadcast if every other neighbour heard each of those senders (by the senders' own
neighbour reports). A neighbour that is itself one of the senders has its own news, not
the others'.
"""

from __future__ import annotations

import numpy as np

from edcbba.core.state import NO_WINNER, TeamState
from edcbba.messages import AsyncState, DeliveredStates, StateMessage
from edcbba.protocols.features import (
    AsyncEvidence,
    NoEvidence,
    NoPruning,
    SentHistory,
    covered_relays,
)
from netsim import Delivery

N = 4  # relay 0; senders 1 and 2; agent 3 a neighbour of all


def _setup(reported: dict[int, list[int]]):
    team = TeamState.initial(N, 2)
    last_bids, last_winners = team.winning_bids.copy(), team.winners.copy()
    # Sender 1 announced task 0 for itself, sender 2 task 1 for itself.
    snapshot_bids = np.zeros((N, 2))
    snapshot_winners = np.full((N, 2), NO_WINNER)
    snapshot_bids[1, 0], snapshot_winners[1, 0] = 7.0, 1
    snapshot_bids[2, 1], snapshot_winners[2, 1] = 5.0, 2
    snapshot = (snapshot_bids, snapshot_winners, np.zeros((N, N)))
    causes = []
    for sender in (1, 2):
        mask = np.zeros(N, dtype=bool)
        mask[reported[sender]] = True
        message = StateMessage(snapshot, sender, 0, mask)
        causes.append(Delivery(sender, 0, message, 100, 0.0, 0.5))
    # The relay took both entries as sent.
    team.winning_bids[0] = [7.0, 5.0]
    team.winners[0] = [1, 2]
    heard = np.zeros((N, N), dtype=bool)
    heard[0, [1, 2, 3]] = True
    changed = np.array([True, False, False, False])
    all_causes = [causes, [], [], []]
    return team, changed, last_bids, last_winners, all_causes, heard


def test_relay_is_covered_when_every_neighbour_heard_every_sender():
    args = _setup({1: [0, 2, 3], 2: [0, 1, 3]})
    assert covered_relays(*args).tolist() == [True, False, False, False]


def test_a_sender_that_did_not_hear_the_other_sender_needs_the_relay():
    # Agent 1 is not a neighbour of 2: it has its own entry but not 2's.
    args = _setup({1: [0, 3], 2: [0, 3]})
    assert not covered_relays(*args)[0]


def test_a_neighbour_that_heard_neither_needs_the_relay():
    args = _setup({1: [0, 2], 2: [0, 1]})
    assert not covered_relays(*args)[0]


def test_an_entry_no_message_carried_is_news():
    team, changed, last_bids, last_winners, causes, heard = _setup({1: [0, 2, 3], 2: [0, 1, 3]})
    # The relay's entry for task 1 is not what sender 2 sent (a table reset, say).
    team.winning_bids[0, 1], team.winners[0, 1] = 4.0, 3
    assert not covered_relays(team, changed, last_bids, last_winners, causes, heard)[0]


def test_own_bids_are_always_news():
    team, changed, last_bids, last_winners, causes, heard = _setup({1: [0, 2, 3], 2: [0, 1, 3]})
    last_winners[0, 1] = 0  # the relay held task 1 before: losing it is its own news
    last_bids[0, 1] = 3.0
    assert not covered_relays(team, changed, last_bids, last_winners, causes, heard)[0]


def _sent(sender: int, round_index: int, bids, winners) -> StateMessage:
    snapshot = (np.zeros((N, 2)), np.full((N, 2), NO_WINNER), np.zeros((N, N)))
    snapshot[0][sender], snapshot[1][sender] = bids, winners
    return StateMessage(snapshot, sender, round_index)


def test_stale_evidence_flags_a_receiver_whatever_the_order_of_its_messages():
    # Agent 0 announced task 0 in round 0. In round 2, neighbour 1 shows it never got
    # that (it still has task 0 free), neighbour 2 shows it did.
    history = SentHistory(N)
    history.sent(_sent(0, 0, [9.0, 0.0], [0, NO_WINNER]))
    missed = Delivery(1, 0, _sent(1, 2, [0.0, 3.0], [NO_WINNER, 1]), 100, 2.0, 2.1)
    heard = Delivery(2, 0, _sent(2, 2, [9.0, 0.0], [0, NO_WINNER]), 100, 2.0, 2.1)
    for order in ([missed, heard], [heard, missed]):
        stale = history.stale(DeliveredStates.of([order, [], [], []]), N, break_ties=False)
        assert stale.tolist() == [True, False, False, False]
    assert not history.stale(DeliveredStates.of([[heard], [], [], []]), N, break_ties=False).any()
    # A message built before agent 0's broadcast says nothing about it.
    early = Delivery(1, 0, _sent(1, 0, [0.0, 3.0], [NO_WINNER, 1]), 100, 0.0, 0.1)
    assert not history.stale(DeliveredStates.of([[early], [], [], []]), N, break_ties=False).any()


def test_async_stale_evidence_counts_a_claim_the_sender_would_still_confirm():
    # Agent 0 sent its bid 9 on task 0 (made at 1). Neighbour 1, building a message well
    # after that, still names agent 2 with a lower bid made at 3: it would take agent 0's
    # claim (row (k, m), confirmed), so it missed that broadcast.
    mine = AsyncState(0, np.array([9.0]), np.array([0]), np.array([1.0]), 1.0)
    evidence = AsyncEvidence()
    evidence.sent(mine)
    missed = AsyncState(1, np.array([5.0]), np.array([2]), np.array([3.0]), 2.0)
    assert evidence.stale(0, missed, frame_s=0.1)
    heard = AsyncState(1, np.array([9.0]), np.array([0]), np.array([1.0]), 2.0)
    assert not evidence.stale(0, heard, frame_s=0.1)


def test_the_do_nothing_features_do_nothing():
    team, changed, last_bids, last_winners, causes, heard = _setup({1: [0, 3], 2: [0, 3]})
    assert (
        not NoEvidence()
        .stale(DeliveredStates.of([[c] for c in causes[0]] + [[], []]), N, False)
        .any()
    )
    pruning = NoPruning()
    assert pruning.causes(N) is None and pruning.neighbours(0) is None
    assert not pruning.covered(team, changed, last_bids, last_winners, causes).any()


def test_stale_evidence_is_the_last_earlier_broadcasts_would_change():
    """`SentHistory.stale` (its kept rows, one compiled loop) against the rule written
    out: per delivery, the receiver's last of its two latest broadcasts made before the
    message's round, and `would_change` on the two rows; over rounds of random sends
    (some agents silent in a round) and messages of every age."""
    from edcbba.core.consensus import would_change

    rng = np.random.default_rng(5)
    n_agents, n_tasks = 6, 12

    def snapshot():
        winners = rng.integers(-1, n_agents, size=(n_agents, n_tasks))
        bids = np.where(winners == NO_WINNER, 0.0, rng.choice([1.0, 2.0], (n_agents, n_tasks)))
        return bids, winners, rng.choice([0.0, 1.0, 2.0], (n_agents, n_agents))

    for break_ties in (False, True):
        history = SentHistory(n_agents)
        kept: list[list[StateMessage]] = [[] for _ in range(n_agents)]
        flagged = 0
        for round_index in range(8):
            views = snapshot()
            full = [[] for _ in range(n_agents)]
            for r in range(n_agents):
                for k in range(n_agents):
                    if k != r and rng.uniform() < 0.5:
                        made = int(rng.integers(0, round_index + 2))
                        message = StateMessage(views, k, made)
                        full[r].append(Delivery(k, r, message, 100, 0.0, 0.1))
            want = np.zeros(n_agents, dtype=bool)
            for r, got in enumerate(full):
                for d in got:
                    mine = next((m for m in kept[r][-1:-3:-1]
                                 if m.round_index < d.payload.round_index), None)  # fmt: skip
                    if mine is not None:
                        theirs = [a[None] for a in d.payload.arrays()]
                        ours = [a[None] for a in mine.arrays()]
                        want[r] |= would_change(np.array([d.sender]), np.array([r]), *theirs,
                                                *ours, break_ties)[0]  # fmt: skip
            got = history.stale(DeliveredStates.of(full), n_agents, break_ties)
            np.testing.assert_array_equal(got, want)
            flagged += int(want.sum())
            for agent in rng.permutation(n_agents)[: rng.integers(0, n_agents + 1)]:
                sent = StateMessage(snapshot(), int(agent), round_index)
                history.sent(sent)
                kept[int(agent)].append(sent)
        assert flagged


def _covered_by_rule(team, changed, last_bids, last_winners, causes, heard):
    """`covered_relays`' rule entry by entry, in numpy: the reference for the loop."""
    covered = np.zeros(len(team.agents), dtype=bool)
    for i in np.flatnonzero(changed):
        if not causes[i]:
            continue
        mine = (team.winners[i] == i) | (last_winners[i] == i)
        moved = (team.winners[i] != last_winners[i]) | (team.winning_bids[i] != last_bids[i])
        carried = np.zeros(moved.shape, dtype=bool)
        for message in causes[i]:
            bids_k, winners_k, _ = message.payload.arrays()
            carried |= (winners_k == team.winners[i]) & (bids_k == team.winning_bids[i])
        if np.any(mine & moved) or np.any(moved & ~carried):
            continue
        covered[i] = all(
            not np.any(np.delete(heard[i], m.sender) & ~np.delete(m.payload.neighbours, m.sender))
            for m in causes[i]
        )
    return covered


def test_the_compiled_rule_is_the_rule_on_random_teams_and_two_snapshots():
    rng = np.random.default_rng(5)
    n, n_tasks = 12, 9
    found = set()
    for _ in range(60):
        team = TeamState.initial(n, n_tasks)
        snapshots = []
        for _ in range(2):  # this round's messages and a late one's
            winners = rng.integers(-1, n, (n, n_tasks))
            bids = np.where(winners == NO_WINNER, 0.0, rng.choice([3.0, 5.0, 7.0], (n, n_tasks)))
            snapshots.append((bids, winners, np.zeros((n, n))))
        last_bids = rng.choice([0.0, 3.0], (n, n_tasks))
        last_winners = np.where(last_bids == 0.0, NO_WINNER, rng.integers(0, n, (n, n_tasks)))
        heard = rng.uniform(size=(n, n)) < 0.4
        causes = [[] for _ in range(n)]
        for i in range(n):
            team.winning_bids[i], team.winners[i] = last_bids[i], last_winners[i]
            for sender in rng.choice(n, rng.integers(0, 4), replace=False).tolist():
                snapshot = snapshots[int(rng.integers(2))]
                reported = rng.uniform(size=n) < 0.8
                causes[i].append(Delivery(sender, i, StateMessage(snapshot, sender, 0, reported),
                                          100, 0.0, 0.5))  # fmt: skip
                # Take some entries as this message sent them.
                taken = rng.uniform(size=n_tasks) < 0.3
                team.winning_bids[i, taken] = snapshot[0][sender, taken]
                team.winners[i, taken] = snapshot[1][sender, taken]
            if rng.uniform() < 0.2:  # an entry no message carried
                team.winning_bids[i, 0], team.winners[i, 0] = 1.0, n - 1
        changed = (team.winning_bids != last_bids).any(1) | (team.winners != last_winners).any(1)
        want = _covered_by_rule(team, changed, last_bids, last_winners, causes, heard)
        got = covered_relays(team, changed, last_bids, last_winners, causes, heard)
        np.testing.assert_array_equal(got, want)
        found.update(want.tolist())
    assert found == {True, False}
