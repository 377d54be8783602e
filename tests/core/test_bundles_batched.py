"""Gains and bundles computed for many agents at once are bit for bit the one-by-one ones.

`TimeDiscountedReward.marginal_gains_many` pads paths to the longest; `build_bundles`
builds the team's dirty agents side by side. Both must give exactly the values (not
merely close ones) of `marginal_gains` and `build_bundle`, since every run's results
depend on them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edcbba.core.bundle import build_bundle, build_bundles
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import NO_WINNER, TeamState
from tests.conftest import make_world


def _world(rng, n_agents, n_tasks, varied):
    world = make_world(rng.uniform(0, 100, (n_agents, 2)), rng.uniform(0, 100, (n_tasks, 2)),
                       duration=3.0 if varied else 0.0, discount=0.02)  # fmt: skip
    if varied:
        world = dataclasses.replace(
            world,
            agent_speeds_mps=rng.uniform(0.5, 3.0, n_agents),
            task_values=rng.choice([50.0, 100.0, 150.0], n_tasks),
            agent_available_s=rng.choice([0.0, 5.0], n_agents),
            compatible=rng.uniform(size=(n_agents, n_tasks)) < 0.8,
        )
    return world


@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_gains_of_many_agents_equal_each_agents_gains(seed, varied):
    rng = np.random.default_rng(seed)
    world = _world(rng, 7, 30, varied)
    score = TimeDiscountedReward(world)
    agents = list(range(7))
    paths = [[int(t) for t in rng.permutation(30)[: rng.integers(0, 6)]] for _ in agents]
    gains, positions = score.marginal_gains_many(agents, paths)
    for a, path in zip(agents, paths, strict=True):
        one, where = score.marginal_gains(a, path)
        np.testing.assert_array_equal(gains[a], one)
        np.testing.assert_array_equal(positions[a], where)


@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_bundles_built_together_equal_bundles_built_one_by_one(seed, varied):
    rng = np.random.default_rng(100 + seed)
    n_agents, n_tasks, k = 8, 25, 4
    world = _world(rng, n_agents, n_tasks, varied)
    score = TimeDiscountedReward(world)

    def team_with_views():
        team = TeamState.initial(n_agents, n_tasks)
        r = np.random.default_rng(seed)
        team.winners[:] = r.integers(-1, n_agents, size=(n_agents, n_tasks))
        team.winning_bids[:] = np.where(team.winners == NO_WINNER, 0.0,
                                        r.choice([10.0, 40.0, 80.0], (n_agents, n_tasks)))  # fmt: skip
        for state in team.agents[::2]:  # some agents start with part of a bundle
            task = int(r.integers(n_tasks))
            state.bundle.append(task)
            state.path.append(task)
            state.winners[task] = state.index
        return team

    together, apart = team_with_views(), team_with_views()
    dirty = [0, 1, 3, 4, 6, 7]
    build_bundles(together, dirty, score, k)
    for i in dirty:
        build_bundle(apart.agents[i], score, k)
    np.testing.assert_array_equal(together.winning_bids, apart.winning_bids)
    np.testing.assert_array_equal(together.winners, apart.winners)
    for a, b in zip(together.agents, apart.agents, strict=True):
        assert a.bundle == b.bundle and a.path == b.path
    assert any(len(together.agents[i].bundle) > 1 for i in dirty)


@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_gains_wanted_at_least_a_floor_are_every_gain_that_reaches_it(seed, varied):
    """`at_least` only skips gains below the floor: every gain at or above it is computed,
    bit for bit; floors at, just above and just below the true gains."""
    rng = np.random.default_rng(200 + seed)
    world = _world(rng, 7, 30, varied)
    score = TimeDiscountedReward(world)
    agents = list(range(7))
    paths = [[int(t) for t in rng.permutation(30)[: rng.integers(0, 6)]] for _ in agents]
    full, where = score.marginal_gains_many(agents, paths)
    bounds = score.reach_bounds(np.asarray(agents))
    assert np.all(full <= bounds)
    scale = rng.choice([1.0, 1.0 + 1e-15, 1.0 - 1e-15, 0.5, 3.0], size=full.shape)
    floor = full * scale
    pruned, at = score.marginal_gains_many(agents, paths, at_least=floor)
    reached = full >= floor
    np.testing.assert_array_equal(pruned[reached], full[reached])
    on_path = np.zeros_like(reached)
    for a, path in enumerate(paths):
        on_path[a, path] = True
    computed = reached & (full != 0.0) & ~on_path
    np.testing.assert_array_equal(at[computed], where[computed])
    assert np.all((pruned == full) | (pruned == -np.inf) | (pruned == 0.0))
    assert (pruned == -np.inf).any()  # some were skipped
