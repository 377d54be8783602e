"""Bundles built for many agents at once are bit for bit the one-by-one ones.

`TimeDiscountedReward.best_additions` computes several agents' gains (only those that
can beat their views) and their next task, `TimeWindowReward.best_additions` their
windowed bids and the start of the task taken; `build_bundles` builds the team's dirty
agents side by side with either. Both must give exactly the values (not merely close ones)
of `marginal_gains` and `build_bundle`, since every run's results depend on them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edcbba.core import gains_kernel
from edcbba.core import score as score_module
from edcbba.core.bundle import build_bundle, build_bundles
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import NO_WINNER, TeamState
from edcbba.core.window_score import TimeWindowReward
from tests.conftest import make_world


def _world(rng, n_agents, n_tasks, varied, twins=False):
    """A random world; with ``twins`` tasks come in pairs at one place and of one value,
    so that two tasks' gains are exactly equal."""
    tasks = rng.uniform(0, 100, (n_tasks, 2))
    if twins:
        tasks[1::2] = tasks[: n_tasks // 2 * 2 : 2]
    world = make_world(rng.uniform(0, 100, (n_agents, 2)), tasks,
                       duration=3.0 if varied else 0.0, discount=0.02)  # fmt: skip
    if varied:
        values = rng.choice([50.0, 100.0, 150.0], n_tasks)
        if twins:
            values[1::2] = values[: n_tasks // 2 * 2 : 2]
        world = dataclasses.replace(
            world,
            agent_speeds_mps=rng.uniform(0.5, 3.0, n_agents),
            task_values=values,
            agent_available_s=rng.choice([0.0, 5.0], n_agents),
            compatible=rng.uniform(size=(n_agents, n_tasks)) < 0.8,
        )
    return world


def _views(rng, score, n_agents, n_tasks):
    """Random views, a third of each agent's entries exactly its own first gains."""
    winners = rng.integers(-1, n_agents, size=(n_agents, n_tasks))
    bids = np.where(winners == NO_WINNER, 0.0, rng.choice([10.0, 40.0, 80.0], winners.shape))
    for i in range(n_agents):
        tied = rng.uniform(size=n_tasks) < 0.3
        bids[i, tied] = score.marginal_gains(i, [])[0][tied]
        winners[i, tied] = rng.integers(0, n_agents, size=int(tied.sum()))
    return bids, winners


def _rule_choice(score, i, path, bids, winners):
    """`build_bundle`'s choice for agent ``i`` on every task's `marginal_gains`: (task,
    gain, position), or None if nothing beats its view with a positive gain."""
    g, where = score.marginal_gains(i, path)
    y, z = bids[i], winners[i]
    beats = (g > y) | ((g == y) & (z != NO_WINNER) & (i < z))
    beats[path] = False
    j = int(np.argmax(np.where(beats, g, -np.inf)))
    return (j, g[j], where[j]) if beats[j] and g[j] > 0.0 else None


@pytest.mark.parametrize("first", [0, 1, 4])
@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(8))
def test_the_task_taken_next_is_build_bundles_choice_from_every_gain(
    seed, varied, first, monkeypatch
):
    """`best_additions` against `build_bundle`'s rule on every task's `marginal_gains`.

    With ``first`` 0 every candidate's gains are computed in the second pass; with 1
    the first pass often misses the choice, and the second must find it.
    """
    monkeypatch.setattr(score_module, "FIRST_TASKS", first)
    rng = np.random.default_rng(seed)
    n_agents, n_tasks = 9, 40
    world = _world(rng, n_agents, n_tasks, varied, twins=seed % 2 == 1)
    score = TimeDiscountedReward(world)
    bids, winners = _views(rng, score, n_agents, n_tasks)
    bids[0] = 1e9  # nothing beats this view
    agents = list(range(n_agents))
    paths = [[int(t) for t in rng.permutation(n_tasks)[: rng.integers(0, 6)]] for _ in agents]
    tasks, gains, positions = score.best_additions(agents, paths, bids, winners)
    for i, path in zip(agents, paths, strict=True):
        want = _rule_choice(score, i, path, bids, winners)
        if want is not None:
            assert (tasks[i], gains[i], positions[i]) == want
        else:
            assert tasks[i] == -1
    assert (tasks >= 0).any() and (tasks == -1).any()


@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_no_gain_exceeds_its_reach_bound(seed, varied):
    """A task whose bound is below the agent's bid cannot beat it: the pruning is exact."""
    rng = np.random.default_rng(200 + seed)
    world = _world(rng, 7, 30, varied)
    score = TimeDiscountedReward(world)
    bounds = score.reach_bounds(np.arange(7))
    for i in range(7):
        for _ in range(5):
            path = [int(t) for t in rng.permutation(30)[: rng.integers(0, 6)]]
            assert np.all(score.marginal_gains(i, path)[0] < bounds[i])


def _screened(score, agents, paths, bids, first_count):
    """`gains_kernel.screen` on these rows, set out as `best_additions` sets them out."""
    world = score.world
    lengths = np.array([len(p) for p in paths], dtype=np.int64)
    path_idx = np.zeros((len(paths), max(1, int(lengths.max()))), dtype=np.int64)
    for n, path in enumerate(paths):
        path_idx[n, : len(path)] = path
    who = np.asarray(agents, dtype=np.int64)
    speeds = world.agent_speeds_mps[who].astype(np.float64)
    available = (
        np.zeros(world.n_agents) if world.agent_available_s is None else world.agent_available_s
    )
    available = np.asarray(available, dtype=np.float64)
    durations = world.task_durations_s.astype(np.float64)
    agent_task_m = np.linalg.norm(
        world.agent_positions_m[:, None] - world.task_positions_m[None], axis=2
    )
    task_task_m = np.linalg.norm(
        world.task_positions_m[:, None] - world.task_positions_m[None], axis=2
    )
    times = gains_kernel.arrival_times(who, path_idx, lengths, speeds, available, durations,
                                       agent_task_m, task_task_m)  # fmt: skip
    lam = world.discount_per_s
    values = world.task_values.astype(np.float64)
    real = np.arange(path_idx.shape[1])[None, :] < lengths[:, None]
    rewards = np.where(real, values[path_idx] * np.exp(-lam * times), 0.0)
    after = np.ascontiguousarray(np.cumsum(rewards[:, ::-1], axis=1)[:, ::-1])
    reach = score.reach_bounds(np.arange(world.n_agents))
    compatible = np.ones((1, 1), dtype=bool)
    columns, column_start = gains_kernel.candidates(who, path_idx, lengths, bids, reach,
                                                    compatible, False)  # fmt: skip
    return gains_kernel.screen(who, path_idx, lengths, times, speeds, available, durations,
                               agent_task_m, task_task_m, lam, columns, column_start, values,
                               bids, after, reach, first_count), columns, column_start  # fmt: skip


@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_no_gain_exceeds_its_screen_bound(seed, varied):
    """The screen's bound on a task's gain, with no exponential computed, is never below
    the gain at any stop: the tasks it leaves out cannot be chosen."""
    rng = np.random.default_rng(300 + seed)
    n_agents, n_tasks = 7, 40
    world = _world(rng, n_agents, n_tasks, varied, twins=seed % 2 == 1)
    score = TimeDiscountedReward(world)
    agents = [i for i in range(n_agents) for _ in range(4)]
    paths = [[int(t) for t in rng.permutation(n_tasks)[: rng.integers(1, 6)]] for _ in agents]
    bids = np.zeros((n_agents, n_tasks))  # nothing dropped: every candidate has a bound
    (first, _, rest, rest_start, bound), columns, column_start = _screened(
        score, agents, paths, bids, 0
    )
    assert first.size == 0
    np.testing.assert_array_equal(rest, columns)
    np.testing.assert_array_equal(rest_start, column_start)
    for a, (i, path) in enumerate(zip(agents, paths, strict=True)):
        mine = slice(rest_start[a], rest_start[a + 1])
        gains = score.marginal_gains(i, path)[0][rest[mine]]
        assert np.all(gains <= bound[mine])
        assert np.all(np.isfinite(bound[mine]))
    # Tighter than the reach bound it starts from: it counts the detour's cost.
    reach = score.reach_bounds(np.arange(n_agents))
    rows = np.repeat(np.asarray(agents), np.diff(rest_start))
    assert np.median(bound / reach[rows, rest]) < 0.9


@pytest.mark.parametrize(("n_agents", "n_tasks", "k", "threads"),
                         [(8, 25, 4, 1), (30, 120, 5, 1), (30, 120, 5, 3)])  # fmt: skip
@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_bundles_built_together_equal_bundles_built_one_by_one(
    seed, varied, n_agents, n_tasks, k, threads, monkeypatch
):
    """Some views hold exactly an agent's own gains, so equal bids go to the lower index;
    twin tasks have equal gains, so the lower task goes first; with ``threads`` 3 the
    agents' gains are split over 3 threads."""
    from edcbba.core import threads as core_threads

    monkeypatch.setattr(core_threads, "THREADED_CELLS", 1 if threads > 1 else 1 << 60)
    monkeypatch.setattr(core_threads, "usable_cores", lambda: threads)
    rng = np.random.default_rng(100 + seed)
    world = _world(rng, n_agents, n_tasks, varied, twins=seed % 2 == 1)
    score = TimeDiscountedReward(world)

    def team_with_views():
        team = TeamState.initial(n_agents, n_tasks)
        r = np.random.default_rng(seed)
        team.winners[:] = r.integers(-1, n_agents, size=(n_agents, n_tasks))
        team.winning_bids[:] = np.where(team.winners == NO_WINNER, 0.0,
                                        r.choice([10.0, 40.0, 80.0], (n_agents, n_tasks)))  # fmt: skip
        for i in range(n_agents):  # ties: a view holding the agent's own first gains
            own = score.marginal_gains(i, [])[0]
            tied = r.uniform(size=n_tasks) < 0.3
            team.winning_bids[i, tied] = own[tied]
            team.winners[i, tied] = r.integers(0, n_agents, size=int(tied.sum()))
        for state in team.agents[::2]:  # some agents start with part of a bundle
            task = int(r.integers(n_tasks))
            state.bundle.append(task)
            state.path.append(task)
            state.winners[task] = state.index
        return team

    together, apart = team_with_views(), team_with_views()
    dirty = [i for i in range(n_agents) if i % 3 != 2]
    build_bundles(together, dirty, score, k)
    for i in dirty:
        build_bundle(apart.agents[i], score, k)
    np.testing.assert_array_equal(together.winning_bids, apart.winning_bids)
    np.testing.assert_array_equal(together.winners, apart.winners)
    for a, b in zip(together.agents, apart.agents, strict=True):
        assert a.bundle == b.bundle and a.path == b.path
    assert any(len(together.agents[i].bundle) > 1 for i in dirty)


def _windowed(rng, n_agents, n_tasks, twins):
    """`_world` (varied) with windows: some tight, so that many insertions are infeasible,
    and some opening late, so that several insertions start a task at its opening."""
    world = _world(rng, n_agents, n_tasks, varied=True, twins=twins)
    opens = rng.choice([0.0, 10.0, 30.0, 100.0], n_tasks)
    closes = opens + rng.choice([5.0, 40.0, 1.0e4], n_tasks)
    windows = np.column_stack([opens, closes])
    # Half the tasks take no time: twins then start together at a late opening, before
    # or after each other at equal bids, and the first position must win.
    durations = rng.choice([0.0, 3.0], n_tasks)
    if twins:
        windows[1::2] = windows[: n_tasks // 2 * 2 : 2]
        durations[1::2] = durations[: n_tasks // 2 * 2 : 2]
    return dataclasses.replace(world, task_windows_s=windows, task_durations_s=durations)


@pytest.mark.parametrize("seed", range(8))
def test_the_windowed_task_taken_next_is_build_bundles_choice_from_every_bid(seed):
    """`TimeWindowReward.best_additions` against `build_bundle`'s rule on every task's
    `marginal_gains`, on paths with planned starts; the chosen task's start is kept."""
    rng = np.random.default_rng(300 + seed)
    n_agents, n_tasks = 9, 40
    world = _windowed(rng, n_agents, n_tasks, twins=seed % 2 == 1)
    score = TimeWindowReward(world)
    bids, winners = _views(rng, score, n_agents, n_tasks)
    bids[0] = 1e9  # nothing beats this view
    agents = list(range(n_agents))
    paths = [[int(t) for t in rng.permutation(n_tasks)[: rng.integers(0, 6)]] for _ in agents]
    for i, path in zip(agents, paths, strict=True):
        starts = np.cumsum(rng.uniform(0.0, 60.0, len(path)))
        score._planned[i] = dict(zip(path, starts.tolist(), strict=True))
    tasks, gains, positions = score.best_additions(agents, paths, bids, winners)
    kept = score._last_start.copy()
    for i, path in zip(agents, paths, strict=True):
        want = _rule_choice(score, i, path, bids, winners)
        if want is not None:
            assert (tasks[i], gains[i], positions[i]) == want
            assert kept[i, want[0]] == score._last_start[i, want[0]]
        else:
            assert tasks[i] == -1
    assert (tasks >= 0).any() and (tasks == -1).any()


@pytest.mark.parametrize("threads", [1, 3])
@pytest.mark.parametrize("seed", range(6))
def test_windowed_bundles_built_together_equal_bundles_built_one_by_one(seed, threads, monkeypatch):
    """Two builds with a release in between, so that the second starts from paths with
    planned starts; ties as in the default score's test. Bundles, views and every
    planned start are equal."""
    from edcbba.core import threads as core_threads

    monkeypatch.setattr(core_threads, "THREADED_CELLS", 1 if threads > 1 else 1 << 60)
    monkeypatch.setattr(core_threads, "usable_cores", lambda: threads)
    n_agents, n_tasks, k = 30, 120, 5
    world = _windowed(np.random.default_rng(400 + seed), n_agents, n_tasks, seed % 2 == 1)
    own = TimeWindowReward(world)

    def team_with_views():
        team = TeamState.initial(n_agents, n_tasks)
        r = np.random.default_rng(seed)
        team.winners[:] = r.integers(-1, n_agents, size=(n_agents, n_tasks))
        team.winning_bids[:] = np.where(team.winners == NO_WINNER, 0.0,
                                        r.choice([10.0, 40.0, 80.0], (n_agents, n_tasks)))  # fmt: skip
        for i in range(n_agents):
            tied = r.uniform(size=n_tasks) < 0.3
            team.winning_bids[i, tied] = own.marginal_gains(i, [])[0][tied]
            team.winners[i, tied] = r.integers(0, n_agents, size=int(tied.sum()))
        return team

    def release(team):
        """Each agent loses the second half of its bundle, as when outbid."""
        for state in team.agents:
            for task in state.bundle[len(state.bundle) // 2 :]:
                state.path.remove(task)
                state.winning_bids[task], state.winners[task] = 0.0, NO_WINNER
            del state.bundle[len(state.bundle) // 2 :]

    together, apart = team_with_views(), team_with_views()
    score_together, score_apart = TimeWindowReward(world), TimeWindowReward(world)
    dirty = [i for i in range(n_agents) if i % 3 != 2]
    for _ in range(2):
        build_bundles(together, dirty, score_together, k)
        for i in dirty:
            build_bundle(apart.agents[i], score_apart, k)
        np.testing.assert_array_equal(together.winning_bids, apart.winning_bids)
        np.testing.assert_array_equal(together.winners, apart.winners)
        for a, b in zip(together.agents, apart.agents, strict=True):
            assert a.bundle == b.bundle and a.path == b.path
        assert score_together._planned == score_apart._planned
        release(together)
        release(apart)
    assert any(len(together.agents[i].bundle) > 1 for i in dirty)
