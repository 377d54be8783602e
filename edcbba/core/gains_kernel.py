"""The batched gains and choice of `TimeDiscountedReward.best_additions` as compiled loops.

The same expressions as `TimeDiscountedReward._gains`, element for element and in the
same order of operations, with numpy's own ``exp`` and ``expm1`` in between (a compiled
``exp`` differs from numpy's in the last bits): `arrival_times` and `candidates` set out
each agent's path and the tasks worth computing, `exponents` writes the two exponent
grids, numpy exponentiates them, and `best_additions` combines them, takes each task's
best insertion and chooses the task by `edcbba.core.bundle.build_bundle`'s rule. So
every gain is bit for bit the one numpy's expression gives
(`tests/core/test_bundles_batched.py`), without numpy's dozen passes and temporaries
over the (agents, stops, tasks) grid, and no (agents, tasks) array is made.

Exponentials are the cost, so they are computed for few tasks: `screen` bounds every
candidate's gain with none (a polynomial above ``exp``), the few tasks of the largest
bounds are computed first, and then only those whose bound reaches the best gain they
gave (`reaching`); a task left out has a smaller gain, so could not have been chosen.
Compiled by numba on first use, cached next to this file.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "BOUND_MARGIN",
    "arrival_times",
    "best_additions",
    "best_of_rows",
    "candidates",
    "exponents",
    "reaching",
    "screen",
]


@numba.njit(cache=True, nogil=True)
def _stop(a, n, agent, path_idx, lengths, times, available, durations, agent_task_m,
          task_task_m):  # fmt: skip
    """Stop n of row a's path (0: the agent's start), as `exponents` and `screen` read it.

    Returns its departure, the task at it (-1: the start), the task after it (0 if
    none), that leg's length, and whether a later task follows.
    """
    if n == 0:
        depart, here = available[agent], -1
    else:
        here = path_idx[a, n - 1]
        depart = times[a, n - 1] + durations[here]
    inner = n < lengths[a]
    following = path_idx[a, n] if inner else 0
    old = agent_task_m[agent, following] if n == 0 else task_task_m[here, following]
    return depart, here, following, old, inner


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
        first = column_start[a]
        width = column_start[a + 1] - first
        for n in range(lengths[a] + 1):
            depart, here, following, old, inner = _stop(
                a, n, agent, path_idx, lengths, times, available, durations, agent_task_m,
                task_task_m,
            )  # fmt: skip
            legs = agent_task_m[agent] if here < 0 else task_task_m[here]
            own_row = own_at[a] + n * width
            later_row = later_at[a] + n * width
            for c in range(width):
                t = columns[first + c]
                leg = legs[t]
                own[own_row + c] = neg * (depart + leg / speed)
                if inner:
                    delta = (leg + task_task_m[following, t] - old) / speed
                    delta += durations[t]
                    later[later_row + c] = neg * delta
    return own, later, own_at, later_at


#: `screen`'s bounds are raised by this much of the values they add, far above the
#: rounding of the exponentials and sums they stand for.
BOUND_MARGIN = 1e-9

#: The bounds' arithmetic may be reordered and contracted (their margin covers it); the
#: infinities and NaNs that mark tasks stay meaningful.
_LOOSE = {"contract", "reassoc", "arcp", "nsz"}

#: An exponent above 0 by more than this is no rounding error (that is about 1e-13
#: here): `screen` gives up its bound there. Up to it, counting the exponent as 0 loses
#: at most this much of the value, which `BOUND_MARGIN` covers.
_ROUNDING = 1e-10


@numba.njit(cache=True, nogil=True, fastmath=_LOOSE)
def _exp_above(x):
    """A number at least ``exp(x)`` for x <= 0, with no exponential computed.

    ``1 + y + y^2 / 2`` at ``y = max(x, -1)``: at least ``exp(y)`` (its Taylor
    remainder is negative there), and ``exp(y) >= exp(x)``. Within 0.2% of ``exp`` at
    -0.1, 1.6% at -0.3, 36% at -1. A positive x counts as 0 (`screen` allows only
    rounding there, which its margin covers).
    """
    y = min(max(x, -1.0), 0.0)
    return 1.0 + y * (1.0 + 0.5 * y)


@numba.njit(cache=True, nogil=True, fastmath=_LOOSE)
def screen(agents, path_idx, lengths, times, speeds, available, durations, agent_task_m,
           task_task_m, lam, columns, column_start, values, bids, after, reach,
           first_count):  # fmt: skip
    """Per row, the candidates split by a bound on their gain: the likeliest first.

    The gain at stop n is ``c_t exp(own) + expm1(later) * after[a, n]``, with no
    exponential computed here:

    - ``c_t exp(own) <= R exp(own - r)``, R the task's reach bound
      (`TimeDiscountedReward.reach_bounds`, at least ``c_t exp(r)``) and r its
      exponent straight from the start; ``own <= r`` (no path beats the straight leg);
    - ``expm1(later) <= exp(later) - 1`` with ``later <= 0`` (the detour and the
      task's duration only delay what follows), times ``after >= 0``;
    - each ``exp`` by `_exp_above`, and `BOUND_MARGIN` above their sum for rounding.

    A task's bound is the largest over its stops. Where a value is not positive,
    ``after`` is negative, or an exponent above 0 is more than rounding, there is no
    bound (infinite). A candidate whose bound is below the agent's bid cannot beat it
    and is dropped. Of the rest, the ``first_count`` with the largest bounds come first
    (the lowest tasks on ties).

    Returns:
        The first tasks of each row and their offsets, then the rest, their offsets and
        their bounds; each row's in ascending task order.
    """
    n_rows = path_idx.shape[0]
    neg = -lam
    n_cells = columns.shape[0]
    first = np.empty(n_cells, dtype=np.int64)
    first_start = np.zeros(n_rows + 1, dtype=np.int64)
    rest = np.empty(n_cells, dtype=np.int64)
    rest_start = np.zeros(n_rows + 1, dtype=np.int64)
    rest_bound = np.empty(n_cells)
    n_tasks = bids.shape[1]
    top = np.empty(n_tasks)  # per task: its bound
    # Per stop of the row's path: its task, the next, the later departure's exponent
    # against the start's, the leg to the next, and the value after it.
    longest = path_idx.shape[1] + 1
    stop_at = np.empty(longest, dtype=np.int64)
    stop_next = np.empty(longest, dtype=np.int64)
    stop_shift = np.empty(longest)
    stop_old = np.empty(longest)
    stop_tail = np.empty(longest)
    leader = np.empty(first_count, dtype=np.int64)  # the first, best bound first
    n_first = n_rest = 0
    for a in range(n_rows):
        agent = agents[a]
        start, end = column_start[a], column_start[a + 1]
        unbounded = False
        for n in range(lengths[a]):
            unbounded |= not after[a, n] >= 0.0  # negative, or NaN
        # Bounds need no exact arithmetic: a multiplication for each division by v.
        per_m = 1.0 / speeds[a]
        length = lengths[a]
        for n in range(length + 1):
            depart, here, following, old, inner = _stop(
                a, n, agent, path_idx, lengths, times, available, durations, agent_task_m,
                task_task_m,
            )  # fmt: skip
            stop_at[n] = here
            stop_next[n] = following
            stop_shift[n] = neg * (depart - available[agent])
            stop_old[n] = old
            stop_tail[n] = after[a, n] if inner else 0.0
        straight = agent_task_m[agent]
        for c in range(start, end):
            t = columns[c]
            r = reach[agent, t]
            to_t = straight[t]
            best = -np.inf
            # No NaN anywhere and no exponent above 0 beyond rounding (comparisons with
            # NaN are false, so a NaN clears it too).
            sound = True
            for n in range(length + 1):
                here = stop_at[n]
                leg = to_t if here < 0 else task_task_m[here, t]
                # own - r: the later departure, and the leg against the straight one.
                slower = stop_shift[n] + neg * (leg - to_t) * per_m
                bound = r * _exp_above(slower) + BOUND_MARGIN * (r + stop_tail[n])
                sound &= slower <= _ROUNDING
                if n < length:
                    later = neg * ((leg + task_task_m[stop_next[n], t] - stop_old[n]) * per_m
                                   + durations[t])  # fmt: skip
                    bound += stop_tail[n] * (_exp_above(later) - 1.0)
                    sound &= later <= _ROUNDING
                sound &= bound == bound
                best = max(best, bound)
            top[t] = best if sound else np.inf
        n_first, n_rest = _split(columns, start, end, top, bids[agent], values, unbounded,
                                 leader, first, n_first, rest, rest_bound, n_rest)  # fmt: skip
        first_start[a + 1] = n_first
        rest_start[a + 1] = n_rest
    return first[:n_first], first_start, rest[:n_rest], rest_start, rest_bound[:n_rest]


@numba.njit(cache=True, nogil=True)
def _split(columns, start, end, top, bids, values, unbounded, leader, first, n_first, rest,
           rest_bound, n_rest):  # fmt: skip
    """`screen`'s split of one row's candidates ``columns[start:end]`` by their bounds.

    ``top[t]``: task t's bound, infinite where ``unbounded``, its value is not positive
    or it is NaN; a bound below the bid ``bids[t]`` drops the task. The ``len(leader)``
    kept tasks of the largest bounds (the lowest on ties) are appended to ``first``,
    the other kept ones to ``rest`` with their bounds, each in ascending task order.

    Returns:
        The new lengths of ``first`` and ``rest``.
    """
    first_count = leader.shape[0]
    leading = 0  # leader[:leading]: the first so far, best bound first
    for c in range(start, end):
        t = columns[c]
        if unbounded or not values[t] > 0.0 or top[t] != top[t]:
            top[t] = np.inf
        if top[t] < bids[t]:
            top[t] = np.nan  # dropped
            continue
        place = leading
        while place > 0 and top[t] > top[leader[place - 1]]:
            place -= 1
        if place < first_count:
            for k in range(min(leading, first_count - 1), place, -1):
                leader[k] = leader[k - 1]
            leader[place] = t
            leading = min(leading + 1, first_count)
    leader[:leading].sort()
    k = 0
    for c in range(start, end):
        t = columns[c]
        if k < leading and leader[k] == t:
            first[n_first] = t
            n_first += 1
            k += 1
        elif top[t] == top[t]:
            rest[n_rest] = t
            rest_bound[n_rest] = top[t]
            n_rest += 1
    return n_first, n_rest


@numba.njit(cache=True, nogil=True)
def reaching(rest, rest_start, rest_bound, task, gain):
    """Of `screen`'s rest, the tasks whose bound reaches row a's best gain so far.

    All of them where the row has none (``task[a] < 0``); no other can beat or tie it.
    """
    n_rows = rest_start.shape[0] - 1
    out = np.empty(rest.shape[0], dtype=np.int64)
    out_start = np.zeros(n_rows + 1, dtype=np.int64)
    count = 0
    for a in range(n_rows):
        for c in range(rest_start[a], rest_start[a + 1]):
            if task[a] < 0 or rest_bound[c] >= gain[a]:
                out[count] = rest[c]
                count += 1
        out_start[a + 1] = count
    return out[:count], out_start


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
