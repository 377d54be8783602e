"""The asynchronous (ACBBA) decision rules: one case per row and branch, outcome inline."""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.core.acbba import (
    CONFIRM,
    LEAVE,
    RESET,
    RESTAMP,
    UPDATE,
    acbba_action,
    acbba_apply,
    acbba_decide,
)
from edcbba.core.consensus import NOBODY, OTHER, RECEIVER, SENDER
from edcbba.core.state import NO_WINNER

I, K, M, N = 0, 1, 2, 3
NONE = NO_WINNER

# (z_kj, z_ij, y_kj, y_ij, t_kj, t_ij, expected action, expected rebroadcast)
CASES = {
    "k,i: sender outbids -> confirm & R": (K, I, 9, 5, 1, 1, CONFIRM, True),
    "k,i: equal bids, k > i loses -> restamp own & R": (K, I, 5, 5, 1, 1, RESTAMP, True),
    "k,i: sender lower -> restamp own & R": (K, I, 3, 5, 2, 1, RESTAMP, True),
    "k,k: newer -> U&R": (K, K, 3, 5, 2, 1, UPDATE, True),
    "k,k: same time -> L&NR": (K, K, 3, 3, 1, 1, LEAVE, False),
    "k,k: older -> L&NR": (K, K, 9, 3, 1, 2, LEAVE, False),
    "k,m: outbids (older) -> confirm & R": (K, M, 9, 5, 1, 2, CONFIRM, True),
    "k,m: outbids, newer -> confirm & R": (K, M, 9, 5, 2, 1, CONFIRM, True),
    "k,m: lower but newer -> confirm & R": (K, M, 3, 5, 2, 1, CONFIRM, True),
    "k,m: lower and not newer -> L&R": (K, M, 3, 5, 1, 1, LEAVE, True),
    "k,none -> confirm & R": (K, NONE, 3, 0, 1, 1, CONFIRM, True),
    "k,none: older -> confirm & R": (K, NONE, 3, 0, 1, 2, CONFIRM, True),
    "i,i -> L&NR": (I, I, 5, 5, 1, 1, LEAVE, False),
    "i,k -> reset & R": (I, K, 5, 5, 1, 1, RESET, True),
    "i,m: a copy of our claim newer than our entry -> reset & R": (I, M, 5, 6, 2, 1, RESET, True),
    "i,m: same time -> L&R": (I, M, 5, 6, 1, 1, LEAVE, True),
    "i,m: older -> L&R": (I, M, 5, 6, 1, 2, LEAVE, True),
    "i,none -> restamp empty & R": (I, NONE, 5, 0, 1, 1, RESTAMP, True),
    "m,i: outbids, same time -> U&R": (M, I, 9, 5, 1, 1, UPDATE, True),
    "m,i: outbids, newer -> U&R": (M, I, 9, 5, 2, 1, UPDATE, True),
    "m,i: outbids but older (released?) -> L&R": (M, I, 9, 5, 1, 2, LEAVE, True),
    "m,i: lower -> restamp own & R": (M, I, 3, 5, 2, 1, RESTAMP, True),
    "m,k -> U&R": (M, K, 3, 5, 1, 2, UPDATE, True),
    "m,m: newer -> U&R": (M, M, 3, 5, 2, 1, UPDATE, True),
    "m,m: same time -> L&NR": (M, M, 5, 5, 1, 1, LEAVE, False),
    "m,m: older -> L&R": (M, M, 9, 5, 1, 2, LEAVE, True),
    "m,n: outbids, newer -> U&R": (M, N, 9, 5, 2, 1, UPDATE, True),
    "m,n: outbids, same time -> U&R": (M, N, 9, 5, 1, 1, UPDATE, True),
    "m,n: lower, newer -> U&R": (M, N, 3, 5, 2, 1, UPDATE, True),
    "m,n: lower, not newer -> L&R": (M, N, 3, 5, 1, 1, LEAVE, True),
    "m,n: outbids but older -> L&R": (M, N, 9, 5, 1, 2, LEAVE, True),
    "m,none: newer -> U&R": (M, NONE, 3, 0, 2, 1, UPDATE, True),
    "m,none: same time -> U&R (ties to the claim)": (M, NONE, 3, 0, 1, 1, UPDATE, True),
    "m,none: older (released bid) -> L&R": (M, NONE, 3, 0, 1, 2, LEAVE, True),
    "none,i: still ours -> restamp own & R": (NONE, I, 0, 5, 2, 1, RESTAMP, True),
    "none,k -> U&R": (NONE, K, 0, 5, 1, 2, UPDATE, True),
    "none,m: newer -> U&R": (NONE, M, 0, 5, 2, 1, UPDATE, True),
    "none,m: not newer -> L&NR": (NONE, M, 0, 5, 1, 1, LEAVE, False),
    "none,none -> L&NR": (NONE, NONE, 0, 0, 1, 1, LEAVE, False),
}


@pytest.mark.parametrize("case", CASES.values(), ids=CASES.keys())
def test_acbba_row(case):
    zk, zi, yk, yi, tk, ti, action, rebroadcast = case
    actions, asks = acbba_decide(
        I, K,
        np.array([float(yi)]), np.array([zi]), np.array([float(ti)]),
        np.array([float(yk)]), np.array([zk]), np.array([float(tk)]),
    )  # fmt: skip
    assert int(actions[0]) == action
    assert bool(asks[0]) == rebroadcast


def test_apply_updates_resets_and_restamps():
    bids = np.array([5.0, 5.0, 5.0])
    winners = np.array([K, I, I])
    times = np.array([1.0, 1.0, 1.0])
    # Task 0: (k, k) newer -> update; task 1: (i... no, k says i) (i, i) -> leave;
    # task 2: (k, i) sender outbids -> update.
    changed, asks = acbba_apply(
        I, bids, winners, times, K,
        np.array([7.0, 5.0, 9.0]), np.array([K, I, K]), np.array([2.0, 1.0, 1.5]), 10.0,
    )  # fmt: skip
    assert changed and asks
    assert bids.tolist() == [7.0, 5.0, 9.0]
    assert winners.tolist() == [K, I, K]
    assert times.tolist() == [2.0, 1.0, 1.5]
    # Reset (i, k): the sender thinks the receiver wins, the receiver thinks the sender.
    changed, _ = acbba_apply(
        I, bids, winners, times, K,
        np.array([7.0, 5.0, 9.0]), np.array([I, I, K]), np.array([2.0, 1.0, 1.5]), 11.0,
    )  # fmt: skip
    assert changed and winners[0] == NO_WINNER and bids[0] == 0.0 and times[0] == 11.0


def test_a_newer_time_on_the_same_bid_is_taken_but_not_rebroadcast():
    # (k, k) and (m, m): same winner and bid, newer time (a holder vouching for its bid).
    # Without vouched the table's own rebroadcast stands.
    _, asks = acbba_decide(
        I, K, np.array([5.0]), np.array([K]), np.array([1.0]),
        np.array([5.0]), np.array([K]), np.array([4.0]),
    )  # fmt: skip
    assert asks[0]
    for zk in (K, M):
        actions, asks = acbba_decide(
            I, K, np.array([5.0]), np.array([zk]), np.array([1.0]),
            np.array([5.0]), np.array([zk]), np.array([4.0]), vouched=True,
        )  # fmt: skip
        assert int(actions[0]) == UPDATE and not asks[0]
        # A changed bid with a newer time is news.
        actions, asks = acbba_decide(
            I, K, np.array([5.0]), np.array([zk]), np.array([1.0]),
            np.array([6.0]), np.array([zk]), np.array([4.0]), vouched=True,
        )  # fmt: skip
        assert int(actions[0]) == UPDATE and asks[0]


def test_a_claim_its_holder_sends_against_a_newer_entry_carries_the_sending_time():
    # Task 0: (k, m), k's higher bid made at 1 beats m's entry made at 3; task 1: (k, i),
    # the same against the receiver's own bid; task 2: (k, none) against a reset at 3;
    # task 3: (k, m), k's lower bid but newer (5 > 3) keeps its own time.
    bids = np.array([5.0, 5.0, 0.0, 5.0])
    winners = np.array([M, I, NONE, M])
    times = np.array([3.0, 3.0, 3.0, 3.0])
    changed, asks = acbba_apply(
        I, bids, winners, times, K,
        np.array([9.0, 9.0, 9.0, 4.0]), np.array([K, K, K, K]), np.array([1.0, 1.0, 1.0, 5.0]),
        10.0, sent_s=6.0,
    )  # fmt: skip
    assert changed and asks
    assert bids.tolist() == [9.0, 9.0, 9.0, 4.0]
    assert winners.tolist() == [K, K, K, K]
    # Not newer than what it replaced: as new as the message (sent at 6), not its bid.
    assert times.tolist() == [6.0, 6.0, 6.0, 5.0]


def test_only_a_claim_on_the_senders_own_bid_is_confirmed():
    # (m, n): a relayed claim of m that wins is taken with its own time, sent_s or not;
    # (k, k): the sender's newer entry on its own claim likewise.
    bids = np.array([5.0, 5.0])
    winners = np.array([N, K])
    times = np.array([1.0, 1.0])
    acbba_apply(
        I, bids, winners, times, K,
        np.array([9.0, 6.0]), np.array([M, K]), np.array([2.0, 2.0]), 10.0, sent_s=6.0,
    )  # fmt: skip
    assert winners.tolist() == [M, K] and times.tolist() == [2.0, 2.0]


def test_without_a_sending_time_a_confirmed_claim_keeps_its_own():
    bids, winners, times = np.array([5.0]), np.array([M]), np.array([3.0])
    acbba_apply(
        I, bids, winners, times, K, np.array([9.0]), np.array([K]), np.array([1.0]), 10.0,
    )  # fmt: skip
    assert winners.tolist() == [K] and times.tolist() == [1.0]


@pytest.mark.parametrize("zi", [RECEIVER, OTHER, NOBODY])
def test_every_update_to_the_senders_own_claim_against_another_entry_is_confirmed(zi):
    for flags in np.ndindex(2, 2, 2, 2):
        same_other, outbid, newer, same_time = (bool(f) for f in flags)
        action, _ = acbba_action(SENDER, zi, same_other, outbid, newer, same_time)
        assert action != UPDATE


def test_a_newer_copy_of_our_own_claim_is_answered_with_an_empty_entry_unless_vouched():
    # The receiver gave task 0 up for m's claim made at 2; a neighbour still has the
    # receiver's own claim, confirmed at 3.
    args = (np.array([6.0]), np.array([M]), np.array([2.0]))
    bids, winners, times = (a.copy() for a in args)
    changed, asks = acbba_apply(
        I, bids, winners, times, K, np.array([5.0]), np.array([I]), np.array([3.0]), 10.0,
    )  # fmt: skip
    assert changed and asks
    assert (bids[0], winners[0], times[0]) == (0.0, NONE, 10.0)
    # Vouching agents' copies always carry their sending times: leave, as in the paper.
    actions, asks = acbba_decide(
        I, K, *args, np.array([5.0]), np.array([I]), np.array([3.0]), vouched=True
    )
    assert int(actions[0]) == LEAVE and asks[0]
