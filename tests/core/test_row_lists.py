"""A round's rows as lists of the entries where each differs from a reference row."""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.core.row_lists import differs, lists_of, reference


def _alike_rows(rng, n_rows, n_tasks, n_agents=8):
    """Rows made of one base row but in 3 entries each, some of them -0.0 or NaN bids."""
    winners = np.tile(rng.integers(-1, n_agents, size=n_tasks), (n_rows, 1))
    bids = np.tile(rng.choice([0.0, 10.0, 20.0], size=n_tasks), (n_rows, 1))
    for row in range(n_rows):
        tasks = rng.integers(n_tasks, size=3)
        winners[row, tasks] = rng.integers(-1, n_agents, 3)
        bids[row, tasks] = rng.choice([0.0, -0.0, 10.0, 20.0, np.nan], 3)
    return bids, winners


def test_an_entry_differs_in_any_bit():
    """Winner or bid unequal, a bid of the other sign of zero, or a NaN: differs."""
    assert not differs(3, 10.0, 3, 10.0)
    assert not differs(-1, 0.0, -1, 0.0)
    assert differs(3, 10.0, 4, 10.0)
    assert differs(3, 10.0, 3, 20.0)
    assert differs(-1, -0.0, -1, 0.0)
    assert differs(3, np.nan, 3, np.nan)


@pytest.mark.parametrize("seed", range(5))
def test_a_row_lists_exactly_its_entries_that_are_not_the_reference(seed):
    """`lists_of` against numpy's bit comparison: the tasks, their winners and bids."""
    rng = np.random.default_rng(4000 + seed)
    n_rows, n_tasks = 12, 40
    bids, winners = _alike_rows(rng, n_rows, n_tasks)
    used = np.array([0, 2, 3, 7, 11])
    ref_z, ref_y = reference((bids, winners, used))
    start, tasks, z, y = lists_of(bids, winners, used, ref_z, ref_y)
    for row in range(n_rows):
        listed = tasks[start[row] : start[row + 1]]
        if row not in used:
            assert listed.size == 0
            continue
        same = (winners[row] == ref_z) & (bids[row].view(np.uint64) == ref_y.view(np.uint64))
        np.testing.assert_array_equal(listed, np.flatnonzero(~same))
        np.testing.assert_array_equal(z[start[row] : start[row + 1]], winners[row, listed])
        np.testing.assert_array_equal(y[start[row] : start[row + 1]], bids[row, listed])


def test_the_reference_is_the_majority_where_there_is_one():
    """Per task, the entry more than half of the voting rows hold (of two sets of rows)."""
    rng = np.random.default_rng(7)
    bids, winners = _alike_rows(rng, 9, 30)
    more_bids, more_winners = _alike_rows(rng, 4, 30)
    ref_z, ref_y = reference((bids, winners, np.arange(9)), (more_bids, more_winners, [1, 3]))
    votes_z = np.vstack([winners, more_winners[[1, 3]]])
    votes_y = np.vstack([bids, more_bids[[1, 3]]])
    checked = 0
    for j in range(30):
        entries = list(zip(votes_z[:, j].tolist(), votes_y[:, j].view(np.uint64).tolist()))
        top = max(set(entries), key=entries.count)
        if entries.count(top) * 2 > len(entries):
            assert (ref_z[j], ref_y[j : j + 1].view(np.uint64)[0]) == top
            checked += 1
    assert checked > 20
