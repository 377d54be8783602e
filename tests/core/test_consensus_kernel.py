"""A round in the compiled loop leaves every view exactly as the numpy path does.

Random team views built to reach every kind of row (sender, receiver, nobody, the same
or two different other agents; equal bids broken by index; equal, newer and older
timestamps), with bundles to release, receive a round of messages both ways; views,
timestamps, bundles and paths must be bit for bit equal.
"""

from __future__ import annotations

import itertools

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


def _deliveries(rng, n_agents, snapshots, arrivals=(5.0, 6.0)):
    """Each receiver hears most senders, each message from one of ``snapshots``, some
    senders twice (a late copy), in no particular order."""
    from edcbba.messages import StateMessage
    from netsim import Delivery

    arrived = [[] for _ in range(n_agents)]
    for r in range(n_agents):
        for k in range(n_agents):
            for _ in range(int(rng.choice([0, 1, 1, 2]))):
                if k != r:
                    mine = snapshots[int(rng.integers(len(snapshots)))]
                    message = StateMessage(mine, k, int(rng.integers(0, 3)))
                    arrival = float(rng.choice(arrivals))
                    arrived[r].append(Delivery(k, r, message, 100, 1.0, arrival))
        rng.shuffle(arrived[r])
    return arrived


@pytest.mark.parametrize("hashed", [False, True])
@pytest.mark.parametrize("threads", [1, 3])
@pytest.mark.parametrize("break_ties", [False, True])
@pytest.mark.parametrize("n_snapshots", [1, 2, 12])
@pytest.mark.parametrize("seed", range(8))
def test_deliveries_in_one_loop_equal_the_numpy_steps(
    seed, n_snapshots, break_ties, threads, hashed, monkeypatch
):
    """`apply_compiled` against `apply_arrived`: views, timestamps, bundles, paths, the
    rows moved and the deliveries that changed each receiver (relay pruning's causes),
    with and without the tie-break. The messages' snapshots are read as they are (1),
    set one above the other (2) or gathered row by row (12); with ``threads`` 3 the
    pairs are split by receiver over 3 threads; ``hashed``: messages equal to their
    receiver's view (some are) recognised by row hash."""
    from edcbba.core import threads as core_threads
    from edcbba.messages import DeliveredStates
    from edcbba.sync import _moved, apply_arrived, apply_compiled
    from edcbba.sync_bulk import RowHashes

    monkeypatch.setattr(core_threads, "THREADED_CELLS", 1 if threads > 1 else 1 << 60)
    monkeypatch.setattr(core_threads, "usable_cores", lambda: threads)
    n_agents, n_tasks, k = 10, 40, 4
    rng = np.random.default_rng(2000 + seed)
    snapshots = []
    for extra in range(n_snapshots):
        view = _team_with_bundles(seed + 50 + extra, n_agents, n_tasks, k)
        snapshots.append((view.winning_bids.copy(), view.winners.copy(), view.timestamps.copy()))
    arrived = _deliveries(rng, n_agents, snapshots)
    compiled, plain = (_team_with_bundles(seed, n_agents, n_tasks, k) for _ in range(2))
    for team in (compiled, plain):  # some receivers hold the view of one they hear
        for r in range(0, n_agents, 3):
            if arrived[r]:
                bids_k, winners_k, _ = arrived[r][-1].payload.arrays()
                team.winning_bids[r], team.winners[r] = bids_k, winners_k
    before = (plain.winning_bids.copy(), plain.winners.copy())
    causes_compiled = [[] for _ in range(n_agents)]
    causes_plain = [[] for _ in range(n_agents)]
    hashes = RowHashes.of_team(compiled) if hashed else None
    states = DeliveredStates.of(arrived)
    if hashed:
        equal = hashes.digests[states.receivers] == states.sender_hashes(hashes)
        assert equal.all(axis=1).any()  # the hash test has something to recognise
    moved = apply_compiled(compiled, states, causes_compiled, break_ties, hashes)
    apply_arrived(plain, arrived, causes_plain, break_ties)
    np.testing.assert_array_equal(moved, _moved(plain, *before))
    for name in ("winning_bids", "winners", "timestamps"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(plain, name))
    for a, b in zip(compiled.agents, plain.agents, strict=True):
        assert a.bundle == b.bundle and a.path == b.path
    assert causes_compiled == causes_plain
    assert moved.any() and any(causes_plain)


@pytest.mark.parametrize("break_ties", [False, True])
def test_with_no_newer_stamp_the_table_changes_only_entries_naming_the_sender(break_ties):
    """Every case of Table 1 (and the tie-break) where no stamp the table reads is
    newer in the message: an update, or a reset of a held entry, only where the
    message's or the receiver's winner is the sender (what the stale loop relies on)."""
    from edcbba.core.consensus import _TABLE, NOBODY, OTHER, RECEIVER, RESET, SENDER, UPDATE
    from edcbba.core.consensus_kernel import _action

    i, k, n_agents = 0, 1, 4  # receiver, sender, two others
    changes = 0
    for zk, zi in itertools.product(range(-1, n_agents), repeat=2):
        for yk, yi in itertools.product([0.0, 10.0, 20.0], repeat=2):
            for view in itertools.product([1.0, 2.0], repeat=n_agents):
                stamps_i = np.array([view])
                for drop in itertools.product([0.0, 1.0], repeat=n_agents):
                    stamps_k = stamps_i - np.array([drop])
                    # The receiver's and the sender's columns, any value at all.
                    for own in ([0.0, 0.0], [9.0, 0.0], [0.0, 9.0], [9.0, 9.0]):
                        stamps_k[0, [i, k]] = own
                        action = _action(i, k, zk, zi, yk, yi, stamps_k, 0, stamps_i, 0,
                                         break_ties, _TABLE, NO_WINNER, SENDER, RECEIVER,
                                         NOBODY, OTHER, UPDATE)  # fmt: skip
                        if action == UPDATE or (action == RESET and (zi != NO_WINNER or yi)):
                            assert k in (zk, zi), (zk, zi, yk, yi, view, drop, own)
                            changes += 1
    assert changes > 0


def _alike(rng, view, message, n_agents, n_tasks):
    """Every row made one base row but in a few entries, some of them -0.0 or NaN bids.

    The rows of a round as the stale-evidence loop meets them: most entries are the
    reference it writes the rows against.
    """
    base = _views(rng, 1, n_tasks)
    for bids, winners, _ in (view, message):
        bids[:], winners[:] = base[0][0], base[1][0]
        for row in range(n_agents):
            tasks = rng.integers(n_tasks, size=3)
            winners[row, tasks] = rng.integers(-1, n_agents, 3)
            bids[row, tasks] = rng.choice([0.0, -0.0, 10.0, 20.0, np.nan], 3)


@pytest.mark.parametrize("older", [False, True])
@pytest.mark.parametrize("alike", [False, True])
@pytest.mark.parametrize("threads", [1, 3])
@pytest.mark.parametrize("break_ties", [False, True])
@pytest.mark.parametrize("seed", range(10))
def test_would_change_rows_is_would_change(seed, break_ties, threads, alike, older, monkeypatch):
    """The compiled test on stacked rows against `consensus.would_change` on gathered
    ones; few values, so that equal stamps (the tie-break's cases) are common. With
    ``threads`` 3 the pairs are split into 3 ranges, one thread each. ``alike``: the
    rows share most entries (`_alike`). ``older``: the messages' stamps are no later
    than any view's (the loop decides only the entries naming the sender), but for one
    column in some rows, which is now and then the pair's receiver or sender."""
    from edcbba.core import threads as core_threads
    from edcbba.core.consensus import would_change
    from edcbba.core.evidence_kernel import senders_that_would_change, would_change_rows

    monkeypatch.setattr(core_threads, "THREADED_CELLS", 1 if threads > 1 else 1 << 60)
    monkeypatch.setattr(core_threads, "usable_cores", lambda: threads)

    rng = np.random.default_rng(3000 + seed)
    n_agents, n_tasks, n_pairs = 8, 30, 200
    view = _views(rng, n_agents, n_tasks)
    message = _views(rng, n_agents, n_tasks)
    # Some message rows equal a view row but in a few entries.
    for row in range(0, n_agents, 2):
        message[0][row], message[1][row] = view[0][row].copy(), view[1][row].copy()
        message[1][row, rng.integers(n_tasks, size=2)] = rng.integers(-1, n_agents, 2)
    if alike:
        _alike(rng, view, message, n_agents, n_tasks)
    if older:
        message[2][:] = 0.0
        later = rng.uniform(size=n_agents) < 0.3
        message[2][later, rng.integers(n_agents, size=int(later.sum()))] = 5.0
    receivers = rng.integers(n_agents, size=n_pairs)
    senders = rng.integers(n_agents, size=n_pairs)
    view_rows = rng.integers(n_agents, size=n_pairs)
    message_rows = rng.integers(n_agents, size=n_pairs)
    near = rng.uniform(size=n_pairs) < 0.5  # a view against its nearly equal message row
    view_rows[near] = 2 * rng.integers(n_agents // 2, size=int(near.sum()))
    message_rows[near] = view_rows[near]
    got = would_change_rows(receivers, senders, view, view_rows, message, message_rows,
                            break_ties)  # fmt: skip
    want = would_change(receivers, senders, *(a[view_rows] for a in view),
                        *(a[message_rows] for a in message), break_ties)  # fmt: skip
    np.testing.assert_array_equal(got, want)
    assert got.any() and not got.all()
    # Per sender, as the stale evidence reads it: some pair of its would change. Half
    # of the senders keep only their pairs that would not, the others also their last
    # pair that would (a loop that skips a pair it should not misses it).
    keep = ~want
    for k in range(n_agents // 2, n_agents):
        keep[np.flatnonzero(want & (senders == k))[-1:]] = True
    found = senders_that_would_change(receivers[keep], senders[keep], view, view_rows[keep],
                                      message, message_rows[keep], break_ties,
                                      n_agents)  # fmt: skip
    np.testing.assert_array_equal(found, np.bincount(senders[want & keep], minlength=n_agents) > 0)
    assert found.any() and not found.all()
