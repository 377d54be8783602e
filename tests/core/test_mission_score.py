"""The mission score: bids from a moving origin, with windows, against a brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edcbba.core.mission_score import WindowedReward
from edcbba.core.score import TimeDiscountedReward, World


def _instance(seed, windows=True, n_agents=3, n_tasks=9):
    rng = np.random.default_rng(seed)
    tasks = rng.uniform(0, 100, (n_tasks, 2))
    values = rng.uniform(50, 150, n_tasks)
    durations = rng.uniform(0, 8, n_tasks)
    arrival = rng.uniform(0, 20, n_tasks) if windows else np.zeros(n_tasks)
    earliest = arrival + (rng.uniform(0, 30, n_tasks) if windows else 0.0)
    deadline = earliest + rng.uniform(5, 60, n_tasks) if windows else np.full(n_tasks, np.inf)
    speeds = rng.uniform(1, 4, n_agents)
    score = WindowedReward(tasks, values, durations, earliest, earliest, deadline, speeds, 0.03)
    for i in range(n_agents):
        score.set_origin(i, rng.uniform(0, 100, 2), float(rng.uniform(0, 10)))
    return score, (tasks, values, durations, earliest, deadline, speeds)


def _brute_path_score(score, data, agent, path):
    """Plain Python: the path's reward, or None if some start is past its deadline."""
    tasks, values, durations, earliest, deadline, speeds = data
    clock = score.origin_s[agent]
    here = score.origin_m[agent]
    total = 0.0
    for j in path:
        clock += math.dist(here, tasks[j]) / speeds[agent]
        clock = max(clock, earliest[j])
        if clock > deadline[j]:
            return None
        total += values[j] * math.exp(-0.03 * (clock - earliest[j]))
        clock += durations[j]
        here = tasks[j]
    return total


@pytest.mark.parametrize("seed", range(12))
def test_bids_are_the_best_feasible_marginal_gain_by_brute_force(seed):
    score, data = _instance(seed)
    n_tasks = data[0].shape[0]
    rng = np.random.default_rng(100 + seed)
    for agent in range(3):
        for length in range(4):
            path = [int(j) for j in rng.permutation(n_tasks)[:length]]
            base = _brute_path_score(score, data, agent, path)
            if base is None:
                continue
            gains, positions = score.marginal_gains(agent, path)
            for j in range(n_tasks):
                if j in path:
                    assert gains[j] == 0.0
                    continue
                options = [
                    _brute_path_score(score, data, agent, path[:q] + [j] + path[q:])
                    for q in range(len(path) + 1)
                ]
                feasible = [(s - base, q) for q, s in enumerate(options) if s is not None]
                if not feasible:
                    assert gains[j] == 0.0
                    continue
                best = max(g for g, _ in feasible)
                assert gains[j] == pytest.approx(best, rel=1e-9, abs=1e-9)
                q = int(positions[j])
                assert options[q] is not None and options[q] - base == pytest.approx(best)


def test_without_windows_from_the_start_it_is_the_allocation_score():
    rng = np.random.default_rng(4)
    world = World(rng.uniform(0, 100, (4, 2)), rng.uniform(1, 3, 4), rng.uniform(0, 100, (12, 2)),
                  rng.uniform(50, 150, 12), rng.uniform(0, 5, 12), 0.02)  # fmt: skip
    plain = TimeDiscountedReward(world)
    n = world.n_tasks
    windowed = WindowedReward(world.task_positions_m, world.task_values, world.task_durations_s,
                              np.zeros(n), np.zeros(n), np.full(n, np.inf),
                              world.agent_speeds_mps, 0.02)  # fmt: skip
    for i in range(4):
        windowed.set_origin(i, world.agent_positions_m[i], 0.0)
    for path in ([], [3], [3, 7], [5, 1, 9]):
        a, _ = plain.marginal_gains(1, path)
        b, _ = windowed.marginal_gains(1, path)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        assert windowed.path_score(1, path) == pytest.approx(plain.path_score(1, path), rel=1e-12)


def test_unavailable_tasks_and_closed_windows_get_no_bid():
    score, data = _instance(3)
    score.available[[0, 4]] = False
    gains, _ = score.marginal_gains(0, [])
    assert gains[0] == 0.0 and gains[4] == 0.0
    # A task whose deadline is before the agent can get there.
    score.set_origin(0, data[0][2], data[4][2] + 1.0)
    gains, _ = score.marginal_gains(0, [])
    assert gains[2] == 0.0


def test_the_default_score_honours_availability_and_compatibility():
    rng = np.random.default_rng(7)
    base = World(rng.uniform(0, 100, (3, 2)), np.array([1.0, 2.0, 3.0]),
                 rng.uniform(0, 100, (6, 2)), np.full(6, 100.0), np.zeros(6), 0.02)  # fmt: skip
    plain = TimeDiscountedReward(base)
    compatible = np.ones((3, 6), dtype=bool)
    compatible[1, [0, 3]] = False
    import dataclasses

    later = dataclasses.replace(base, agent_available_s=np.array([0.0, 5.0, 0.0]),
                                compatible=compatible)  # fmt: skip
    shifted = TimeDiscountedReward(later)
    # Availability delays every arrival by the same 5 s, so every bid by exp(-0.02 * 5).
    a, _ = plain.marginal_gains(1, [2])
    b, _ = shifted.marginal_gains(1, [2])
    keep = compatible[1] & (a > 0)
    np.testing.assert_allclose(b[keep], a[keep] * np.exp(-0.02 * 5.0), rtol=1e-12)
    assert b[0] == 0.0 and b[3] == 0.0  # it may not serve them
    np.testing.assert_allclose(shifted.planned_starts_s(1, [2, 4]),
                               plain.arrival_times_s(1, [2, 4]) + 5.0)  # fmt: skip
    # Agent 0, available at 0 and compatible with all, bids exactly as before.
    np.testing.assert_array_equal(
        shifted.marginal_gains(0, [1])[0], plain.marginal_gains(0, [1])[0]
    )


def test_the_windowed_score_inserts_in_a_gap_and_keeps_later_starts():
    from edcbba.core.window_score import TimeWindowReward

    world = World(
        agent_positions_m=np.array([[0.0, 0.0]]),
        agent_speeds_mps=np.array([1.0]),
        task_positions_m=np.array([[10.0, 0.0], [20.0, 0.0], [15.0, 0.0]]),
        task_values=np.array([100.0, 100.0, 100.0]),
        task_durations_s=np.array([2.0, 2.0, 2.0]),
        discount_per_s=0.1,
        task_windows_s=np.array([[0.0, 100.0], [50.0, 60.0], [0.0, 100.0]]),
    )
    score = TimeWindowReward(world)
    gains, where = score.marginal_gains(0, [])
    assert gains[0] == pytest.approx(100 * math.exp(-0.1 * 10))  # starts at 10
    assert gains[1] == pytest.approx(100.0)  # arrives at 20, waits for its window at 50
    # Task 1 planned at 50; task 2 fits between: leave at 0, start at 15, done at 17,
    # 5 m to task 1 by 22 <= 50: its own reward only, task 1 keeps its start.
    score.marginal_gains(0, [])
    score.inserted(0, 1)
    gains, where = score.marginal_gains(0, [1])
    assert gains[2] == pytest.approx(100 * math.exp(-0.1 * 15)) and where[2] == 0
    score.inserted(0, 2)
    np.testing.assert_allclose(score.planned_starts_s(0, [2, 1]), [15.0, 50.0])
    # A task far away would make task 1 late if done first: it can only go after it.
    import dataclasses

    far = dataclasses.replace(
        world,
        task_positions_m=np.array([[10.0, 0.0], [20.0, 0.0], [60.0, 0.0]]),
    )
    score = TimeWindowReward(far)
    score.marginal_gains(0, [])
    score.inserted(0, 1)
    gains, where = score.marginal_gains(0, [1])
    # First: ready at 60 + 2 + 40 m back = 102 > 50. After task 1: 52 + 40 = 92.
    assert where[2] == 1 and gains[2] == pytest.approx(100 * math.exp(-0.1 * 92))
