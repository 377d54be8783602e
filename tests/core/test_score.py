"""The default score against hand computations (DESIGN.md, "Score")."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edcbba.core.score import TimeDiscountedReward
from tests.conftest import make_world


def test_path_score_by_hand(line_score):
    # Task 0 is 5 m away (t = 5 s), task 1 another 5 m on (t = 10 s); discount 0.1/s.
    expected = 100 * math.exp(-0.5) + 100 * math.exp(-1.0)  # 97.4410...
    assert math.isclose(line_score.path_score(0, [0, 1]), expected, rel_tol=1e-12)
    assert math.isclose(line_score.path_score(0, [0, 1]), 97.44101, rel_tol=1e-6)
    assert line_score.path_score(0, []) == 0.0


def test_duration_delays_later_tasks():
    score = TimeDiscountedReward(make_world([[0, 0]], [[3, 4], [6, 8]], duration=2.0))
    # Arrive at task 1 after 5 s of flight, 2 s of work, 5 s of flight: t = 12 s.
    assert math.isclose(
        score.path_score(0, [0, 1]), 100 * math.exp(-0.5) + 100 * math.exp(-1.2), rel_tol=1e-12
    )


def test_speed_scales_time():
    score = TimeDiscountedReward(make_world([[0, 0]], [[3, 4]], speed=2.5))
    assert math.isclose(score.path_score(0, [0]), 100 * math.exp(-0.1 * 5 / 2.5), rel_tol=1e-12)


def test_marginal_gain_best_insertion_by_hand(line_score):
    gains, positions = line_score.marginal_gains(0, [0])
    # Task 1 after task 0: 100 e^{-1.0}; before it: 100 e^{-1} + 100 e^{-1.5} - 100 e^{-0.5} < 0.
    assert math.isclose(gains[1], 100 * math.exp(-1.0), rel_tol=1e-12)
    assert positions[1] == 1
    assert gains[0] == 0.0  # already on the path
    # Into an empty path the bid is the task's own discounted reward.
    gains, positions = line_score.marginal_gains(0, [])
    assert math.isclose(gains[2], 100 * math.exp(-9.0), rel_tol=1e-12)


def test_insertion_in_front_when_it_pays():
    # The far task comes first on the path; a near task is best inserted before it.
    score = TimeDiscountedReward(make_world([[0, 0]], [[10, 0], [1, 0]], discount=0.05))
    gains, positions = score.marginal_gains(0, [0])
    front = score.path_score(0, [1, 0]) - score.path_score(0, [0])
    assert positions[1] == 0
    assert math.isclose(gains[1], front, rel_tol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n_path=st.integers(0, 4),
    duration=st.sampled_from([0.0, 3.0]),
)
def test_vectorised_gains_equal_direct_evaluation(seed, n_path, duration):
    rng = np.random.default_rng(seed)
    world = make_world(
        rng.uniform(0, 100, (2, 2)), rng.uniform(0, 100, (9, 2)), duration=duration, discount=0.02
    )
    score = TimeDiscountedReward(world)
    path = [int(t) for t in rng.permutation(9)[:n_path]]
    gains, positions = score.marginal_gains(1, path)
    base = score.path_score(1, path)
    for task in range(9):
        if task in path:
            assert gains[task] == 0.0
            continue
        direct = [
            score.path_score(1, path[:q] + [task] + path[q:]) - base for q in range(len(path) + 1)
        ]
        assert math.isclose(gains[task], max(direct), rel_tol=1e-9, abs_tol=1e-9)
        assert math.isclose(direct[positions[task]], max(direct), rel_tol=1e-9, abs_tol=1e-9)


def test_path_length(line_score):
    assert math.isclose(line_score.path_length_m(0, [0, 1]), 10.0)
    assert math.isclose(line_score.path_length_m(0, [1, 0]), 15.0)
