"""The score with time windows, as MIT-ACL's CBBA defines it (and its Python port).

Task j has a window ``[w_j, e_j]`` in which its service must start, a duration ``d_j``
and a value ``c_j``; agent i has a speed ``v_i``, a start position and an availability
``a_i``. Each task on an agent's path has a planned start time, fixed when the task was
inserted. Inserting task j after stop q (the agent's start, or the q-th task of the
path) of a path whose next task is k (planned start ``t_k``):

    min_start = max(w_j, a_i + |x_i - x_j| / v_i)                  (q = 0)
              = max(w_j, t_prev + d_prev + |x_prev - x_j| / v_i)    (q > 0)
    max_start = min(e_j, t_k - d_j - |x_j - x_k| / v_i)             (e_j if j goes last)

The position is feasible if ``min_start <= max_start`` (the later tasks keep their
planned starts: a start is a promise), and there the bid is the task's own reward
``c_j exp(-discount (min_start - w_j))``. The agent bids its best feasible position's
reward (the first position on ties), nothing where none is feasible or where it may not
serve the task, and the task is planned at that position's ``min_start``.

The planned starts stay as they were when a task leaves the path (MIT-ACL keeps them
too); `inserted` records a new one. Without windows the project's default score
(`edcbba.core.score`) is used instead.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from edcbba.core.score import GRID_CELLS, TimeDiscountedReward, World

__all__ = ["TimeWindowReward"]


class TimeWindowReward(TimeDiscountedReward):
    """MIT-ACL's windowed score for a world with ``task_windows_s``.

    The distances, values, durations, availability and compatibility are the default
    score's (`TimeDiscountedReward`); the bids, the path score and the planned starts
    are this module's.
    """

    def __init__(self, world: World) -> None:
        assert world.task_windows_s is not None
        super().__init__(world)
        self._open = world.task_windows_s[:, 0].astype(np.float64)
        self._close = world.task_windows_s[:, 1].astype(np.float64)
        # Planned start of each task on each agent's path, and the last bids' starts.
        self._planned: list[dict[int, float]] = [{} for _ in range(world.n_agents)]
        self._last_start = np.zeros((world.n_agents, world.n_tasks))

    def planned_starts_s(self, agent: int, path: Sequence[int]) -> np.ndarray:
        """The planned start of each task of ``path``."""
        planned = self._planned[agent]
        return np.array([planned[task] for task in path], dtype=np.float64)

    def reward(self, task: int, start_s: float) -> float:
        """The reward of starting ``task`` at ``start_s``."""
        return float(self._values[task] * np.exp(-self._discount * (start_s - self._open[task])))

    def path_score(self, agent: int, path: Sequence[int]) -> float:
        """The sum of the path's rewards at their planned starts."""
        return float(sum(self.reward(t, s) for t, s in zip(path, self.planned_starts_s(agent, path),
                                                           strict=True)))  # fmt: skip

    def inserted(self, agent: int, task: int) -> None:
        """``task`` joined the agent's path where its last bid put it: record its start."""
        self._planned[agent][task] = float(self._last_start[agent, task])

    def batches_bundles(self) -> bool:
        """`best_additions` reproduces `marginal_gains` for this class (not a subclass)."""
        return type(self) is TimeWindowReward

    def best_additions(
        self,
        agents: Sequence[int],
        paths: Sequence[Sequence[int]],
        bids: np.ndarray,
        winners: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The task each agent's bundle takes next by `edcbba.core.bundle.build_bundle`'s rule.

        Agent ``agents[a]`` has path ``paths[a]`` and views ``bids[agents[a]]``,
        ``winners[agents[a]]``. Its bids are `marginal_gains`', bit for bit
        (`edcbba.core.window_kernel`), and the chosen task's start is kept for
        `inserted`, as `marginal_gains` keeps it.

        Returns:
            Per agent: the task (-1: none beats its view with a positive bid), its bid,
            and its insertion index into the path.
        """
        # Imported here: numba's import is heavy (as in the default score).
        from edcbba.core import threads, window_kernel  # noqa: PLC0415
        from edcbba.core.state import NO_WINNER  # noqa: PLC0415

        n_rows, n_tasks = len(agents), self._values.shape[0]
        task = np.full(n_rows, -1, dtype=np.int64)
        gain = np.zeros(n_rows)
        position = np.zeros(n_rows, dtype=np.int64)
        index = np.asarray(agents, dtype=np.int64)
        compatible = self._compatible
        check = compatible is not None
        if compatible is None:
            compatible = np.ones((1, 1), dtype=bool)
        longest = max(len(path) for path in paths)

        def choose(part: list[int]) -> None:
            """The choice of rows ``part``, written into their slots."""
            lengths = np.array([len(paths[a]) for a in part], dtype=np.int64)
            width = max(1, int(lengths.max()))
            path_idx = np.zeros((len(part), width), dtype=np.int64)
            starts = np.zeros((len(part), width))
            for n, a in enumerate(part):
                planned = self._planned[agents[a]]
                path_idx[n, : lengths[n]] = paths[a]
                starts[n, : lengths[n]] = [planned[t] for t in paths[a]]
            who = index[part]
            speeds = self.world.agent_speeds_mps[who].astype(np.float64)
            exponent, begin, feasible, columns, column_start, stop_start = (
                window_kernel.window_exponents(
                    who, path_idx, lengths, starts, speeds, self._available_s,
                    self._durations, self._agent_task_m, self._task_task_m, self._open,
                    self._close, self._values, self._discount, bids, compatible, check,
                )
            )  # fmt: skip
            chosen, bid, at, start = window_kernel.window_choice(
                np.exp(exponent), begin, feasible, columns, column_start, stop_start,
                lengths, self._values, who, bids, winners, NO_WINNER,
            )  # fmt: skip
            task[part], gain[part], position[part] = chosen, bid, at
            for n in np.flatnonzero(chosen >= 0).tolist():
                self._last_start[who[n], chosen[n]] = start[n]

        count = threads.threads_for(n_rows * n_tasks)
        rows = list(range(n_rows))
        chunk = max(1, min(GRID_CELLS // ((longest + 1) * n_tasks), -(-n_rows // count)))
        threads.map_parts(choose, [rows[s : s + chunk] for s in range(0, n_rows, chunk)], count)
        return task, gain, position

    def marginal_gains(self, agent: int, path: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """Bid of ``agent`` on every task given its path, and where it would go.

        Returns:
            ``(gains, positions)``: the best feasible position's reward (0 where none is
            feasible, for tasks on the path and tasks it may not serve) and that position.
        """
        speed = float(self.world.agent_speeds_mps[agent])
        n = len(path)
        starts = self.planned_starts_s(agent, path) if n else np.zeros(0)
        n_tasks = self._values.shape[0]
        best = np.zeros(n_tasks)
        where = np.zeros(n_tasks, dtype=np.int64)
        best_start = np.zeros(n_tasks)
        for q in range(n + 1):
            if q == 0:
                ready = self._available[agent] + self._agent_task_m[agent] / speed
            else:
                prev = path[q - 1]
                ready = starts[q - 1] + self._durations[prev] + self._task_task_m[prev] / speed
            min_start = np.maximum(self._open, ready)
            if q < n:
                nxt = path[q]
                latest = starts[q] - self._durations - self._task_task_m[:, nxt] / speed
                max_start = np.minimum(self._close, latest)
            else:
                max_start = self._close
            score = self._values * np.exp(-self._discount * (min_start - self._open))
            better = (min_start <= max_start) & (score > best)
            best = np.where(better, score, best)
            where = np.where(better, q, where)
            best_start = np.where(better, min_start, best_start)
        if n:
            best[list(path)] = 0.0
        if self._compatible is not None:
            best = np.where(self._compatible[agent], best, 0.0)
        self._last_start[agent] = best_start
        return best, where
