"""A sync round's consensus as one compiled loop: Table 1, the timestamp merge, the releases.

The same decisions as `edcbba.core.consensus.decide_elements` (its compiled table, its
classification, the same comparisons) and the same release as
`edcbba.core.bundle.release_outbid`, with no arithmetic, so the results are bit for bit
those of the numpy path (`edcbba.sync.apply_arrived`). Only the entries where a message
and its receiver's view differ are looked at, and nothing is gathered or copied: for a
round's many small messages numpy's fixed cost per call would dominate
(`benchmarks/README.md`). The pairs are taken by block of senders, each receiver's in
their order, so that the rows a block reads stay in the cache. Compiled by numba on
first use, cached next to this file. The whole broadcasts' path (`apply_round`) takes
Table 1 as written; the deliveries' path (`apply_pairs`) also breaks ties as
`edcbba.core.consensus.tie_updates` does, where asked. The protocols' own tests of the
same rows (stale evidence, overhearing, relay pruning) are `edcbba.core.evidence_kernel`.
"""

from __future__ import annotations

import numba
import numpy as np

from edcbba.core import threads
from edcbba.core.consensus import _TABLE, NOBODY, OTHER, RECEIVER, RESET, SENDER, UPDATE
from edcbba.core.state import NO_WINNER

__all__ = ["BLOCK_SENDERS", "apply_pairs", "apply_round", "longest_hops"]

BLOCK_SENDERS = 32
"""Senders whose messages a round's loop takes together (their rows held in the cache).

At N_a = 1000 (40 KB of rows a sender) a busy round's loop took 0.81 s at 32 against
1.46 s taking receivers one by one; 16 to 128 were within 15% of it
(`benchmarks/README.md`).
"""


@numba.njit(cache=True, nogil=True)
def _who(z, i, k, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls):
    """Whom a winner entry names, from receiver ``i``'s side (`consensus._classify`)."""
    if z == k:
        return sender_cls
    if z == i:
        return receiver_cls
    if z == no_winner:
        return nobody_cls
    return other_cls


@numba.njit(cache=True, nogil=True)
def _action(i, k, zk, zi, yk, yi, stamps_k, row_k, stamps_i, row_i, break_ties, table,
            no_winner, sender_cls, receiver_cls, nobody_cls, other_cls, update):  # fmt: skip
    """Table 1 on one entry where the views differ, and `consensus.tie_updates` if asked.

    Receiver ``i`` holds (``zi``, ``yi``) and stamps row ``row_i`` of ``stamps_i``; the
    message of ``k`` carries (``zk``, ``yk``) and stamps row ``row_k`` of ``stamps_k``.
    """
    zk_at = 0 if zk == no_winner else zk
    zi_at = 0 if zi == no_winner else zi
    sk_zk, si_zk = stamps_k[row_k, zk_at], stamps_i[row_i, zk_at]
    sk_zi, si_zi = stamps_k[row_k, zi_at], stamps_i[row_i, zi_at]
    ck = _who(zk, i, k, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls)
    ci = _who(zi, i, k, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls)
    outbid = (yk > yi) or (yk == yi and zk < zi)
    index = ck * 4 + ci
    index = index * 2 + (1 if zk == zi else 0)
    index = index * 2 + (1 if sk_zk > si_zk else 0)
    index = index * 2 + (1 if sk_zi > si_zi else 0)
    index = index * 2 + (1 if outbid else 0)
    index = index * 2 + (1 if si_zk > sk_zk else 0)
    action = table[index]
    if break_ties and ci == other_cls:
        if ck == sender_cls:
            tie = sk_zi == si_zi
        else:
            tie = (
                ck == other_cls
                and zk != zi
                and sk_zk >= si_zk
                and sk_zi >= si_zi
                and (sk_zk > si_zk or sk_zi > si_zi)
            )
        if tie:
            action = update
    return action


@numba.njit(cache=True, nogil=True)
def _apply_one(bids, winners, stamps, i, k, row, bids_k, winners_k, stamps_k, received_s, same,
               break_ties, table, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls,
               update, reset, merged):  # fmt: skip
    """Sender ``k``'s message (``row`` of the snapshots) to receiver ``i``: table, stamps.

    True if the table updated or reset an entry (as `consensus.apply_messages_batch`
    counts a receiver it touched). ``merged``: room for a row of timestamps.
    """
    n_tasks = bids.shape[1]
    n_agents = stamps.shape[1]
    moved = False
    # The merged timestamps first, into ``merged``: the table reads both stamp rows at
    # the winners' columns, which then come from the cache, not from memory one by one
    # (at N_a = 1000, 0.44 s against 0.67 s for a synthetic round of 180 000 pairs).
    for m in range(n_agents):
        sk, si = stamps_k[row, m], stamps[i, m]
        merged[m] = sk if sk > si else si
    if not same:
        for j in range(n_tasks):
            zk = winners_k[row, j]
            zi = winners[i, j]
            yk = bids_k[row, j]
            yi = bids[i, j]
            if zk == zi and yk == yi:
                continue
            action = _action(i, k, zk, zi, yk, yi, stamps_k, row, stamps, i, break_ties, table,
                             no_winner, sender_cls, receiver_cls, nobody_cls, other_cls,
                             update)  # fmt: skip
            if action == update:
                bids[i, j] = yk
                winners[i, j] = zk
                moved = True
            elif action == reset:
                bids[i, j] = 0.0
                winners[i, j] = no_winner
                moved = True
    # Written after the table, which reads the stamps as they were: s_in = max(s_in,
    # s_kn) for n != i, s_ik = reception.
    own = stamps[i, i]
    for m in range(n_agents):
        stamps[i, m] = merged[m]
    stamps[i, i] = own
    stamps[i, k] = received_s
    return moved


@numba.njit(cache=True, nogil=True)
def _release(bids, winners, i, bundle, bundle_len, path, path_len, no_winner):
    """`edcbba.core.bundle.release_outbid` on array bundles and paths; True if it dropped."""
    lost = -1
    for n in range(bundle_len[i]):
        if winners[i, bundle[i, n]] != i:
            lost = n
            break
    if lost < 0:
        return False
    for n in range(lost + 1, bundle_len[i]):
        task = bundle[i, n]
        if winners[i, task] == i:
            bids[i, task] = 0.0
            winners[i, task] = no_winner
    kept = 0
    for n in range(path_len[i]):
        task = path[i, n]
        dropped = False
        for m in range(lost, bundle_len[i]):
            if bundle[i, m] == task:
                dropped = True
                break
        if not dropped:
            path[i, kept] = task
            kept += 1
    path_len[i] = kept
    bundle_len[i] = lost
    return True


@numba.njit(cache=True, nogil=True)
def _blocked_order(receivers, senders, n_agents, block):
    """The pairs by block of ``block`` senders, then by receiver, else as given (stable)."""
    n_keys = (n_agents // block + 1) * n_agents
    starts = np.zeros(n_keys + 1, dtype=np.int64)
    for p in range(receivers.shape[0]):
        starts[(senders[p] // block) * n_agents + receivers[p] + 1] += 1
    for key in range(n_keys):
        starts[key + 1] += starts[key]
    order = np.empty(receivers.shape[0], dtype=np.int64)
    for p in range(receivers.shape[0]):
        key = (senders[p] // block) * n_agents + receivers[p]
        order[starts[key]] = p
        starts[key] += 1
    return order


@numba.njit(cache=True, nogil=True)
def _round_kernel(bids, winners, stamps, receivers, senders, rows, received_s, digests,
                  sender_hash, bids_k, winners_k, stamps_k, bundle, bundle_len, path, path_len,
                  table, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls, update,
                  reset, before_bids, before_winners, block, break_ties):  # fmt: skip
    n_agents = bids.shape[0]
    merged = np.empty(stamps.shape[1], dtype=stamps.dtype)
    changed = np.zeros(n_agents, dtype=np.bool_)
    released = np.zeros(n_agents, dtype=np.bool_)
    touched = np.zeros(receivers.shape[0], dtype=np.bool_)
    # Row ``slot[i]`` of the ``before_`` buffers: receiver i's (y, z) before the round.
    slot = np.full(n_agents, -1, dtype=np.int64)
    used = 0
    for p in _blocked_order(receivers, senders, n_agents, block):
        i = receivers[p]
        same = (
            (not changed[i])
            and digests[i, 0] == sender_hash[p, 0]
            and (digests[i, 1] == sender_hash[p, 1])
        )
        if not same and slot[i] < 0:
            slot[i] = used
            before_bids[used] = bids[i]
            before_winners[used] = winners[i]
            used += 1
        if _apply_one(bids, winners, stamps, i, senders[p], rows[p], bids_k, winners_k, stamps_k,
                      received_s[p], same, break_ties, table, no_winner, sender_cls,
                      receiver_cls, nobody_cls, other_cls, update, reset, merged):  # fmt: skip
            changed[i] = True
            touched[p] = True
            if _release(bids, winners, i, bundle, bundle_len, path, path_len, no_winner):
                released[i] = True
    # Moved: a row that differs from what it was before the round (changed and changed
    # back is not), as `edcbba.sync._moved` compares.
    moved = np.zeros(n_agents, dtype=np.bool_)
    for i in range(n_agents):
        if changed[i]:
            r = slot[i]
            for j in range(bids.shape[1]):
                if bids[i, j] != before_bids[r, j] or winners[i, j] != before_winners[r, j]:
                    moved[i] = True
                    break
    return released, moved, touched


@numba.njit(cache=True, nogil=True)
def longest_hops(n_nodes, senders, receivers):
    """The longest finite shortest path, in hops, of the graph of edges sender -> receiver.

    A breadth-first search from every node, over the edges in compressed rows.
    """
    starts = np.zeros(n_nodes + 1, dtype=np.int64)
    for e in range(senders.shape[0]):
        starts[senders[e] + 1] += 1
    for v in range(n_nodes):
        starts[v + 1] += starts[v]
    heads = np.empty(senders.shape[0], dtype=np.int64)
    fill = starts[:-1].copy()
    for e in range(senders.shape[0]):
        heads[fill[senders[e]]] = receivers[e]
        fill[senders[e]] += 1
    depth = np.full(n_nodes, -1, dtype=np.int64)
    queue = np.empty(n_nodes, dtype=np.int64)
    longest = 0
    for source in range(n_nodes):
        depth[:] = -1
        depth[source] = 0
        queue[0] = source
        head, tail = 0, 1
        while head < tail:
            v = queue[head]
            head += 1
            for e in range(starts[v], starts[v + 1]):
                w = heads[e]
                if depth[w] < 0:
                    depth[w] = depth[v] + 1
                    longest = max(longest, depth[w])
                    queue[tail] = w
                    tail += 1
    return longest


def apply_round(
    team, receivers, senders, received_s, digests, sender_hash, snapshots, groups
) -> np.ndarray:
    """A whole round of `edcbba.sync_bulk.apply_broadcasts` in one loop, releases included.

    Pair b is sender ``senders[b]``'s row of snapshot ``groups[b]`` (of ``snapshots``,
    each the whole team's (y, z, s) when it was sent) to ``receivers[b]``; each receiver
    takes its pairs in the order given. Receivers do not depend on one another (the
    messages carry copies), so the loop goes through the pairs by block of
    `BLOCK_SENDERS` senders and, within a block, by receiver: the block's sender rows
    stay in the cache for every receiver that reads them, where taking one receiver at
    a time would read each sender's rows from memory once per receiver (at N_a = 1000,
    40 KB a pair, 183 000 pairs a round). A receiver the table changes releases what
    it was outbid on (`release_outbid`, on array copies of the bundles and paths,
    written back to the agents it changed); a receiver changed earlier in the round is
    not compared by hash again. Table 1 as written (no tie-break). A round of at least
    `edcbba.core.threads.THREADED_CELLS` is split by receiver over the cores, to the same result.

    Returns:
        Per agent: do its winning bids or winners differ from before the round?
    """
    n_agents = len(team.agents)
    if len(snapshots) == 1:
        (bids_k, winners_k, stamps_k), rows = snapshots[0], senders
    else:  # messages of earlier rounds too: their snapshots one above the other
        stacked = (np.concatenate(arrays) for arrays in zip(*snapshots, strict=True))
        bids_k, winners_k, stamps_k = stacked
        rows = groups * n_agents + senders
    moved, _ = _apply_pairs(team, receivers, senders, rows, received_s, digests, sender_hash,
                            (bids_k, winners_k, stamps_k), False)  # fmt: skip
    return moved


def apply_pairs(team, receivers, senders, rows, received_s, arrays, break_ties, hashes=None):
    """`edcbba.sync.apply_arrived` in one loop: each receiver's messages in their order.

    Pair b is row ``rows[b]`` of ``arrays`` (y, z, s stacked: `edcbba.messages.
    DeliveredStates`), sent by ``senders[b]``, received by ``receivers[b]`` at
    ``received_s[b]``; a receiver's pairs are in the order it applies them. Table 1,
    with `edcbba.core.consensus.tie_updates` if ``break_ties``, the timestamps, and the
    releases, bit for bit the numpy path's. ``hashes``: (the team's current row hashes,
    each pair's sender row hash), as `apply_round` takes them: a message equal to its
    receiver's unchanged view only merges timestamps (on equal views the table, and the
    tie-break, change nothing).

    Returns:
        Per agent: do its winning bids or winners differ from before? And per pair: did
        the table update or reset an entry of its receiver (`apply_arrived`'s causes)?
    """
    if hashes is None:
        digests = np.zeros((len(team.agents), 2), dtype=np.uint64)
        sender_hash = np.ones((receivers.shape[0], 2), dtype=np.uint64)  # never equal
    else:
        digests, sender_hash = hashes
    return _apply_pairs(team, receivers, senders, rows, received_s, digests, sender_hash,
                        arrays, break_ties)  # fmt: skip


def _apply_pairs(team, receivers, senders, rows, received_s, digests, sender_hash, arrays,
                 break_ties):  # fmt: skip
    """`_round_kernel` on the team, its bundles and paths as arrays, over the cores."""
    agents = team.agents
    n_agents = len(agents)
    width = max(1, max(len(state.bundle) for state in agents), max(len(s.path) for s in agents))
    bundle = np.zeros((n_agents, width), dtype=np.int64)
    path = np.zeros((n_agents, width), dtype=np.int64)
    bundle_len = np.zeros(n_agents, dtype=np.int64)
    path_len = np.zeros(n_agents, dtype=np.int64)
    for n, state in enumerate(agents):
        bundle_len[n] = len(state.bundle)
        bundle[n, : bundle_len[n]] = state.bundle
        path_len[n] = len(state.path)
        path[n, : path_len[n]] = state.path
    bids_k, winners_k, stamps_k = arrays
    n_tasks = team.winning_bids.shape[1]

    def run(pairs):
        """The kernel on these pairs (all of the pairs of their receivers)."""
        r = receivers if pairs is None else receivers[pairs]
        # Room for the rows the table reads of every receiver (at most one per receiver).
        room = int(np.count_nonzero(np.bincount(r, minlength=n_agents)))
        before_bids = np.empty((room, n_tasks), dtype=team.winning_bids.dtype)
        before_winners = np.empty((room, n_tasks), dtype=team.winners.dtype)
        s, w, t, h = (a if pairs is None else a[pairs]
                      for a in (senders, rows, received_s, sender_hash))  # fmt: skip
        return _round_kernel(
            team.winning_bids, team.winners, team.timestamps, r, s, w, t, digests, h,
            bids_k, winners_k, stamps_k, bundle, bundle_len, path, path_len, _TABLE,
            NO_WINNER, SENDER, RECEIVER, NOBODY, OTHER, UPDATE, RESET, before_bids,
            before_winners, BLOCK_SENDERS, break_ties,
        )  # fmt: skip

    count = threads.threads_for(receivers.size * n_tasks)
    if count == 1:
        released, moved, touched = run(None)
    else:
        parts = _receiver_parts(receivers, n_agents, count)
        results = threads.map_parts(run, parts, count)
        released = np.logical_or.reduce([part[0] for part in results])
        moved = np.logical_or.reduce([part[1] for part in results])
        touched = np.zeros(receivers.shape[0], dtype=bool)
        for pairs, part in zip(parts, results, strict=True):
            touched[pairs] = part[2]
    for n in np.flatnonzero(released).tolist():
        agents[n].bundle[:] = bundle[n, : bundle_len[n]].tolist()
        agents[n].path[:] = path[n, : path_len[n]].tolist()
    return moved, touched


def _receiver_parts(receivers: np.ndarray, n_agents: int, parts: int) -> list[np.ndarray]:
    """The pairs split by receiver into ``parts`` ranges of about as many pairs each.

    Each part lists its pairs in their order, so a receiver's pairs keep theirs.
    """
    load = np.cumsum(np.bincount(receivers, minlength=n_agents))
    cuts = np.searchsorted(load, load[-1] * np.arange(1, parts) / parts, side="right")
    part_of = np.searchsorted(cuts, receivers, side="right")
    return [np.flatnonzero(part_of == n) for n in range(parts)]
