"""Consensus: merge one received message into an agent's view (Table 1 of Choi, Brunet & How 2009).

Receiver i, sender k, task j; m and n are other agents. Per task, the receiver either
leaves its entry, updates it to the sender's (y_kj, z_kj), or resets it (no bid, no
winner). Equal bids go to the lower agent index. Timestamps are updated *after* the
table: updating them first would make every ``s_km > s_im`` test false.

The table is written once, row by row, in :func:`table_action`. Every case of a task
comes down to who the two winners are (sender, receiver, none or another agent, and
whether two "other" agents are the same one) and four yes/no comparisons; the table is
compiled into a lookup array over those, so deciding all tasks of a message (or of
many messages) is a few numpy operations and one lookup.
"""

from __future__ import annotations

import itertools

import numpy as np

from edcbba.core.bundle import release_outbid
from edcbba.core.state import NO_WINNER, AgentState

#: Action codes returned by :func:`decide`, one per task.
LEAVE: int = 0
UPDATE: int = 1
RESET: int = 2

#: Who a winner entry names, from the receiver's point of view.
SENDER, RECEIVER, NOBODY, OTHER = 0, 1, 2, 3


def table_action(
    z_kj: int,
    z_ij: int,
    same_other: bool,
    newer_zk: bool,
    newer_zi: bool,
    outbid: bool,
    older_zk: bool,
) -> int:
    """One cell of Table 1 of Choi, Brunet & How (2009).

    Args:
        z_kj: whom the sender names as winner: SENDER, RECEIVER, NOBODY or OTHER (m).
        z_ij: whom the receiver names: SENDER, RECEIVER, NOBODY or OTHER (m or n).
        same_other: both name the same other agent (row m/m rather than m/n).
        newer_zk: s_km > s_im for m = z_kj.
        newer_zi: s_km > s_im (or s_kn > s_in) for the agent z_ij names.
        outbid: y_kj > y_ij, equal bids going to the lower agent index.
        older_zk: s_im > s_km for m = z_kj.
    """
    if z_kj == SENDER:
        if z_ij == RECEIVER:
            return UPDATE if outbid else LEAVE
        if z_ij == SENDER:
            return UPDATE
        if z_ij == OTHER:
            return UPDATE if newer_zi or outbid else LEAVE
        return UPDATE  # z_ij none
    if z_kj == RECEIVER:
        if z_ij == RECEIVER:
            return LEAVE
        if z_ij == SENDER:
            return RESET
        if z_ij == OTHER:
            return RESET if newer_zi else LEAVE
        return LEAVE  # z_ij none
    if z_kj == OTHER:
        if z_ij == RECEIVER:
            return UPDATE if newer_zk and outbid else LEAVE
        if z_ij == SENDER:
            return UPDATE if newer_zk else RESET
        if z_ij == OTHER and same_other:  # m, m
            return UPDATE if newer_zk else LEAVE
        if z_ij == OTHER:  # m, n
            if newer_zk and newer_zi:
                return UPDATE
            if newer_zk and outbid:
                return UPDATE
            if newer_zi and older_zk:
                return RESET
            return LEAVE
        return UPDATE if newer_zk else LEAVE  # z_ij none
    # z_kj none
    if z_ij == RECEIVER:
        return LEAVE
    if z_ij == SENDER:
        return UPDATE
    if z_ij == OTHER:
        return UPDATE if newer_zi else LEAVE
    return LEAVE  # none, none


def _compile_table() -> np.ndarray:
    table = np.zeros((4, 4, 2, 2, 2, 2, 2), dtype=np.int8)
    for index in itertools.product(range(4), range(4), *([(0, 1)] * 5)):
        zk, zi, *flags = index
        table[index] = table_action(zk, zi, *(bool(f) for f in flags))
    return table.reshape(-1)


_TABLE = _compile_table()


def _classify(winners: np.ndarray, receiver, sender) -> np.ndarray:
    cls = np.full(winners.shape, OTHER, dtype=np.intp)
    cls[winners == NO_WINNER] = NOBODY
    cls[winners == receiver] = RECEIVER
    cls[winners == sender] = SENDER
    return cls


def decide_elements(
    receiver,
    sender,
    bids_i: np.ndarray,
    winners_i: np.ndarray,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    sk_at_zk: np.ndarray,
    si_at_zk: np.ndarray,
    sk_at_zi: np.ndarray,
    si_at_zi: np.ndarray,
    break_ties: bool = False,
) -> np.ndarray:
    """The table on arrays of (receiver, sender, task) cases, timestamps already looked up.

    ``sk_at_zk`` is s_k[z_kj], ``si_at_zi`` is s_i[z_ij] and so on (any value where the
    entry names nobody: it is not used there). ``receiver`` and ``sender`` broadcast.
    ``break_ties`` applies :func:`tie_updates` on top of the table.
    """
    zk_cls = _classify(winners_k, receiver, sender)
    zi_cls = _classify(winners_i, receiver, sender)
    # Equal bids go to the lower agent index.
    outbid = (bids_k > bids_i) | ((bids_k == bids_i) & (winners_k < winners_i))
    index = zk_cls * 4 + zi_cls
    index = index * 2 + (winners_k == winners_i)
    index = index * 2 + (sk_at_zk > si_at_zk)
    index = index * 2 + (sk_at_zi > si_at_zi)
    index = index * 2 + outbid
    index = index * 2 + (si_at_zk > sk_at_zk)
    actions = _TABLE[index]
    if break_ties:
        ties = tie_updates(
            zk_cls, zi_cls, winners_k, winners_i, sk_at_zk, si_at_zk, sk_at_zi, si_at_zi
        )
        actions = np.where(ties, np.int8(UPDATE), actions)
    return actions


def tie_updates(
    zk_cls: np.ndarray,
    zi_cls: np.ndarray,
    winners_k: np.ndarray,
    winners_i: np.ndarray,
    sk_at_zk: np.ndarray,
    si_at_zk: np.ndarray,
    sk_at_zi: np.ndarray,
    si_at_zi: np.ndarray,
) -> np.ndarray:
    """Where equal timestamps leave two views deadlocked, the two rows that may update.

    Table 1 compares timestamps strictly. When the agents whose information is at issue
    have stopped broadcasting (event-driven protocols do), copies of one stamp spread by
    the max-merge and stop moving, so two neighbours can hold different entries with
    equal stamps: each leaves its own and neither ever changes. Two rows can then take
    the sender's entry without ever making the pair swap (the reverse message would need
    the opposite strict inequality):

    - (k, m): the sender claims the task itself, the receiver names m; update if
      s_km >= s_im (Table 1: s_km > s_im, or outbid). The sender bid knowing of m at
      least as recently as the receiver.
    - (m, n): update if s_km >= s_im and s_kn >= s_in, one of them strictly (Table 1:
      both strictly, or s_km > s_im and outbid).

    Rows naming the receiver, nobody, or the same agent on both sides are left to the
    table: there equal stamps are genuinely ambiguous, and relaxing them would let two
    neighbours swap entries back and forth.
    """
    k_m = (zk_cls == SENDER) & (zi_cls == OTHER) & (sk_at_zi == si_at_zi)
    m_n = (
        (zk_cls == OTHER)
        & (zi_cls == OTHER)
        & (winners_k != winners_i)
        & (sk_at_zk >= si_at_zk)
        & (sk_at_zi >= si_at_zi)
        & ((sk_at_zk > si_at_zk) | (sk_at_zi > si_at_zi))
    )
    return k_m | m_n


def decide(
    receiver: int,
    sender: int,
    bids_i: np.ndarray,
    winners_i: np.ndarray,
    stamps_i: np.ndarray,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    stamps_k: np.ndarray,
) -> np.ndarray:
    """The receiver's action on every task of one message, by the CBBA decision table.

    Args:
        receiver: i.
        sender: k.
        bids_i: y_i, the receiver's winning bids (N_t).
        winners_i: z_i, the receiver's winners (N_t), ``NO_WINNER`` where none.
        stamps_i: s_i, the receiver's timestamps (N_a).
        bids_k: y_k, as received.
        winners_k: z_k, as received.
        stamps_k: s_k, as received.

    Returns:
        int8 array of ``LEAVE``, ``UPDATE`` or ``RESET``, one per task.
    """
    zk_idx = np.where(winners_k == NO_WINNER, 0, winners_k)
    zi_idx = np.where(winners_i == NO_WINNER, 0, winners_i)
    return decide_elements(
        receiver,
        sender,
        bids_i,
        winners_i,
        bids_k,
        winners_k,
        stamps_k[zk_idx],
        stamps_i[zk_idx],
        stamps_k[zi_idx],
        stamps_i[zi_idx],
    )


def apply_message(
    state: AgentState,
    sender: int,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    stamps_k: np.ndarray,
    received_s: float,
) -> bool:
    """Merge a message from ``sender`` into ``state``, then release outbid tasks.

    Args:
        state: the receiver's view, changed in place.
        sender: k.
        bids_k: y_k as received.
        winners_k: z_k as received.
        stamps_k: s_k as received.
        received_s: time of reception; becomes s_ik.

    Returns:
        True if any winning bid or winner changed (by the table or by the release).
    """
    i, k = state.index, sender
    if np.array_equal(winners_k, state.winners) and np.array_equal(bids_k, state.winning_bids):
        # Every row the table reaches with equal (y, z) leaves or updates to the same
        # values, so only the timestamps move: the common case once agents agree.
        _merge_timestamps(state, k, stamps_k, received_s)
        # Release still runs, as after any message; it finds nothing in a consistent state.
        return release_outbid(state)
    actions = decide(
        i, k, state.winning_bids, state.winners, state.timestamps, bids_k, winners_k, stamps_k
    )
    bids_before, winners_before = state.winning_bids.copy(), state.winners.copy()
    update = actions == UPDATE
    state.winning_bids[update] = bids_k[update]
    state.winners[update] = winners_k[update]
    reset = actions == RESET
    state.winning_bids[reset] = 0.0
    state.winners[reset] = NO_WINNER
    # After the table, never before it.
    _merge_timestamps(state, k, stamps_k, received_s)
    release_outbid(state)
    return not (
        np.array_equal(state.winning_bids, bids_before)
        and np.array_equal(state.winners, winners_before)
    )


def _merge_timestamps(
    state: AgentState, sender: int, stamps_k: np.ndarray, received_s: float
) -> None:
    """s_ik = time of reception; s_in = max(s_in, s_kn) for every other n."""
    own = state.timestamps[state.index]
    np.maximum(state.timestamps, stamps_k, out=state.timestamps)
    state.timestamps[state.index] = own
    state.timestamps[sender] = received_s


def decide_batch(
    receivers: np.ndarray,
    senders: np.ndarray,
    bids_i: np.ndarray,
    winners_i: np.ndarray,
    stamps_i: np.ndarray,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    stamps_k: np.ndarray,
    break_ties: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table for B messages at once, on the entries where the two views differ.

    Row b: ``receivers[b]`` holding (``bids_i[b]``, ``winners_i[b]``, ``stamps_i[b]``)
    receives the message of ``senders[b]``. Entries on which the two views agree leave
    or update to the same values, so they are skipped. ``break_ties``: see
    :func:`tie_updates`.

    Returns:
        ``(rows, tasks, actions)``: the differing entries and the action on each.
    """
    n_agents = stamps_i.shape[1]
    rows, tasks = np.nonzero((winners_k != winners_i) | (bids_k != bids_i))
    if rows.size == 0:
        return rows, tasks, np.zeros(0, dtype=np.int8)
    zk, zi = winners_k[rows, tasks], winners_i[rows, tasks]
    base = rows * n_agents
    zk_flat = base + np.where(zk == NO_WINNER, 0, zk)
    zi_flat = base + np.where(zi == NO_WINNER, 0, zi)
    sk, si = stamps_k.reshape(-1), stamps_i.reshape(-1)
    actions = decide_elements(
        receivers[rows], senders[rows], bids_i[rows, tasks], zi, bids_k[rows, tasks], zk,
        sk[zk_flat], si[zk_flat], sk[zi_flat], si[zi_flat], break_ties,
    )  # fmt: skip
    return rows, tasks, actions


def would_change(
    receivers: np.ndarray,
    senders: np.ndarray,
    bids_i: np.ndarray,
    winners_i: np.ndarray,
    stamps_i: np.ndarray,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    stamps_k: np.ndarray,
    break_ties: bool = False,
) -> np.ndarray:
    """Per row: would the receiver's winners or bids change on this message? (B,) bool."""
    rows, tasks, actions = decide_batch(
        receivers, senders, bids_i, winners_i, stamps_i, bids_k, winners_k, stamps_k, break_ties
    )
    out = np.zeros(receivers.shape[0], dtype=bool)
    update = actions == UPDATE
    reset = actions == RESET
    # An update to equal values cannot happen here (only differing entries are decided);
    # a reset of an entry that is already empty changes nothing.
    moved = update | (reset & ((winners_i[rows, tasks] != NO_WINNER) | (bids_i[rows, tasks] != 0)))
    out[rows[moved]] = True
    return out


def apply_messages_batch(
    bids: np.ndarray,
    winners: np.ndarray,
    stamps: np.ndarray,
    receivers: np.ndarray,
    senders: np.ndarray,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    stamps_k: np.ndarray,
    received_s: np.ndarray,
    break_ties: bool = False,
) -> np.ndarray:
    """Apply one message to each of several distinct receivers at once (table and timestamps).

    The team's arrays hold one row per agent. Row ``receivers[b]`` receives the message of
    ``senders[b]`` whose content is row b of ``bids_k``, ``winners_k`` and ``stamps_k``.
    Identical, per receiver, to :func:`apply_message` without the release step, which
    the caller runs on each receiver afterwards.

    Args:
        bids: y of the whole team, (N_a, N_t), changed in place.
        winners: z of the whole team, (N_a, N_t), changed in place.
        stamps: s of the whole team, (N_a, N_a), changed in place.
        receivers: (B,) distinct agent ids.
        senders: (B,) agent ids.
        bids_k: (B, N_t) the messages' y.
        winners_k: (B, N_t) the messages' z.
        stamps_k: (B, N_a) the messages' s.
        received_s: (B,) reception times.
        break_ties: also take the sender's entry where equal timestamps would leave
            the two views deadlocked (:func:`tie_updates`).

    Returns:
        The receivers whose winning bids or winners changed: only they can have a task
        to release (every other view is as consistent as before the message).
    """
    bids_i = bids[receivers]
    winners_i = winners[receivers]
    stamps_i = stamps[receivers]
    touched = np.zeros(0, dtype=receivers.dtype)
    rows, tasks, actions = decide_batch(
        receivers, senders, bids_i, winners_i, stamps_i, bids_k, winners_k, stamps_k, break_ties
    )
    if rows.size:
        update, reset = actions == UPDATE, actions == RESET
        bids_i[rows[update], tasks[update]] = bids_k[rows[update], tasks[update]]
        winners_i[rows[update], tasks[update]] = winners_k[rows[update], tasks[update]]
        bids_i[rows[reset], tasks[reset]] = 0.0
        winners_i[rows[reset], tasks[reset]] = NO_WINNER
        bids[receivers] = bids_i
        winners[receivers] = winners_i
        touched = receivers[np.unique(rows[update | reset])]
    batch = np.arange(receivers.shape[0])
    merged = np.maximum(stamps_i, stamps_k)
    merged[batch, receivers] = stamps_i[batch, receivers]
    merged[batch, senders] = received_s
    stamps[receivers] = merged
    return touched
