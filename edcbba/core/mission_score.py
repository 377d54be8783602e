"""The score of mission mode: bids from where an agent is now, with task time windows.

In a mission an agent plans from its origin: where it is at the planning instant
(``origin_m``, ``origin_s``), or the task it serves and the time that service ends. A
task j has a window ``[earliest_s[j], deadline_s[j]]`` of absolute times in which its
service may start, and a reference time ``reference_s[j]`` (its arrival, or the opening
of its window if later) from which its reward is discounted. For a path (j_1..j_n):

    arrive_1 = origin_s + |origin - x_j1| / v,   start_k = max(arrive_k, earliest_k),
    arrive_k = start_{k-1} + d_{j_{k-1}} + |x_{j_{k-1}} - x_jk| / v,
    S(p) = sum_k c_jk exp(-discount (start_k - reference_jk)),

and a path in which some start_k > deadline_k is infeasible. The bid on a task is the
best marginal gain over insertion positions (Eq. 5 of the ED-CBBA paper), with windows
as MIT-ACL's CBBA scores them: waiting for a window can absorb a detour, so the later
tasks' new start times are propagated one by one instead of by one common delay. A task
that is not available (not arrived yet, or its window closed) gets no bid.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["WindowedReward"]


class WindowedReward:
    """Time-discounted reward with windows, from a per-agent origin that moves.

    Args:
        task_positions_m: (N_t, 2).
        task_values: (N_t,) c_j.
        task_durations_s: (N_t,) service times.
        reference_s: (N_t,) the time each task's discount starts from.
        earliest_s: (N_t,) the earliest start of each task's service.
        deadline_s: (N_t,) the latest start (``inf``: none).
        agent_speeds_mps: (N_a,) speeds.
        discount_per_s: the reward's discount rate.

    Attributes:
        origin_m: (N_a, 2) where each agent plans from.
        origin_s: (N_a,) when it is free to start from there.
        available: (N_t,) tasks that may be bid on.
    """

    def __init__(
        self,
        task_positions_m: np.ndarray,
        task_values: np.ndarray,
        task_durations_s: np.ndarray,
        reference_s: np.ndarray,
        earliest_s: np.ndarray,
        deadline_s: np.ndarray,
        agent_speeds_mps: np.ndarray,
        discount_per_s: float,
    ) -> None:
        tasks = np.asarray(task_positions_m, dtype=np.float64)
        self._tasks = tasks
        self._task_task_m = np.linalg.norm(tasks[:, None, :] - tasks[None, :, :], axis=-1)
        self._values = np.asarray(task_values, dtype=np.float64)
        self._durations = np.asarray(task_durations_s, dtype=np.float64)
        self._reference = np.asarray(reference_s, dtype=np.float64)
        self._earliest = np.asarray(earliest_s, dtype=np.float64)
        self._deadline = np.asarray(deadline_s, dtype=np.float64)
        self._speeds = np.asarray(agent_speeds_mps, dtype=np.float64)
        self._discount = float(discount_per_s)
        n_agents = self._speeds.shape[0]
        self.origin_m = np.zeros((n_agents, 2))
        self.origin_s = np.zeros(n_agents)
        self.available = np.ones(tasks.shape[0], dtype=bool)

    def set_origin(self, agent: int, position_m: np.ndarray, time_s: float) -> None:
        """Agent ``agent`` plans from ``position_m``, free from ``time_s``."""
        self.origin_m[agent] = position_m
        self.origin_s[agent] = time_s

    def _from_origin_m(self, agent: int) -> np.ndarray:
        delta = self._tasks - self.origin_m[agent]
        return np.sqrt(delta[:, 0] * delta[:, 0] + delta[:, 1] * delta[:, 1])

    def start_times_s(self, agent: int, path: Sequence[int]) -> np.ndarray:
        """When service of each task of ``path`` starts, in path order."""
        speed = self._speeds[agent]
        clock = self.origin_s[agent]
        starts = np.empty(len(path))
        previous = None
        origin = self._from_origin_m(agent) if path else None
        for k, task in enumerate(path):
            leg = origin[task] if previous is None else self._task_task_m[previous, task]
            clock = max(clock + leg / speed, self._earliest[task])
            starts[k] = clock
            clock += self._durations[task]
            previous = task
        return starts

    def planned_starts_s(self, agent: int, path: Sequence[int]) -> np.ndarray:
        """When each task of ``path`` would start, planned from the agent's origin."""
        return self.start_times_s(agent, path)

    def rewards(self, tasks: Sequence[int] | np.ndarray, starts_s: np.ndarray) -> np.ndarray:
        """The discounted reward of each task started at its time (0 past its deadline)."""
        idx = np.asarray(tasks, dtype=np.intp)
        value = self._values[idx] * np.exp(-self._discount * (starts_s - self._reference[idx]))
        return np.where(starts_s <= self._deadline[idx], value, 0.0)

    def path_score(self, agent: int, path: Sequence[int]) -> float:
        """S_i(p) from the agent's origin."""
        if not path:
            return 0.0
        return float(np.sum(self.rewards(path, self.start_times_s(agent, path))))

    def marginal_gains(self, agent: int, path: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """Bid of ``agent`` on every task given its path, and where it would go.

        Returns:
            ``(gains, positions)``, arrays of length N_t: the best marginal gain over
            the feasible insertion positions (first on ties), 0 where no position is
            feasible, for tasks on the path and for tasks not available.
        """
        speed = self._speeds[agent]
        lam = self._discount
        n_tasks = self._values.shape[0]
        n = len(path)
        path_idx = np.asarray(path, dtype=np.intp)
        starts = self.start_times_s(agent, path)
        old = self.rewards(path_idx, starts) if n else np.zeros(0)
        from_origin = self._from_origin_m(agent)
        gains = np.full((n + 1, n_tasks), -np.inf)
        for q in range(n + 1):
            # Leave stop q (the origin, or the q-th task of the path once served).
            if q == 0:
                depart, legs = self.origin_s[agent], from_origin
            else:
                prev = path_idx[q - 1]
                depart, legs = starts[q - 1] + self._durations[prev], self._task_task_m[prev]
            start_j = np.maximum(depart + legs / speed, self._earliest)
            feasible = start_j <= self._deadline
            gain = self._values * np.exp(-lam * (start_j - self._reference))
            clock = start_j + self._durations
            for k in range(q, n):
                task = path_idx[k]
                # The candidate's leg to the first later task; after it the path's own.
                if k == q:
                    leg = self._task_task_m[:, task]
                else:
                    leg = self._task_task_m[path_idx[k - 1], task]
                clock = np.maximum(clock + leg / speed, self._earliest[task])
                feasible &= clock <= self._deadline[task]
                gain += self._values[task] * np.exp(-lam * (clock - self._reference[task]))
                gain -= old[k]
                clock = clock + self._durations[task]
            gains[q] = np.where(feasible, gain, -np.inf)
        positions = np.argmax(gains, axis=0)
        best = gains[positions, np.arange(n_tasks)]
        best = np.where(np.isfinite(best) & self.available, best, 0.0)
        if n:
            best[path_idx] = 0.0
        return best, positions
