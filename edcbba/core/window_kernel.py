"""The batched bids and choice of `TimeWindowReward.best_additions` as compiled loops.

`window_exponents` sets out, for each agent of a batch, every task it may add and every
stop of its path: the start the task would get there (``min_start``), whether the later
tasks keep their planned starts (``min_start <= max_start``) and the reward's exponent,
with `TimeWindowReward.marginal_gains`' expressions in its order of operations. numpy
exponentiates the exponents (a compiled ``exp`` differs from numpy's in the last bits),
and `window_choice` takes each task's best feasible stop and the task
`edcbba.core.bundle.build_bundle` would add. So every bid is bit for bit the per-agent
one (`tests/core/test_bundles_batched.py`). Compiled by numba on first use, cached next
to this file.
"""

from __future__ import annotations

import numba
import numpy as np

from edcbba.core.gains_kernel import _beats

__all__ = ["window_choice", "window_exponents"]


@numba.njit(cache=True, nogil=True)
def _on_path(task, path_idx, a, length):
    for n in range(length):
        if path_idx[a, n] == task:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def window_exponents(agents, path_idx, lengths, starts, speeds, available, durations,
                     agent_task_m, task_task_m, open_s, close_s, values, lam, bids,
                     compatible, check):  # fmt: skip
    """Every stop of every task a row may add: its start, feasibility and exponent.

    Row a's tasks are those off its path, that its agent may serve (``check``) and whose
    value reaches its bid (a reward is at most the task's value, so no other can beat
    the bid). They are ``columns[column_start[a]:column_start[a + 1]]``; each one's
    ``lengths[a] + 1`` stops follow one another in the flat arrays from
    ``stop_start[a]``.
    """
    n_rows = path_idx.shape[0]
    n_tasks = values.shape[0]
    neg = -lam
    column_start = np.zeros(n_rows + 1, dtype=np.int64)
    stop_start = np.zeros(n_rows + 1, dtype=np.int64)
    columns = np.empty(n_rows * n_tasks, dtype=np.int64)
    count = 0
    for a in range(n_rows):
        agent = agents[a]
        for t in range(n_tasks):
            if check and not compatible[agent, t]:
                continue
            if values[t] < bids[agent, t] or _on_path(t, path_idx, a, lengths[a]):
                continue
            columns[count] = t
            count += 1
        column_start[a + 1] = count
        stop_start[a + 1] = stop_start[a] + (count - column_start[a]) * (lengths[a] + 1)
    total = stop_start[n_rows]
    exponent = np.empty(total)
    begin = np.empty(total)
    feasible = np.empty(total, dtype=np.bool_)
    for a in range(n_rows):
        agent = agents[a]
        n = lengths[a]
        speed = speeds[a]
        cell = stop_start[a]
        for c in range(column_start[a], column_start[a + 1]):
            t = columns[c]
            for q in range(n + 1):
                if q == 0:
                    ready = available[agent] + agent_task_m[agent, t] / speed
                else:
                    prev = path_idx[a, q - 1]
                    ready = starts[a, q - 1] + durations[prev] + task_task_m[prev, t] / speed
                min_start = max(open_s[t], ready)
                if q < n:
                    nxt = path_idx[a, q]
                    latest = starts[a, q] - durations[t] - task_task_m[t, nxt] / speed
                    max_start = min(close_s[t], latest)
                else:
                    max_start = close_s[t]
                exponent[cell] = neg * (min_start - open_s[t])
                begin[cell] = min_start
                feasible[cell] = min_start <= max_start
                cell += 1
    return exponent, begin, feasible, columns[:count], column_start, stop_start


@numba.njit(cache=True, nogil=True)
def window_choice(exps, begin, feasible, columns, column_start, stop_start, lengths, values,
                  agents, bids, winners, no_winner):  # fmt: skip
    """Per row, the task `build_bundle` adds next: bid, insertion and start; task -1 if none.

    A task's bid is ``c_t exp(exponent)`` at its first best feasible stop (0 where none
    is); of the tasks whose bid beats the agent's view (`_beats`), the greatest, the
    lowest task on ties; none if its bid is not positive.
    """
    n_rows = lengths.shape[0]
    task = np.full(n_rows, -1, dtype=np.int64)
    gain_of = np.zeros(n_rows)
    position = np.zeros(n_rows, dtype=np.int64)
    start_of = np.zeros(n_rows)
    for a in range(n_rows):
        agent = agents[a]
        stops = lengths[a] + 1
        cell = stop_start[a]
        chosen = -1
        chosen_gain = 0.0
        chosen_at = 0
        chosen_start = 0.0
        for c in range(column_start[a], column_start[a + 1]):
            t = columns[c]
            best = 0.0
            where = 0
            best_start = 0.0
            for q in range(stops):
                score = values[t] * exps[cell + q]
                if feasible[cell + q] and score > best:
                    best, where, best_start = score, q, begin[cell + q]
            cell += stops
            if _beats(best, agent, bids[agent, t], winners[agent, t], no_winner) and (
                chosen < 0 or best > chosen_gain
            ):
                chosen, chosen_gain, chosen_at, chosen_start = t, best, where, best_start
        if chosen >= 0 and chosen_gain > 0.0:
            task[a], gain_of[a] = chosen, chosen_gain
            position[a], start_of[a] = chosen_at, chosen_start
    return task, gain_of, position, start_of
