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
              task_task_m, lam):  # fmt: skip
    """The exponents of a task's own reward and of the later tasks' discount, per stop.

    Row a, stop n (0: the agent's start; n > 0: after the path's n-th task), task t:
    ``own[a, n, t] = -lam * (depart_n + leg_nt / v)`` and, for n below the path's length,
    ``later[a, n, t] = -lam * ((leg_nt + leg_t,next - leg_n,next) / v + d_t)``.
    """
    n_rows = path_idx.shape[0]
    longest = path_idx.shape[1]
    n_tasks = agent_task_m.shape[1]
    neg = -lam
    own = np.empty((n_rows, longest + 1, n_tasks))
    later = np.zeros((n_rows, longest, n_tasks))
    for a in range(n_rows):
        agent = agents[a]
        speed = speeds[a]
        length = lengths[a]
        for n in range(length + 1):
            if n == 0:
                depart = available[agent]
            else:
                depart = times[a, n - 1] + durations[path_idx[a, n - 1]]
            for t in range(n_tasks):
                leg = agent_task_m[agent, t] if n == 0 else task_task_m[path_idx[a, n - 1], t]
                own[a, n, t] = neg * (depart + leg / speed)
            if n < length:
                following = path_idx[a, n]
                for t in range(n_tasks):
                    leg = agent_task_m[agent, t] if n == 0 else task_task_m[path_idx[a, n - 1], t]
                    old = (
                        agent_task_m[agent, following]
                        if n == 0
                        else task_task_m[path_idx[a, n - 1], following]
                    )
                    delta = (leg + task_task_m[following, t] - old) / speed
                    delta += durations[t]
                    later[a, n, t] = neg * delta
        for n in range(length + 1, longest + 1):
            for t in range(n_tasks):
                own[a, n, t] = 0.0
    return own, later


@numba.njit(cache=True, nogil=True)
def best_insertions(own_exp, later_expm1, after, values, path_idx, lengths):
    """Each task's gain at its best insertion, and where: the first best stop on ties.

    ``gain[a, n, t] = c_t exp(own) + expm1(later) * after[a, n]`` (the second term only
    below the path's length); tasks already on the path get 0.
    """
    n_rows = own_exp.shape[0]
    n_tasks = own_exp.shape[2]
    best = np.empty((n_rows, n_tasks))
    positions = np.zeros((n_rows, n_tasks), dtype=np.int64)
    for a in range(n_rows):
        length = lengths[a]
        for t in range(n_tasks):
            top = -np.inf
            where = 0
            for n in range(length + 1):
                gain = values[t] * own_exp[a, n, t]
                if n < length:
                    gain += later_expm1[a, n, t] * after[a, n]
                if gain > top:
                    top = gain
                    where = n
            best[a, t] = top
            positions[a, t] = where
        for n in range(length):
            best[a, path_idx[a, n]] = 0.0
    return best, positions
