"""Heterogeneous teams and task windows in scenarios: keys, checks, the world they give."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from edcbba.api import run_scenario
from edcbba.experiment import expand
from edcbba.scenario import ScenarioError, parse_scenario
from edcbba.simulate import simulate
from edcbba.spec import replicate_streams
from edcbba.world import make_world

BASE = {
    "name": "hetero",
    "seed": 4,
    "world": {
        "area_m": [100, 100],
        "agents": {"types": {"quad": 3, "car": 2}, "placement": "chained", "link_range_m": 30,
                   "speed_mps": [3, 3, 3, 1, 1], "available_s": [0, 0, 5, 0, 10]},
        "tasks": {"count": 8, "types": ["track"] * 4 + ["rescue"] * 4, "value": 100,
                  "duration_s": [2, 2, 2, 2, 5, 5, 5, 5], "window_s": [0, 150]},
        "compatibility": {"quad": ["track", "rescue"], "car": ["rescue"]},
    },
    "algorithm": {"protocol": "cbba", "bundle_size": 3},
    "channel": {"range_m": 30},
}  # fmt: skip


def scenario(**world):
    data = yaml.safe_load(yaml.safe_dump(BASE, sort_keys=False))
    for key, value in world.items():
        section, _, name = key.partition("__")
        if name:
            data["world"][section][name] = value
        else:
            data["world"][section] = value
    return parse_scenario(yaml.safe_dump(data, sort_keys=False))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"agents__speed_mps": [1, 2]}, "world.agents.speed_mps has 2 entries but world.agents.count is 5"),
        ({"agents__available_s": [0, 1, 2, 3, 4, 5]}, "world.agents.available_s has 6 entries"),
        ({"tasks__value": [1, 2, 3]}, "world.tasks.value has 3 entries but world.tasks.count is 8"),
        ({"tasks__types": ["track"] * 7}, "world.tasks.types has 7 names but world.tasks.count is 8"),
        ({"compatibility": {"boat": ["track"]}}, "agent type 'boat' is not in world.agents.types"),
        ({"compatibility": {"quad": ["survey"]}}, "task type 'survey' is not in world.tasks.types"),
        ({"tasks__window_s": [90, 10]}, r"window_s\[0\] = \[90.0, 10.0\]: the window is empty"),
        ({"tasks__window_s": [[0, 10]] * 7}, "world.tasks.window_s has 7 entries"),
        ({"agents__types": {"quad": 3, "car": -1}}, "greater than or equal to 0"),
        ({"agents__speed_mps": [3, 3, 3, 1, 0]}, "greater than 0"),
    ],
)  # fmt: skip
def test_bad_heterogeneity_is_refused_naming_the_key(change, match):
    with pytest.raises(ScenarioError, match=match):
        scenario(**change)


def test_counts_per_type_give_the_count_and_the_order():
    sc = scenario()
    assert sc.world.agents.count == 5
    streams = replicate_streams(sc.seed, 0)
    world = make_world(sc.world, 0.01, streams["agents"], streams["tasks"])
    np.testing.assert_array_equal(world.agent_speeds_mps, [3, 3, 3, 1, 1])
    np.testing.assert_array_equal(world.agent_available_s, [0, 0, 5, 0, 10])
    np.testing.assert_array_equal(world.task_windows_s, np.tile([0.0, 150.0], (8, 1)))
    # Cars (agents 3 and 4) may serve only the rescue tasks (4..7).
    assert world.compatible[:3].all()
    assert not world.compatible[3:, :4].any() and world.compatible[3:, 4:].all()


def test_a_run_respects_types_windows_and_availability():
    out = simulate(expand(scenario())[0])
    assert out.log.converged
    held = [t for s in out.states for t in s.path]
    assert len(held) == len(set(held)) and held
    world = out.world
    for state in out.states:
        starts = out.score.planned_starts_s(state.index, state.path)
        assert np.all(world.compatible[state.index, state.path])
        assert np.all(starts >= world.agent_available_s[state.index])
        assert np.all((starts >= 0.0) & (starts <= 150.0))


def test_without_windows_the_default_score_plans_from_the_availability():
    data = yaml.safe_load(yaml.safe_dump(BASE, sort_keys=False))
    del data["world"]["tasks"]["window_s"]
    results = run_scenario(data)
    first = results.assignments.sort_values(["agent", "order"]).groupby("agent").head(1)
    for _, row in first.iterrows():
        assert row["start_s"] >= BASE["world"]["agents"]["available_s"][row["agent"]]


def test_a_swept_type_mix_is_stored_as_its_json_text():
    data = yaml.safe_load(yaml.safe_dump(BASE, sort_keys=False))
    data["world"]["agents"]["speed_mps"] = 2.0
    data["world"]["agents"]["available_s"] = 0.0
    data["sweep"] = {"world.agents.types": [{"quad": 4, "car": 1}, {"quad": 2, "car": 3}]}
    runs = run_scenario(data).runs
    assert runs["world.agents.types"].tolist() == ['{"quad": 4, "car": 1}', '{"quad": 2, "car": 3}']


def test_a_mission_does_not_read_types_windows_or_availability():
    data = yaml.safe_load(yaml.safe_dump(BASE, sort_keys=False))
    data["mission"] = {"duration_s": 30}
    with pytest.raises(ScenarioError, match="world.agents.available_s is given but no run"):
        parse_scenario(yaml.safe_dump(data, sort_keys=False))


def test_the_order_of_counts_per_type_is_part_of_the_run():
    a = scenario(agents__types={"quad": 3, "car": 2})
    b = scenario(agents__types={"car": 2, "quad": 3})
    assert expand(a)[0].run_id != expand(b)[0].run_id
