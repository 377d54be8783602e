"""The batched gains and choice of `TimeDiscountedReward.best_additions` as compiled loops.

The same expressions as `TimeDiscountedReward._gains`, element for element and in the
same order of operations, with numpy's own ``exp`` and ``expm1`` in between (a compiled
``exp`` differs from numpy's in the last bits): `arrival_times` and `candidates` set out
each agent's path and the tasks worth computing, `exponents` writes the two exponent
grids, numpy exponentiates them, and `best_additions` combines them, takes each task's
best insertion and chooses the task by `edcbba.core.bundle.build_bundle`'s rule. So
every gain is bit for bit the one numpy's expression gives
(`tests/core/test_bundles_batched.py`), without numpy's dozen passes and temporaries
over the (agents, stops, tasks) grid, and no (agents, tasks) array is made. Compiled by
numba on first use, cached next to this file.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["arrival_times", "best_additions", "best_of_rows", "candidates", "exponents"]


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
def arrival_times(agents, path_idx, lengths, speeds, available, durations, agent_task_m,
                  task_task_m):  # fmt: skip
    """`TimeDiscountedReward.arrival_times_s` of each row's path, zeros past its length."""
    times = np.zeros(path_idx.shape)
    for a in range(path_idx.shape[0]):
        agent = agents[a]
        clock = available[agent]
        for k in range(lengths[a]):
            task = path_idx[a, k]
            leg = agent_task_m[agent, task] if k == 0 else task_task_m[path_idx[a, k - 1], task]
            clock += leg / speeds[a]
            times[a, k] = clock
            clock += durations[task]
    return times


@numba.njit(cache=True, nogil=True)
def candidates(agents, path_idx, lengths, bids, bounds, compatible, check_compatible):
    """Per row, the tasks the agent may add: off its path, compatible, bound >= its bid.

    A task whose bound (`TimeDiscountedReward.reach_bounds`) is below the agent's bid on
    it cannot beat that bid. Returns the tasks of every row in ascending order, one row
    after the other, and each row's offset.
    """
    n_rows = path_idx.shape[0]
    n_tasks = bids.shape[1]
    columns = np.empty(n_rows * n_tasks, dtype=np.int64)
    column_start = np.zeros(n_rows + 1, dtype=np.int64)
    on_path = np.zeros(n_tasks, dtype=np.bool_)
    count = 0
    for a in range(n_rows):
        agent = agents[a]
        for k in range(lengths[a]):
            on_path[path_idx[a, k]] = True
        for t in range(n_tasks):
            if on_path[t] or bounds[agent, t] < bids[agent, t]:
                continue
            if check_compatible and not compatible[agent, t]:
                continue
            columns[count] = t
            count += 1
        for k in range(lengths[a]):
            on_path[path_idx[a, k]] = False
        column_start[a + 1] = count
    return columns[:count], column_start


@numba.njit(cache=True, nogil=True)
def _beats(gain, agent, bid, winner, no_winner):
    """`edcbba.core.bundle.build_bundle`'s rule: above the bid, or equal and a lower index."""
    return gain > bid or (gain == bid and winner != no_winner and agent < winner)


@numba.njit(cache=True, nogil=True)
def best_additions(own_exp, later_expm1, own_at, later_at, after, values, path_idx, lengths,
                   columns, column_start, agents, bids, winners, no_winner):  # fmt: skip
    """Per row, the task `build_bundle` adds next: its gain and insertion, task -1 if none.

    ``gain[a, n, t] = c_t exp(own) + expm1(later) * after[a, n]`` (the second term only
    below the path's length), at each candidate's first best stop; of those
    that beat the agent's view (`_beats`), the greatest, the lowest task on ties; none
    if its gain is not positive. ``columns`` are `candidates`' (every other task's gain
    is 0, on the path or not compatible, or below the bid), so this is `build_bundle`'s
    argmax over every task.
    """
    n_rows = path_idx.shape[0]
    task = np.full(n_rows, -1, dtype=np.int64)
    gain_of = np.zeros(n_rows)
    position = np.zeros(n_rows, dtype=np.int64)
    for a in range(n_rows):
        agent = agents[a]
        length = lengths[a]
        first = column_start[a]
        width = column_start[a + 1] - first
        chosen = -1
        chosen_gain = 0.0
        chosen_at = 0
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
            if _beats(top, agent, bids[agent, t], winners[agent, t], no_winner) and (
                chosen < 0 or top > chosen_gain
            ):
                chosen, chosen_gain, chosen_at = t, top, where
        if chosen >= 0 and chosen_gain > 0.0:
            task[a], gain_of[a], position[a] = chosen, chosen_gain, chosen_at
    return task, gain_of, position


@numba.njit(cache=True, nogil=True)
def best_of_rows(gains, agents, bids, winners, no_winner):
    """`best_additions` from whole rows of gains: agent ``agents[a]``'s are ``gains[agents[a]]``.

    For agents with an empty path, whose gains do not depend on the path.
    """
    n_rows = agents.shape[0]
    task = np.full(n_rows, -1, dtype=np.int64)
    gain_of = np.zeros(n_rows)
    for a in range(n_rows):
        agent = agents[a]
        chosen = -1
        chosen_gain = 0.0
        for t in range(gains.shape[1]):
            g = gains[agent, t]
            if _beats(g, agent, bids[agent, t], winners[agent, t], no_winner) and (
                chosen < 0 or g > chosen_gain
            ):
                chosen, chosen_gain = t, g
        if chosen >= 0 and chosen_gain > 0.0:
            task[a], gain_of[a] = chosen, chosen_gain
    return task, gain_of
