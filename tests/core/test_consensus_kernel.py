"""The compiled Table 1 loop decides and merges exactly as the numpy batch does.

Random team views built to reach every kind of row (sender, receiver, nobody, the same
or two different other agents; equal bids broken by index; equal, newer and older
timestamps) are merged both ways and must be bit for bit equal.
"""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.core.consensus import apply_messages_batch
from edcbba.core.consensus_kernel import apply_messages_loop
from edcbba.core.state import NO_WINNER


def _views(rng, n_agents, n_tasks):
    winners = rng.integers(-1, n_agents, size=(n_agents, n_tasks))
    # Few distinct bid and stamp values, so that ties and equal stamps are common.
    bids = rng.choice([0.0, 10.0, 20.0, 30.0], size=(n_agents, n_tasks))
    bids[winners == NO_WINNER] = 0.0
    stamps = rng.choice([0.0, 1.0, 2.0, 3.0], size=(n_agents, n_agents))
    return bids, winners, stamps


@pytest.mark.parametrize("seed", range(12))
def test_the_loop_and_the_batch_agree_on_random_views(seed):
    rng = np.random.default_rng(seed)
    n_agents, n_tasks = 9, 40
    bids, winners, stamps = _views(rng, n_agents, n_tasks)
    snap_bids, snap_winners, snap_stamps = _views(rng, n_agents, n_tasks)
    receivers = rng.permutation(n_agents)[:6]
    senders = np.array([(r + 1 + rng.integers(n_agents - 1)) % n_agents for r in receivers])
    received = rng.choice([2.0, 3.0, 4.0], size=receivers.size)
    # A few messages carry exactly the receiver's view: the loop only merges stamps.
    for b in (0, 3):
        snap_bids[senders[b]] = bids[receivers[b]]
        snap_winners[senders[b]] = winners[receivers[b]]
    same = np.all(snap_bids[senders] == bids[receivers], axis=1) & np.all(
        snap_winners[senders] == winners[receivers], axis=1
    )
    assert same.any()

    a = [x.copy() for x in (bids, winners, stamps)]
    touched_batch = apply_messages_batch(
        *a, receivers, senders, snap_bids[senders], snap_winners[senders], snap_stamps[senders],
        received,
    )  # fmt: skip
    b = [x.copy() for x in (bids, winners, stamps)]
    touched_loop = apply_messages_loop(
        *b, receivers, senders, snap_bids, snap_winners, snap_stamps, received, same
    )
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert sorted(touched_batch.tolist()) == sorted(touched_loop.tolist())
    assert touched_loop.size > 0  # the table did act


def _team_with_bundles(seed, n_agents, n_tasks, k):
    from edcbba.core.state import TeamState

    rng = np.random.default_rng(seed)
    team = TeamState.initial(n_agents, n_tasks)
    bids, winners, stamps = _views(rng, n_agents, n_tasks)
    team.winning_bids[:], team.winners[:], team.timestamps[:] = bids, winners, stamps
    for state in team.agents:  # a bundle the agent believes it wins, in some path order
        tasks = [int(t) for t in rng.permutation(n_tasks)[: rng.integers(0, k + 1)]]
        state.bundle.extend(tasks)
        state.path.extend(rng.permutation(tasks).tolist())
        state.winners[tasks] = state.index
        state.winning_bids[tasks] = rng.choice([10.0, 20.0, 30.0], len(tasks))
    return team


@pytest.mark.parametrize("seed", range(10))
def test_a_whole_round_in_one_loop_equals_the_deliveries_applied_step_by_step(seed):
    """Releases included: bundles and paths as `apply_arrived` leaves them."""
    from edcbba.messages import StateMessage, row_digests
    from edcbba.sync import apply_arrived
    from edcbba.sync_bulk import BulkArrivals, apply_broadcasts
    from netsim import Broadcast, Delivery

    n_agents, n_tasks, k = 10, 30, 4
    rng = np.random.default_rng(1000 + seed)
    sender_view = _team_with_bundles(seed + 50, n_agents, n_tasks, k)
    snapshot = (sender_view.winning_bids.copy(), sender_view.winners.copy(),
                sender_view.timestamps.copy())  # fmt: skip
    broadcasts = []
    for sender in range(n_agents):
        heard = np.array([r for r in range(n_agents) if r != sender and rng.uniform() < 0.6])
        if heard.size:
            message = StateMessage(snapshot, sender, 0)
            arrivals = rng.choice([5.0, 6.0], heard.size)
            broadcasts.append(Broadcast(sender, message, 100, 1.0, heard, arrivals))
    # Some receivers already hold a sender's view: their messages only merge stamps.
    bulk_team, plain_team = (_team_with_bundles(seed, n_agents, n_tasks, k) for _ in range(2))
    for team in (bulk_team, plain_team):
        team.winning_bids[0], team.winners[0] = snapshot[0][1], snapshot[1][1]
    arrived = [[] for _ in range(n_agents)]
    for b in broadcasts:
        for r, t in zip(b.receivers.tolist(), b.arrivals_s.tolist(), strict=True):
            arrived[r].append(Delivery(b.sender, r, b.payload, 100, 1.0, t))
    arrived = [sorted(a, key=lambda d: (d.sender, d.sent_s)) for a in arrived]
    apply_arrived(plain_team, arrived)
    bulk = BulkArrivals.start(lambda: broadcasts, bulk_team)
    bulk.snapshots[id(snapshot[0])] = (snapshot[0], row_digests(snapshot[0], snapshot[1],
                                                                 np.arange(n_agents)))  # fmt: skip
    apply_broadcasts(bulk_team, broadcasts, bulk)
    for name in ("winning_bids", "winners", "timestamps"):
        np.testing.assert_array_equal(getattr(bulk_team, name), getattr(plain_team, name))
    for a, b in zip(bulk_team.agents, plain_team.agents, strict=True):
        assert a.bundle == b.bundle and a.path == b.path
    assert any(len(a.bundle) < len(b.bundle)
               for a, b in zip(bulk_team.agents, _team_with_bundles(seed, n_agents, n_tasks, k).agents,
                               strict=True))  # fmt: skip
