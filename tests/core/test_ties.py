"""The tie-break the loss-robust protocol adds to Table 1 (``tie_updates``).

Equal timestamps can leave two neighbours holding different entries for ever once the
agents they name stop broadcasting. Two rows may then take the sender's entry; the
pair must never swap entries back and forth.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edcbba.core.consensus import LEAVE, RESET, UPDATE, apply_messages_batch, decide
from edcbba.core.state import NO_WINNER

N_AGENTS = 5


def _stamps(**values: float) -> np.ndarray:
    s = np.zeros(N_AGENTS)
    for key, value in values.items():
        s[int(key[1:])] = value
    return s


def _plain(i, k, view_i, view_k):
    (y_i, z_i, s_i), (y_k, z_k, s_k) = view_i, view_k
    return decide(i, k, np.array(y_i), np.array(z_i), s_i, np.array(y_k), np.array(z_k), s_k)


def _receive(i, k, view_i, view_k):
    """Receiver i's (y, z) after k's message, by the tie-breaking batch step."""
    (y_i, z_i, s_i), (y_k, z_k, s_k) = view_i, view_k
    n_tasks = len(y_i)
    bids = np.zeros((N_AGENTS, n_tasks))
    winners = np.full((N_AGENTS, n_tasks), NO_WINNER)
    stamps = np.zeros((N_AGENTS, N_AGENTS))
    bids[i], winners[i], stamps[i] = y_i, z_i, s_i
    apply_messages_batch(
        bids, winners, stamps, np.array([i]), np.array([k]),
        np.array([y_k], dtype=float), np.array([z_k]), np.array([s_k]), np.array([9.0]),
        break_ties=True,
    )  # fmt: skip
    return bids[i], winners[i]


def _decide_ties(i, k, view_i, view_k):
    """UPDATE where the receiver's entry moved under the tie-breaking batch step."""
    y_i, z_i, _ = view_i
    bids, winners = _receive(i, k, view_i, view_k)
    moved = (winners != np.array(z_i)) | (bids != np.array(y_i))
    return np.where(moved, UPDATE, LEAVE)


def test_row_k_m_equal_stamps_take_the_senders_own_claim():
    # Receiver 0 names agent 2 (higher bid); sender 1 claims the task itself at a lower
    # bid; both last heard of agent 2 at the same instant.
    view_i = ([5.0], [2], _stamps(s1=1, s2=3))
    view_k = ([4.0], [1], _stamps(s0=1, s2=3))
    assert _plain(0, 1, view_i, view_k)[0] == LEAVE
    assert _decide_ties(0, 1, view_i, view_k)[0] == UPDATE
    # The other way round the sender keeps its claim: no swap.
    assert _decide_ties(1, 0, view_k, view_i)[0] == LEAVE


def test_row_m_n_newer_about_one_and_equal_about_the_other():
    # Receiver 0 names 2, sender 1 names 3; the sender heard of 3 later, of 2 at the
    # same instant; its bid is lower, so Table 1 needs both strictly newer.
    view_i = ([5.0], [2], _stamps(s2=3, s3=4))
    view_k = ([4.0], [3], _stamps(s2=3, s3=6))
    assert _plain(0, 1, view_i, view_k)[0] == LEAVE
    assert _decide_ties(0, 1, view_i, view_k)[0] == UPDATE
    assert _decide_ties(1, 0, view_k, view_i)[0] == LEAVE


def test_all_equal_stamps_stay_ambiguous():
    # Equal on both agents named: nothing says whose entry is newer; leave it.
    view_i = ([5.0], [2], _stamps(s2=3, s3=6))
    view_k = ([4.0], [3], _stamps(s2=3, s3=6))
    assert _decide_ties(0, 1, view_i, view_k)[0] == LEAVE
    # Rows naming nobody or the same agent are left to the table.
    none_i = ([0.0], [NO_WINNER], _stamps(s2=3))
    some_k = ([4.0], [2], _stamps(s2=3))
    assert _decide_ties(0, 1, none_i, some_k)[0] == LEAVE
    assert _decide_ties(1, 0, some_k, none_i)[0] == LEAVE
    same_i = ([5.0], [2], _stamps(s2=3))
    assert _decide_ties(0, 1, same_i, some_k)[0] == LEAVE


def _view(rng, n_tasks):
    bids = rng.choice([1.0, 2.0, 3.0], n_tasks)
    winners = rng.integers(-1, N_AGENTS, n_tasks)
    bids[winners == NO_WINNER] = 0.0
    return bids, winners, rng.choice([0.0, 1.0, 2.0], N_AGENTS)


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_property_ties_never_make_a_pair_swap_entries(seed):
    """Applied both ways at once, no task ends with the two agents' entries exchanged."""
    rng = np.random.default_rng(seed)
    n_tasks = 12
    i, k = rng.choice(N_AGENTS, 2, replace=False)
    view_i, view_k = _view(rng, n_tasks), _view(rng, n_tasks)
    bids = np.zeros((N_AGENTS, n_tasks))
    winners = np.full((N_AGENTS, n_tasks), NO_WINNER)
    stamps = np.zeros((N_AGENTS, N_AGENTS))
    for a, (y, z, s) in ((i, view_i), (k, view_k)):
        bids[a], winners[a], stamps[a] = y, z, s
    before = bids.copy(), winners.copy()
    apply_messages_batch(
        bids, winners, stamps, np.array([i, k]), np.array([k, i]),
        np.stack([view_k[0], view_i[0]]), np.stack([view_k[1], view_i[1]]),
        np.stack([view_k[2], view_i[2]]), np.array([5.0, 5.0]), break_ties=True,
    )  # fmt: skip
    differed = (before[1][i] != before[1][k]) | (before[0][i] != before[0][k])
    swapped = (
        differed
        & (winners[i] == before[1][k]) & (bids[i] == before[0][k])
        & (winners[k] == before[1][i]) & (bids[k] == before[0][i])
    )  # fmt: skip
    assert not swapped.any()


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_property_ties_only_add_updates_where_the_table_leaves(seed):
    rng = np.random.default_rng(seed)
    n_tasks = 12
    i, k = (int(a) for a in rng.choice(N_AGENTS, 2, replace=False))
    (y_i, z_i, s_i), (y_k, z_k, s_k) = _view(rng, n_tasks), _view(rng, n_tasks)
    plain = decide(i, k, y_i, z_i, s_i, y_k, z_k, s_k)
    bids, winners = _receive(i, k, (y_i, z_i, s_i), (y_k, z_k, s_k))
    after = (winners == z_k) & (bids == y_k)
    extra = after & ((z_i != z_k) | (y_i != y_k)) & (plain != UPDATE)
    # Every entry the plain table updates is still updated; resets are untouched; any
    # extra update was a LEAVE of the table.
    assert np.all(after[plain == UPDATE])
    assert np.all(winners[plain == RESET] == NO_WINNER)
    assert np.all(plain[extra] == LEAVE)
