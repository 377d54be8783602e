"""The protocols' extra tests of a round's rows, as compiled loops (`edcbba.protocols.features`).

Stale evidence (`would_change_rows`: would a receiver's last broadcast still change a
sender's view?), overhearing (`equal_rows`: does a message carry its receiver's row?)
and relay pruning (`relayed_only`: did an agent move only to entries its messages
carried?). Table 1 is `edcbba.core.consensus_kernel`'s, cell for cell. Compiled by numba
on first use, cached next to this file.
"""

from __future__ import annotations

import numba
import numpy as np

from edcbba.core import threads
from edcbba.core.consensus import _TABLE, NOBODY, OTHER, RECEIVER, RESET, SENDER, UPDATE
from edcbba.core.consensus_kernel import _action
from edcbba.core.row_lists import lists_of, reference
from edcbba.core.state import NO_WINNER

__all__ = ["equal_rows", "relayed_only", "senders_that_would_change", "would_change_rows"]


@numba.njit(cache=True, nogil=True)
def _no_newer(stamps_k, row_k, stamps_i, row_i, i, k, n_agents):
    """Is no stamp of the message (``row_k``) later than the view's (``row_i``)?

    The columns of the receiver ``i`` and the sender ``k`` are not compared: Table 1
    reads a stamp only for a winner that is neither.
    """
    later = 0
    for m in range(n_agents):  # no branch: the compiler vectorises it
        later += stamps_k[row_k, m] > stamps_i[row_i, m]
    later -= stamps_k[row_k, i] > stamps_i[row_i, i]
    if k != i:
        later -= stamps_k[row_k, k] > stamps_i[row_i, k]
    return later == 0


@numba.njit(cache=True, nogil=True)
def _changes(i, k, a, b, j, bids_a, winners_a, stamps_a, bids_b, winners_b, stamps_b,
             break_ties, table, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls,
             update, reset):  # fmt: skip
    """Would task j of view row ``a`` change on message row ``b`` (Table 1, as the rows)?"""
    zi, yi, zk, yk = winners_a[a, j], bids_a[a, j], winners_b[b, j], bids_b[b, j]
    if zk == zi and yk == yi:
        return False
    action = _action(i, k, zk, zi, yk, yi, stamps_b, b, stamps_a, a, break_ties, table,
                     no_winner, sender_cls, receiver_cls, nobody_cls, other_cls,
                     update)  # fmt: skip
    # A reset of an entry that is already empty changes nothing.
    return action == update or (action == reset and (zi != no_winner or yi != 0.0))


@numba.njit(cache=True, nogil=True)
def _naming_changes(tasks, z, first, end, i, k, a, b, bids_a, winners_a, stamps_a, bids_b,
                    winners_b, stamps_b, break_ties, table, no_winner, sender_cls, receiver_cls,
                    nobody_cls, other_cls, update, reset):  # fmt: skip
    """Would an entry naming the sender ``k`` change (`_changes`)?

    Entries ``first`` to ``end`` of a list (``tasks``, their winners ``z``).
    """
    for n in range(first, end):
        if z[n] == k and _changes(i, k, a, b, tasks[n], bids_a, winners_a, stamps_a, bids_b,
                                  winners_b, stamps_b, break_ties, table, no_winner, sender_cls,
                                  receiver_cls, nobody_cls, other_cls, update, reset):  # fmt: skip
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _would_change(first, end, receivers, senders, bids_a, winners_a, stamps_a, rows_a, bids_b,
                  winners_b, stamps_b, rows_b, start_a, tasks_a, z_a, y_a, start_b, tasks_b,
                  z_b, y_b, ref_z, ref_y, ref_start, ref_tasks, ref_named, n_tasks, break_ties,
                  table, no_winner, sender_cls, receiver_cls, nobody_cls, other_cls, update,
                  reset, out, found, skip):  # fmt: skip
    """Pairs ``first`` to ``end``: each pair's two lists, walked together by task.

    A task in neither list holds the reference in both rows: the rows agree there, as
    the whole rows' loop would skip it. A task in one list holds the reference in the
    other row. The entries that differ are decided in task order, as in the rows. A
    pair that would change marks ``out`` and its sender in ``found``; with ``skip``, a
    pair whose sender is found already is not looked at.

    Where the message's timestamps are nowhere later than the view's (`_no_newer`),
    Table 1 can change only an entry that names the sender, in the message or in the
    view (`edcbba.core.consensus.table_action`: every other update or reset, and the
    tie-break, needs a newer stamp). Only those tasks are decided: the reference's of
    the sender (``ref_tasks[ref_start[k]:ref_start[k + 1]]``, their winners
    ``ref_named``) and the listed entries that name it, each read from the rows.
    """
    n_agents = stamps_a.shape[1]
    for p in range(first, end):
        i, k, a, b = receivers[p], senders[p], rows_a[p], rows_b[p]
        if skip and found[k]:
            continue
        if _no_newer(stamps_b, b, stamps_a, a, i, k, n_agents):
            args = (i, k, a, b, bids_a, winners_a, stamps_a, bids_b, winners_b, stamps_b,
                    break_ties, table, no_winner, sender_cls, receiver_cls, nobody_cls,
                    other_cls, update, reset)  # fmt: skip
            if (_naming_changes(ref_tasks, ref_named, ref_start[k], ref_start[k + 1], *args)
                    or _naming_changes(tasks_a, z_a, start_a[a], start_a[a + 1], *args)
                    or _naming_changes(tasks_b, z_b, start_b[b], start_b[b + 1],
                                       *args)):  # fmt: skip
                out[p] = True
                found[k] = True
            continue
        na, end_a, nb, end_b = start_a[a], start_a[a + 1], start_b[b], start_b[b + 1]
        while na < end_a or nb < end_b:
            ja = tasks_a[na] if na < end_a else n_tasks
            jb = tasks_b[nb] if nb < end_b else n_tasks
            if ja <= jb:
                zi, yi = z_a[na], y_a[na]
                na += 1
            else:
                zi, yi = ref_z[jb], ref_y[jb]
            if jb <= ja:
                zk, yk = z_b[nb], y_b[nb]
                nb += 1
            else:
                zk, yk = ref_z[ja], ref_y[ja]
            if zk == zi and yk == yi:
                continue
            action = _action(i, k, zk, zi, yk, yi, stamps_b, b, stamps_a, a, break_ties, table,
                             no_winner, sender_cls, receiver_cls, nobody_cls, other_cls,
                             update)  # fmt: skip
            # A reset of an entry that is already empty changes nothing.
            if action == update or (action == reset and (zi != no_winner or yi != 0.0)):
                out[p] = True
                found[k] = True
                break


def would_change_rows(receivers, senders, view, view_rows, message, message_rows, break_ties):
    """`edcbba.core.consensus.would_change` on stacked rows, one compiled loop.

    Pair b: would ``receivers[b]``, holding row ``view_rows[b]`` of ``view`` (y, z, s),
    change its winners or bids on the message of ``senders[b]``, row
    ``message_rows[b]`` of ``message``? It stops at the first entry that would.

    Every row used is written as its entries that differ from one reference row
    (`edcbba.core.row_lists`), and a pair walks its two lists: at N_a = 1000 about 20
    times fewer entries than the rows, read in order. A pair whose message has no stamp
    later than the view's (where the message reached the view: its stamps were merged
    in) decides only the few entries naming the sender. The pairs are independent: at least
    `edcbba.core.threads.THREADED_CELLS` pair-task cells are split into ranges over the
    cores.
    """
    return _would_change_pairs(receivers, senders, view, view_rows, message, message_rows,
                               break_ties, skip=False)[0]  # fmt: skip


def senders_that_would_change(receivers, senders, view, view_rows, message, message_rows,
                              break_ties, n_agents):  # fmt: skip
    """Per agent: would some pair of its messages change its receiver (`would_change_rows`)?

    Once a sender is found, its other pairs are not looked at. (N_a,) bool.
    """
    return _would_change_pairs(receivers, senders, view, view_rows, message, message_rows,
                               break_ties, skip=True, n_agents=n_agents)[1]  # fmt: skip


def _would_change_pairs(receivers, senders, view, view_rows, message, message_rows, break_ties,
                        skip, n_agents=None):  # fmt: skip
    """Per pair and per sender, would the receiver change: `_would_change` over the cores.

    With ``skip``, a sender's pairs after one that would are not looked at (False).
    """
    bids_a, winners_a, stamps_a = view
    bids_b, winners_b, stamps_b = message
    used_a = np.flatnonzero(np.bincount(view_rows, minlength=bids_a.shape[0]))
    used_b = np.flatnonzero(np.bincount(message_rows, minlength=bids_b.shape[0]))
    ref_z, ref_y = reference((bids_a, winners_a, used_a), (bids_b, winners_b, used_b))
    lists_a, lists_b = threads.map_parts(
        lambda rows: lists_of(*rows, ref_z, ref_y),
        [(bids_a, winners_a, used_a), (bids_b, winners_b, used_b)],
        threads.threads_for(receivers.size * bids_a.shape[1]),
    )
    out = np.zeros(receivers.shape[0], dtype=np.bool_)
    if n_agents is None:
        n_agents = int(senders.max(initial=-1)) + 1
    found = np.zeros(n_agents, dtype=np.bool_)

    # The reference's tasks of each agent, by agent.
    named = np.flatnonzero(ref_z >= 0)
    ref_tasks = named[np.argsort(ref_z[named], kind="stable")]
    ref_start = np.zeros(stamps_a.shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(ref_z[named], minlength=stamps_a.shape[1]), out=ref_start[1:])

    def run(part):
        """The loop on pairs ``part`` (first, end)."""
        _would_change(*part, receivers, senders, bids_a, winners_a, stamps_a, view_rows, bids_b,
                      winners_b, stamps_b, message_rows, *lists_a, *lists_b, ref_z, ref_y,
                      ref_start, ref_tasks, ref_z[ref_tasks], bids_a.shape[1], break_ties,
                      _TABLE, NO_WINNER, SENDER, RECEIVER, NOBODY, OTHER, UPDATE, RESET, out,
                      found, skip)  # fmt: skip

    count = threads.threads_for(receivers.size * bids_a.shape[1])
    cuts = np.linspace(0, receivers.size, count + 1).astype(np.int64).tolist()
    threads.map_parts(run, list(zip(cuts[:-1], cuts[1:], strict=True)), count)
    return out, found


@numba.njit(cache=True, nogil=True)
def equal_rows(bids_a, winners_a, rows_a, bids_b, winners_b, rows_b):
    """Per pair b: is row ``rows_a[b]`` of (y, z) ``a`` equal to row ``rows_b[b]`` of ``b``?"""
    out = np.ones(rows_a.shape[0], dtype=np.bool_)
    for p in range(rows_a.shape[0]):
        a, b = rows_a[p], rows_b[p]
        for j in range(bids_a.shape[1]):
            if winners_a[a, j] != winners_b[b, j] or bids_a[a, j] != bids_b[b, j]:
                out[p] = False
                break
    return out


def relayed_only(agents, bids, winners, last_bids, last_winners, causes):
    """Per agent, did its (y, z) move only to entries its causing messages carried?

    Agent ``agents[a]``'s row against its ``last`` row: each entry that moved must not
    name the agent before or after (its own bids are news) and must equal that entry
    of one of its messages; ``causes[a]``: the messages, each (y, z, s) snapshot and
    sender. One compiled loop, each moved entry's messages looked at until one carries
    it (`edcbba.protocols.features.covered_relays`' first two tests).
    """
    start = np.zeros(len(agents) + 1, dtype=np.int64)
    np.cumsum([len(messages) for messages in causes], out=start[1:])
    payloads = [message.payload for messages in causes for message in messages]
    # The distinct snapshots (a round's messages share one or two), numbered in order.
    snapshots = {id(p.snapshot[0]): p.snapshot for p in payloads}
    number = {key: n for n, key in enumerate(snapshots)}
    which = np.fromiter((number[id(p.snapshot[0])] for p in payloads), np.int64, len(payloads))
    rows = np.fromiter((p.sender for p in payloads), np.int64, len(payloads))
    # One array type for the tuples the loop indexes.
    arrays = [tuple(np.ascontiguousarray(x) for x in s[:2]) for s in snapshots.values()]
    return _relayed_only(np.asarray(agents, dtype=np.int64), bids, winners, last_bids,
                         last_winners, start, which, rows, tuple(a[0] for a in arrays),
                         tuple(a[1] for a in arrays))  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _relayed_only(agents, bids, winners, last_bids, last_winners, start, which, rows,
                  snapshot_bids, snapshot_winners):  # fmt: skip
    out = np.zeros(agents.shape[0], dtype=np.bool_)
    for a in range(agents.shape[0]):
        i = agents[a]
        carried = True
        for j in range(bids.shape[1]):
            z, y = winners[i, j], bids[i, j]
            if z == last_winners[i, j] and y == last_bids[i, j]:
                continue
            if z == i or last_winners[i, j] == i:
                carried = False
                break
            found = False
            for c in range(start[a], start[a + 1]):
                k, r = which[c], rows[c]
                if snapshot_winners[k][r, j] == z and snapshot_bids[k][r, j] == y:
                    found = True
                    break
            if not found:
                carried = False
                break
        out[a] = carried
    return out
