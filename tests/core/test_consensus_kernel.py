"""A round in the compiled loop leaves every view exactly as the numpy path does.

Random team views built to reach every kind of row (sender, receiver, nobody, the same
or two different other agents; equal bids broken by index; equal, newer and older
timestamps), with bundles to release, receive a round of messages both ways; views,
timestamps, bundles and paths must be bit for bit equal.
"""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.core.state import NO_WINNER


def _views(rng, n_agents, n_tasks):
    winners = rng.integers(-1, n_agents, size=(n_agents, n_tasks))
    # Few distinct bid and stamp values, so that ties and equal stamps are common.
    bids = rng.choice([0.0, 10.0, 20.0, 30.0], size=(n_agents, n_tasks))
    bids[winners == NO_WINNER] = 0.0
    stamps = rng.choice([0.0, 1.0, 2.0, 3.0], size=(n_agents, n_agents))
    return bids, winners, stamps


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


@pytest.mark.parametrize(("block", "threads"), [(32, 1), (3, 1), (3, 3)])
@pytest.mark.parametrize("n_tasks", [30, 150])
@pytest.mark.parametrize("two_snapshots", [False, True])
@pytest.mark.parametrize("seed", range(10))
def test_a_whole_round_in_one_loop_equals_the_deliveries_applied_step_by_step(
    seed, two_snapshots, n_tasks, block, threads, monkeypatch
):
    """Releases included: bundles and paths as `apply_arrived` leaves them.

    With ``two_snapshots`` half of the senders' messages come from an earlier round's
    snapshot (a late message), the other half from this round's. With ``block`` 3 the
    loop takes the 10 senders in 4 blocks, each receiver's messages spread over them;
    with ``threads`` 3 the round is split by receiver over 3 threads.
    """
    from edcbba.core import consensus_kernel
    from edcbba.core import threads as core_threads
    from edcbba.messages import StateMessage, row_digests

    monkeypatch.setattr(consensus_kernel, "BLOCK_SENDERS", block)
    monkeypatch.setattr(core_threads, "THREADED_CELLS", 1 if threads > 1 else 1 << 60)
    monkeypatch.setattr(core_threads, "usable_cores", lambda: threads)
    from edcbba.sync import _moved, apply_arrived
    from edcbba.sync_bulk import BulkArrivals, apply_broadcasts
    from netsim import Broadcast, Delivery

    n_agents, k = 10, 4
    rng = np.random.default_rng(1000 + seed)
    snapshots = []
    for extra in (50, 70):
        view = _team_with_bundles(seed + extra, n_agents, n_tasks, k)
        snapshots.append((view.winning_bids.copy(), view.winners.copy(), view.timestamps.copy()))
    snapshot = snapshots[0]
    broadcasts = []
    for sender in range(n_agents):
        heard = np.array([r for r in range(n_agents) if r != sender and rng.uniform() < 0.6])
        if heard.size:
            mine = snapshots[sender % 2] if two_snapshots else snapshot
            message = StateMessage(mine, sender, 0)
            arrivals = rng.choice([5.0, 6.0], heard.size)
            broadcasts.append(Broadcast(sender, message, 100, 1.0, heard, arrivals))
    # Some receivers already hold a sender's view: their messages only merge stamps.
    bulk_team, plain_team = (_team_with_bundles(seed, n_agents, n_tasks, k) for _ in range(2))
    for team in (bulk_team, plain_team):
        team.winning_bids[0], team.winners[0] = snapshot[0][1], snapshot[1][1]
        # Others share only their first tasks with a sender's view.
        for r in (2, 3, 4):
            team.winning_bids[r, :64] = snapshot[0][r + 1, :64]
            team.winners[r, :64] = snapshot[1][r + 1, :64]
    arrived = [[] for _ in range(n_agents)]
    for b in broadcasts:
        for r, t in zip(b.receivers.tolist(), b.arrivals_s.tolist(), strict=True):
            arrived[r].append(Delivery(b.sender, r, b.payload, 100, 1.0, t))
    arrived = [sorted(a, key=lambda d: (d.sender, d.sent_s)) for a in arrived]
    apply_arrived(plain_team, arrived)
    bulk = BulkArrivals.start(lambda: broadcasts, bulk_team)
    for mine in snapshots:
        bulk.snapshots[id(mine[0])] = (mine[0], row_digests(mine[0], mine[1],
                                                           np.arange(n_agents)))  # fmt: skip
    before = (bulk_team.winning_bids.copy(), bulk_team.winners.copy())
    _, moved = apply_broadcasts(bulk_team, broadcasts, bulk)
    # The rows the round moved, as the deliveries path finds them by comparing.
    np.testing.assert_array_equal(moved, _moved(bulk_team, *before))
    for name in ("winning_bids", "winners", "timestamps"):
        np.testing.assert_array_equal(getattr(bulk_team, name), getattr(plain_team, name))
    for a, b in zip(bulk_team.agents, plain_team.agents, strict=True):
        assert a.bundle == b.bundle and a.path == b.path
    assert any(len(a.bundle) < len(b.bundle)
               for a, b in zip(bulk_team.agents, _team_with_bundles(seed, n_agents, n_tasks, k).agents,
                               strict=True))  # fmt: skip


@pytest.mark.parametrize("parts", [1, 2, 3, 7])
@pytest.mark.parametrize("seed", range(5))
def test_a_split_round_gives_each_receiver_all_its_pairs_in_order(seed, parts):
    """Every pair in exactly one part, a receiver's all in the same one, in order."""
    from edcbba.core.consensus_kernel import _receiver_parts

    rng = np.random.default_rng(seed)
    receivers = rng.integers(0, 40, size=500)
    split = _receiver_parts(receivers, 40, parts)
    assert len(split) == parts
    np.testing.assert_array_equal(np.sort(np.concatenate(split)), np.arange(500))
    owner = {}
    for n, pairs in enumerate(split):
        assert np.all(np.diff(pairs) > 0)
        for r in np.unique(receivers[pairs]).tolist():
            assert owner.setdefault(r, n) == n
    # About as many pairs each: within the largest receiver's count of an equal share.
    most = np.bincount(receivers).max()
    assert all(abs(len(pairs) - 500 / parts) <= most for pairs in split)


@pytest.mark.parametrize("seed", range(6))
def test_longest_hops_is_the_longest_finite_shortest_path(seed):
    """Against scipy's breadth-first shortest paths, on directed graphs with parts apart."""
    from scipy.sparse import coo_array
    from scipy.sparse.csgraph import shortest_path

    from edcbba.core.consensus_kernel import longest_hops

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 60))
    edges = int(rng.integers(0, 3 * n))
    senders, receivers = rng.integers(0, n, edges), rng.integers(0, n, edges)
    keep = senders != receivers
    senders, receivers = senders[keep], receivers[keep]
    graph = coo_array((np.ones(senders.size), (senders, receivers)), shape=(n, n))
    hops = shortest_path(graph.tocsr(), unweighted=True)
    assert longest_hops(n, senders, receivers) == int(hops[np.isfinite(hops)].max(initial=0))
