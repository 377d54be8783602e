"""The default score: time-discounted reward, bid = marginal gain with best insertion.

For agent i at ``a_i`` with speed ``v_i`` and a path p = (j_1..j_n), arrival times are
``t_1 = |a_i - x_j1| / v_i`` and ``t_k = t_{k-1} + d_{j_{k-1}} + |x_{j_{k-1}} - x_{j_k}| / v_i``;
the path's score is ``S_i(p) = sum_k c_{j_k} exp(-discount * t_k)``. The bid on a task j not
in the path is Eq. 5 of the ED-CBBA paper: ``max_n S_i(p (+)_n j) - S_i(p)``.

Inserting j at position q changes nothing before q, gives j its own arrival time, and
delays every later task by the same detour ``delta``; so the gain of every task at every
position is ``c_j exp(-l t_j) + (exp(-l delta) - 1) * S_after(q)``: one numpy expression
over all positions and all tasks at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class World:
    """A task-allocation instance: who starts where, what is worth what.

    Attributes:
        agent_positions_m: (N_a, 2) start positions.
        agent_speeds_mps: (N_a,) speeds.
        task_positions_m: (N_t, 2) task positions.
        task_values: (N_t,) reward c_j of each task.
        task_durations_s: (N_t,) time spent at each task.
        discount_per_s: the reward's discount rate (1/s).
        agent_available_s: (N_a,) the earliest time each agent can start (None: 0).
        compatible: (N_a, N_t) may agent i serve task j (None: every agent every task).
        task_windows_s: (N_t, 2) when each task's service may start (None: no windows).
    """

    agent_positions_m: np.ndarray
    agent_speeds_mps: np.ndarray
    task_positions_m: np.ndarray
    task_values: np.ndarray
    task_durations_s: np.ndarray
    discount_per_s: float
    agent_available_s: np.ndarray | None = None
    compatible: np.ndarray | None = None
    task_windows_s: np.ndarray | None = None

    @property
    def n_agents(self) -> int:
        """N_a."""
        return int(self.agent_positions_m.shape[0])

    @property
    def n_tasks(self) -> int:
        """N_t."""
        return int(self.task_positions_m.shape[0])


#: Cells of one batched gains grid (`TimeDiscountedReward.best_additions`): 2 MiB of
#: float64, so that its temporaries stay in cache.
GRID_CELLS = 1 << 18

#: Tasks per agent whose gains `TimeDiscountedReward.best_additions` computes first: those
#: of the largest bounds (`edcbba.core.gains_kernel.screen`).
FIRST_TASKS = 4


class TimeDiscountedReward:
    """The default score of DESIGN.md, with distances precomputed once per world."""

    def __init__(self, world: World) -> None:
        self.world = world
        tasks = world.task_positions_m
        self._agent_task_m = np.linalg.norm(
            world.agent_positions_m[:, None, :] - tasks[None, :, :], axis=-1
        )
        self._task_task_m = np.linalg.norm(tasks[:, None, :] - tasks[None, :, :], axis=-1)
        self._values = np.asarray(world.task_values, dtype=np.float64)
        self._durations = np.asarray(world.task_durations_s, dtype=np.float64)
        self._discount = float(world.discount_per_s)
        available = world.agent_available_s
        self._available = np.zeros(world.n_agents) if available is None else available
        self._available_s = np.asarray(self._available, dtype=np.float64)
        self._compatible = world.compatible
        self._bounds: np.ndarray | None = None  # `reach_bounds`, filled per agent
        # `_alone_gains`, filled per agent.
        self._alone = (np.zeros(self._agent_task_m.shape), np.zeros(world.n_agents, bool))

    def arrival_times_s(self, agent: int, path: Sequence[int]) -> np.ndarray:
        """Arrival time at each task of ``path``, in path order."""
        speed = float(self.world.agent_speeds_mps[agent])
        times = np.empty(len(path))
        clock = float(self._available[agent])
        previous = None
        for k, task in enumerate(path):
            leg = (
                self._agent_task_m[agent, task]
                if previous is None
                else self._task_task_m[previous, task]
            )
            clock += leg / speed
            times[k] = clock
            clock += self._durations[task]
            previous = task
        return times

    def path_score(self, agent: int, path: Sequence[int]) -> float:
        """S_i(p): the sum of discounted rewards along the path."""
        if not path:
            return 0.0
        times = self.arrival_times_s(agent, path)
        return float(np.sum(self._values[list(path)] * np.exp(-self._discount * times)))

    def path_length_m(self, agent: int, path: Sequence[int]) -> float:
        """Distance travelled from the start through every task of ``path``."""
        if not path:
            return 0.0
        legs = [self._agent_task_m[agent, path[0]]]
        legs.extend(self._task_task_m[a, b] for a, b in zip(path[:-1], path[1:], strict=True))
        return float(sum(legs))

    def batches_bundles(self) -> bool:
        """`best_additions` reproduces `marginal_gains` for this class (not a subclass)."""
        return type(self) is TimeDiscountedReward

    def marginal_gains(self, agent: int, path: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """Bid of ``agent`` on every task given its path (Eq. 5), and where it would go.

        Returns:
            ``(gains, positions)``: arrays of length N_t. ``positions[j]`` is the best
            insertion index into ``path`` (the first one on ties). Tasks already on the
            path get gain 0.
        """
        gains, positions = self._gains(agent, path)
        if self._compatible is not None:
            gains = np.where(self._compatible[agent], gains, 0.0)
        return gains, positions

    def planned_starts_s(self, agent: int, path: Sequence[int]) -> np.ndarray:
        """When each task of ``path`` would start: its arrival time."""
        return self.arrival_times_s(agent, path)

    def reach_bounds(self, agents: np.ndarray) -> np.ndarray:
        """(A, N_t): no gain of these agents on a task exceeds this, whatever the path.

        A task inserted anywhere is reached no sooner than straight from the agent's
        start (the triangle inequality; durations and waits only add), and the detour
        it causes only lowers the later tasks' rewards, so its gain is at most
        ``c_t exp(-discount (available + |a_i - x_t| / v_i))``: that value, raised by a
        margin far above rounding (1e-9 relative and absolute).
        """
        return self._reach_bounds_of(agents)[agents]

    def _alone_gains(self, agents: np.ndarray) -> np.ndarray:
        """(N_a, N_t) `marginal_gains` on an empty path, filled in for these agents' rows.

        The paper's expression for an empty path, as `_gains` has it; it depends on the
        agent only, so each row is computed once.
        """
        cache, filled = self._alone
        missing = [i for i in np.unique(agents).tolist() if not filled[i]]
        for i in missing:
            cache[i] = self.marginal_gains(i, ())[0]
            filled[i] = True
        return cache

    def _reach_bounds_of(self, agents: np.ndarray) -> np.ndarray:
        """(N_a, N_t) `reach_bounds`, filled in at least for these agents' rows."""
        cache = self._bounds
        if cache is None:
            cache = self._bounds = np.full(self._agent_task_m.shape, np.nan)
        rows = np.unique(agents)
        missing = rows[np.isnan(cache[rows, 0])]
        if missing.size:
            speed = self.world.agent_speeds_mps[missing][:, None]
            reach_s = self._available[missing][:, None] + self._agent_task_m[missing] / speed
            cache[missing] = self._values * np.exp(-self._discount * reach_s) * (1 + 1e-9) + 1e-9
        return cache

    def best_additions(
        self,
        agents: Sequence[int],
        paths: Sequence[Sequence[int]],
        bids: np.ndarray,
        winners: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The task each agent's bundle takes next by `edcbba.core.bundle.build_bundle`'s rule.

        Agent ``agents[a]`` has path ``paths[a]`` (its bundle's tasks) and views
        ``bids[agents[a]]``, ``winners[agents[a]]``. Its gains are `marginal_gains`',
        bit for bit, computed only for the tasks whose `reach_bounds` reaches its bid
        (no other can beat it), the choice made in the same compiled loop
        (`edcbba.core.gains_kernel.best_additions`). Of those, the `FIRST_TASKS` of the
        largest bounds on their gain come first (`edcbba.core.gains_kernel.screen`, no
        exponential computed), then only the tasks whose bound reaches the best gain
        found: every other gain is smaller, so the choice is the one over every task.

        Returns:
            Per agent: the task (-1: none beats its view with a positive gain), its
            gain, and its insertion index into the path.
        """
        # Imported here: numba's import is heavy, and edcbba.core stays numpy only until
        # a batch is built.
        from edcbba.core import gains_kernel, threads  # noqa: PLC0415
        from edcbba.core.state import NO_WINNER  # noqa: PLC0415

        n_rows, n_tasks = len(agents), self._values.shape[0]
        task = np.full(n_rows, -1, dtype=np.int64)
        gain = np.zeros(n_rows)
        position = np.zeros(n_rows, dtype=np.int64)
        index = np.asarray(agents, dtype=np.int64)
        empty = [a for a, path in enumerate(paths) if not path]
        if empty:
            task[empty], gain[empty] = gains_kernel.best_of_rows(
                self._alone_gains(index[empty]), index[empty], bids, winners, NO_WINNER
            )
        rows = [a for a, path in enumerate(paths) if path]
        if not rows:
            return task, gain, position
        bounds = self._reach_bounds_of(index[rows])
        compatible = self._compatible
        check = compatible is not None
        if compatible is None:
            compatible = np.ones((1, 1), dtype=bool)
        longest = max(len(paths[a]) for a in rows)
        lam = self._discount

        def choose(part: list[int]) -> None:
            """The choice of rows ``part``, written into their slots."""
            lengths = np.array([len(paths[a]) for a in part], dtype=np.int64)
            path_idx = np.zeros((len(part), int(lengths.max())), dtype=np.int64)
            for n, a in enumerate(part):
                path_idx[n, : lengths[n]] = paths[a]
            who = index[part]
            speeds = self.world.agent_speeds_mps[who].astype(np.float64)
            times = gains_kernel.arrival_times(
                who, path_idx, lengths, speeds, self._available_s, self._durations,
                self._agent_task_m, self._task_task_m,
            )  # fmt: skip
            columns, column_start = gains_kernel.candidates(
                who, path_idx, lengths, bids, bounds, compatible, check
            )
            real = np.arange(path_idx.shape[1])[None, :] < lengths[:, None]
            rewards = np.where(real, self._values[path_idx] * np.exp(-lam * times), 0.0)
            # Padding at the end of the path: zeros that the reversed cumulative sum passes.
            after = np.ascontiguousarray(np.cumsum(rewards[:, ::-1], axis=1)[:, ::-1])
            grid = (who, path_idx, lengths, times, speeds, self._available_s, self._durations,
                    self._agent_task_m, self._task_task_m, lam)  # fmt: skip
            task[part], gain[part], position[part] = self._screened_choice(
                grid, after, columns, column_start, bids, winners, bounds
            )

        # In chunks whose grids stay in cache, at least one a thread; each writes only
        # its own rows' slots.
        count = threads.threads_for(len(rows) * n_tasks)
        chunk = max(1, min(GRID_CELLS // ((longest + 1) * n_tasks), -(-len(rows) // count)))
        threads.map_parts(choose, [rows[s : s + chunk] for s in range(0, len(rows), chunk)], count)
        return task, gain, position

    def _screened_choice(self, grid, after, columns, column_start, bids, winners, bounds):
        """`_choice` over every candidate, computing the gains of few.

        The `FIRST_TASKS` of the largest bounds first (`gains_kernel.screen`); then only
        the tasks whose bound reaches the best gain they gave: every other has a
        smaller gain, so cannot be chosen.
        """
        from edcbba.core import gains_kernel  # noqa: PLC0415

        first, first_start, rest, rest_start, rest_bound = gains_kernel.screen(
            *grid, columns, column_start, self._values, bids, after, bounds, FIRST_TASKS
        )
        chosen = self._choice(grid, after, first, first_start, bids, winners)
        more, more_start = gains_kernel.reaching(rest, rest_start, rest_bound, *chosen[:2])
        if more.size:
            chosen = _better(chosen, self._choice(grid, after, more, more_start, bids, winners))
        return chosen

    def _choice(self, grid, after, columns, column_start, bids, winners):
        """`gains_kernel.best_additions` over these tasks of each row: (task, gain, stop)."""
        from edcbba.core import gains_kernel  # noqa: PLC0415
        from edcbba.core.state import NO_WINNER  # noqa: PLC0415

        own, later, own_at, later_at = gains_kernel.exponents(*grid, columns, column_start)
        who, path_idx, lengths = grid[:3]
        return gains_kernel.best_additions(
            np.exp(own), np.expm1(later), own_at, later_at, after, self._values, path_idx,
            lengths, columns, column_start, who, bids, winners, NO_WINNER,
        )  # fmt: skip

    def _gains(self, agent: int, path: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        speed = float(self.world.agent_speeds_mps[agent])
        lam = self._discount
        n = len(path)
        start = float(self._available[agent])
        if n == 0:
            if start == 0.0:  # the expression of the paper's runs, bit for bit
                gains = self._values * np.exp(-lam * self._agent_task_m[agent] / speed)
            else:
                gains = self._values * np.exp(-lam * (start + self._agent_task_m[agent] / speed))
            return gains, np.zeros(gains.shape[0], dtype=np.int64)

        path_idx = np.asarray(path, dtype=np.intp)
        times = self.arrival_times_s(agent, path)
        rewards = self._values[path_idx] * np.exp(-lam * times)
        # after[q] = score of the tasks that come after insertion point q.
        after = np.cumsum(rewards[::-1])[::-1]
        # Row q: distance from the q-th stop (the start, then each task of the path) to
        # every task. Inserting after stop q, the task's own leg leaves from there, and
        # (for q < n) the next leg goes from it to path[q], whose distances are row q+1.
        from_stop_m = np.empty((n + 1, self._values.shape[0]))
        from_stop_m[0] = self._agent_task_m[agent]
        from_stop_m[1:] = self._task_task_m[path_idx]
        depart_s = np.empty(n + 1)
        depart_s[0] = start
        depart_s[1:] = times + self._durations[path_idx]
        gains = self._values * np.exp(-lam * (depart_s[:, None] + from_stop_m / speed))
        old_leg_m = from_stop_m[np.arange(n), path_idx]
        delta_s = (from_stop_m[:n] + from_stop_m[1:] - old_leg_m[:, None]) / speed
        delta_s += self._durations
        gains[:n] += np.expm1(-lam * delta_s) * after[:, None]
        positions = np.argmax(gains, axis=0)
        best = gains[positions, np.arange(gains.shape[1])]
        best[list(path)] = 0.0
        return best, positions


def _better(a, b):
    """Per row, the better of two (task, gain, stop) choices over disjoint tasks.

    The greater gain, the lower task on ties (-1: none): one choice over both.
    """
    task_a, gain_a, _ = a
    task_b, gain_b, _ = b
    tie = (gain_b == gain_a) & (task_b < task_a)
    take_b = (task_b >= 0) & ((task_a < 0) | (gain_b > gain_a) | tie)
    return tuple(np.where(take_b, y, x) for x, y in zip(a, b, strict=True))
