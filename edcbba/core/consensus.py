"""Consensus: merge one received message into an agent's view (Table 1 of Choi, Brunet & How 2009).

Receiver i, sender k, task j; m and n are other agents. Per task, the receiver either
leaves its entry, updates it to the sender's (y_kj, z_kj), or resets it (no bid, no
winner). The table is evaluated for all tasks at once with boolean masks.

Equal bids go to the lower agent index. Timestamps are updated *after* the table:
updating them first would make every ``s_km > s_im`` test false.
"""

from __future__ import annotations

import numpy as np

from edcbba.core.bundle import release_outbid
from edcbba.core.state import NO_WINNER, AgentState

#: Action codes returned by :func:`decide`, one per task.
LEAVE: int = 0
UPDATE: int = 1
RESET: int = 2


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
    """The receiver's action on every task, by the CBBA decision table.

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
    i, k = receiver, sender
    zk, zi = winners_k, winners_i
    zk_k, zk_i, zk_none = zk == k, zk == i, zk == NO_WINNER
    zk_m = ~(zk_k | zk_i | zk_none)
    zi_i, zi_k, zi_none = zi == i, zi == k, zi == NO_WINNER
    zi_m = ~(zi_i | zi_k | zi_none)

    # s_k[z] > s_i[z] for the agent named by the sender (m = z_kj) and by the receiver
    # (m or n = z_ij); meaningless (and masked out below) where that name is "none".
    zk_idx = np.where(zk_none, 0, zk)
    zi_idx = np.where(zi_none, 0, zi)
    newer_zk = stamps_k[zk_idx] > stamps_i[zk_idx]
    older_zk = stamps_i[zk_idx] > stamps_k[zk_idx]
    newer_zi = stamps_k[zi_idx] > stamps_i[zi_idx]
    # Equal bids go to the lower agent index.
    outbid = (bids_k > bids_i) | ((bids_k == bids_i) & (zk < zi))

    update = (
        (zk_k & zi_i & outbid)
        | (zk_k & zi_k)
        | (zk_k & zi_m & (newer_zi | outbid))
        | (zk_k & zi_none)
        | (zk_m & zi_i & newer_zk & outbid)
        | (zk_m & zi_k & newer_zk)
        | (zk_m & zi_m & (zk == zi) & newer_zk)
        | (zk_m & zi_m & (zk != zi) & newer_zk & (newer_zi | outbid))
        | (zk_m & zi_none & newer_zk)
        | (zk_none & zi_k)
        | (zk_none & zi_m & newer_zi)
    )
    reset = (
        (zk_i & zi_k)
        | (zk_i & zi_m & newer_zi)
        | (zk_m & zi_k & ~newer_zk)
        | (zk_m & zi_m & (zk != zi) & ~(newer_zk & (newer_zi | outbid)) & newer_zi & older_zk)
    )
    actions = np.zeros(zk.shape[0], dtype=np.int8)
    actions[update] = UPDATE
    actions[reset & ~update] = RESET
    return actions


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


def _merge_timestamps(state: AgentState, sender: int, stamps_k: np.ndarray, received_s: float) -> None:
    """s_ik = time of reception; s_in = max(s_in, s_kn) for every other n."""
    own = state.timestamps[state.index]
    np.maximum(state.timestamps, stamps_k, out=state.timestamps)
    state.timestamps[state.index] = own
    state.timestamps[sender] = received_s
