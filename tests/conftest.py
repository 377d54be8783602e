"""Small shared fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.core.score import TimeDiscountedReward, World
from edcbba.scenario import parse_scenario


def make_world(agents, tasks, *, speed=1.0, value=100.0, duration=0.0, discount=0.1) -> World:
    agents = np.asarray(agents, dtype=float)
    tasks = np.asarray(tasks, dtype=float)
    return World(
        agent_positions_m=agents,
        agent_speeds_mps=np.full(len(agents), speed),
        task_positions_m=tasks,
        task_values=np.full(len(tasks), value),
        task_durations_s=np.full(len(tasks), duration),
        discount_per_s=discount,
    )


@pytest.fixture
def line_world() -> World:
    """One agent at the origin; tasks at 5 m, 10 m (behind the first) and far away."""
    return make_world([[0, 0]], [[3, 4], [6, 8], [90, 0]])


@pytest.fixture
def line_score(line_world) -> TimeDiscountedReward:
    return TimeDiscountedReward(line_world)


def scenario(text: str):
    return parse_scenario(text)
