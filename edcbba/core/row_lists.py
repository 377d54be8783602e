"""A round's (y, z) rows as lists of the entries where each differs from one reference row.

The views of a round are alike: at N_a = 1000 a message row differs from a reference
row (`reference`, a majority per task) in 40-110 of its 2000 entries. The stale-evidence
loop (`edcbba.core.evidence_kernel.would_change_rows`) walks these lists instead of the
whole rows. An entry a list leaves out is the reference's, bit for bit (`differs`), so
that a loop may read the reference in its place with the same results. Compiled by
numba on first use, cached next to this file.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["differs", "lists_of", "reference"]


@numba.njit(cache=True, nogil=True)
def differs(z, y, ref_z, ref_y):
    """Is the entry (``z``, ``y``) other than (``ref_z``, ``ref_y``) in any bit?

    Winners equal and bids equal, with the same sign (0.0 is not -0.0): the same bits.
    A NaN bid always differs.
    """
    return not (z == ref_z and y == ref_y and math.copysign(1.0, y) == math.copysign(1.0, ref_y))


@numba.njit(cache=True, nogil=True)
def _vote(bids, winners, used, ref_z, ref_y, votes):
    """Rows ``used`` of (y, z) cast their votes (`reference`)."""
    for r in used:
        for j in range(bids.shape[1]):
            z, y = winners[r, j], bids[r, j]
            if votes[j] == 0:
                ref_z[j], ref_y[j], votes[j] = z, y, 1
            elif differs(z, y, ref_z[j], ref_y[j]):
                votes[j] -= 1
            else:
                votes[j] += 1


def reference(*rows: tuple[np.ndarray, np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per task, an entry (z, y) that most of the rows hold: (z, y), each of shape (N_t,).

    ``rows``: each (y, z, used), rows ``used`` of (y, z) voting. Boyer and Moore's
    vote: the majority where one exists, else some entry held. Any entry gives the
    loops the same results; one that many rows hold keeps their lists short.
    """
    bids, winners, _ = rows[0]
    ref_z = np.zeros(bids.shape[1], dtype=winners.dtype)
    ref_y = np.zeros(bids.shape[1], dtype=bids.dtype)
    votes = np.zeros(bids.shape[1], dtype=np.int64)
    for bids, winners, used in rows:
        _vote(bids, winners, np.asarray(used, dtype=np.int64), ref_z, ref_y, votes)
    return ref_z, ref_y


@numba.njit(cache=True, nogil=True)
def _lists(bids, winners, used, ref_z, ref_y):
    n_rows, n_tasks = bids.shape
    start = np.zeros(n_rows + 1, dtype=np.int64)
    for r in used:
        count = 0
        for j in range(n_tasks):
            if differs(winners[r, j], bids[r, j], ref_z[j], ref_y[j]):
                count += 1
        start[r + 1] = count
    for r in range(n_rows):
        start[r + 1] += start[r]
    tasks = np.empty(start[n_rows], dtype=np.int64)
    z = np.empty(start[n_rows], dtype=winners.dtype)
    y = np.empty(start[n_rows], dtype=bids.dtype)
    for r in used:
        n = start[r]
        for j in range(n_tasks):
            if differs(winners[r, j], bids[r, j], ref_z[j], ref_y[j]):
                tasks[n], z[n], y[n] = j, winners[r, j], bids[r, j]
                n += 1
    return start, tasks, z, y


def lists_of(bids, winners, used, ref_z, ref_y):
    """Rows ``used`` of (y, z) as their entries that differ from the reference, by task.

    Returns (start, tasks, z, y): row r's entries are ``tasks``, ``z`` and ``y`` over
    ``start[r]:start[r + 1]``; a row not used has none.
    """
    return _lists(bids, winners, np.asarray(used, dtype=np.int64), ref_z, ref_y)
