"""The batched gains of `TimeDiscountedReward.marginal_gains_many` as compiled loops.

The same expressions as `TimeDiscountedReward._gains`, element for element and in the
same order of operations, with numpy's own ``exp`` and ``expm1`` in between (a compiled
``exp`` differs from numpy's in the last bits): `exponents` writes the two exponent
grids, numpy exponentiates them, and `best_insertions` combines them and takes each
task's best insertion. So every value is bit for bit the one numpy's expression gives
(`tests/core/test_bundles_batched.py`), without numpy's dozen passes and temporaries
over the (agents, stops, tasks) grid. Compiled by numba on first use, cached next to
this file.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["best_insertions", "exponents"]


@numba.njit(cache=True, nogil=True)
def exponents(agents, path_idx, lengths, times, speeds, available, durations, agent_task_m,
              task_task_m, lam, columns, column_start):  # fmt: skip
    """The exponents of a task's own reward and of the later tasks' discount, per stop.

    Row a, stop n (0: the agent's start; n > 0: after the path's n-th task), task t:
    ``own = -lam * (depart_n + leg_nt / v)`` and, for n below the path's length,
    ``later = -lam * ((leg_nt + leg_t,next - leg_n,next) / v + d_t)``. Only row a's
    tasks ``columns[column_start[a]:column_start[a + 1]]`` are computed; each row's
    block is (stops x those tasks), the rows one after the other, in flat arrays.

    Returns:
        ``own``, ``later`` and the offsets of each row's block in them.
    """
    n_rows = path_idx.shape[0]
    neg = -lam
    own_at = np.zeros(n_rows + 1, dtype=np.int64)
    later_at = np.zeros(n_rows + 1, dtype=np.int64)
    for a in range(n_rows):
        width = column_start[a + 1] - column_start[a]
        own_at[a + 1] = own_at[a] + (lengths[a] + 1) * width
        later_at[a + 1] = later_at[a] + lengths[a] * width
    own = np.empty(own_at[n_rows])
    later = np.empty(later_at[n_rows])
    for a in range(n_rows):
        agent = agents[a]
        speed = speeds[a]
        length = lengths[a]
        first = column_start[a]
        width = column_start[a + 1] - first
        for n in range(length + 1):
            if n == 0:
                depart = available[agent]
            else:
                depart = times[a, n - 1] + durations[path_idx[a, n - 1]]
            inner = n < length  # a later task follows this stop
            following = path_idx[a, n] if inner else 0
            if n == 0:
                old = agent_task_m[agent, following]
            else:
                old = task_task_m[path_idx[a, n - 1], following]
            own_row = own_at[a] + n * width
            later_row = later_at[a] + n * width
            for c in range(width):
                t = columns[first + c]
                leg = agent_task_m[agent, t] if n == 0 else task_task_m[path_idx[a, n - 1], t]
                own[own_row + c] = neg * (depart + leg / speed)
                if inner:
                    delta = (leg + task_task_m[following, t] - old) / speed
                    delta += durations[t]
                    later[later_row + c] = neg * delta
    return own, later, own_at, later_at


@numba.njit(cache=True, nogil=True)
def best_insertions(own_exp, later_expm1, own_at, later_at, after, values, path_idx, lengths,
                    columns, column_start, n_tasks):  # fmt: skip
    """Each computed task's gain at its best insertion, and where: the first best stop.

    ``gain[a, n, t] = c_t exp(own) + expm1(later) * after[a, n]`` (the second term only
    below the path's length); tasks already on the path get 0, tasks not computed
    ``-inf``.
    """
    n_rows = path_idx.shape[0]
    best = np.full((n_rows, n_tasks), -np.inf)
    positions = np.zeros((n_rows, n_tasks), dtype=np.int64)
    for a in range(n_rows):
        length = lengths[a]
        first = column_start[a]
        width = column_start[a + 1] - first
        for c in range(width):
            t = columns[first + c]
            top = -np.inf
            where = 0
            for n in range(length + 1):
                gain = values[t] * own_exp[own_at[a] + n * width + c]
                if n < length:
                    gain += later_expm1[later_at[a] + n * width + c] * after[a, n]
                if gain > top:
                    top = gain
                    where = n
            best[a, t] = top
            positions[a, t] = where
        for n in range(length):
            best[a, path_idx[a, n]] = 0.0
    return best, positions
