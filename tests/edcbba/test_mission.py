"""Mission mode: agents that fly and serve, tasks that arrive, agents that crash and join."""

from __future__ import annotations

import copy

import networkx as nx
import numpy as np
import pytest
import yaml

from edcbba.api import run_scenario
from edcbba.experiment import expand
from edcbba.scenario import ScenarioError, parse_scenario
from edcbba.simulate import simulate

BASE = {
    "name": "mission",
    "seed": 5,
    "world": {
        "area_m": [200, 200],
        "agents": {"count": 6, "placement": "uniform", "speed_mps": 5.0},
        "tasks": {"count": 10, "duration_s": 3.0},
    },
    "algorithm": {"protocol": "cbba", "bundle_size": 3},
    "channel": {"range_m": 1000},
    "mission": {"duration_s": 150},
}

PROTOCOLS = ["cbba", "ed-cbba", "ed-cbba-digest"]


def scenario(**changes):
    data = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        node = data
        *path, last = dotted.split("__")
        for part in path:
            node = node.setdefault(part, {})
        node[last] = value
    return parse_scenario(yaml.safe_dump(data))


def outcome(**changes):
    return simulate(expand(scenario(**changes))[0])


def events(out, kind):
    return [e for e in out.mission.record.events if e[1] == kind]


# Scenario rules ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"mission": None, "events": [{"at_s": 1, "kind": "agent_failure", "agents": [0]}]},
         "events: timed events need a mission section"),
        ({"algorithm__mode": "async"}, "mission mode runs in sync rounds"),
        ({"world__agents__mobility": {"model": "random_waypoint"}},
         "in a mission the agents fly their paths; allowed: follow_plan"),
        ({"mission": None, "world__agents__mobility": {"model": "follow_plan"}},
         "agents follow their plans only in a mission"),
        ({"events": [{"at_s": 5, "kind": "agent_failure", "agents": [6]}]},
         r"events\[0\].agents: agent 6 does not exist at at_s = 5"),
        ({"events": [{"at_s": 5, "kind": "agent_failure", "agents": [0], "count": 2}]},
         "count = 2 is not read by an event of kind 'agent_failure'"),
        ({"events": [{"at_s": 500, "kind": "task_arrival", "count": 2}]},
         r"events\[0\].at_s = 500.0: never happens in a mission of mission.duration_s = 150"),
        ({"events": [{"at_s": 5, "kind": "task_arrival"}]}, "needs one of count or positions"),
        ({"events": [{"at_s": 5, "kind": "task_arrival", "positions": [[300, 1]]}]},
         r"events\[0\].positions\[0\] = \[300.0, 1.0\] lies outside area_m"),
        ({"events": [{"kind": "task_arrivals", "rate_per_s": 1e6}]},
         "expected events over 150.0 s; at most 100000"),
        ({"world__tasks__earliest_s": 10.0, "world__tasks__deadline_s": 5.0},
         "the window is empty"),
        ({"algorithm__termination": "oracle"},
         "algorithm.termination is given but no run of this scenario reads it"),
        ({"mission": None, "algorithm__failure_timeout_s": 5.0},
         "algorithm.failure_timeout_s is given but no run of this scenario reads it"),
    ],
)  # fmt: skip
def test_bad_mission_input_is_refused_naming_the_key(changes, match):
    with pytest.raises(ScenarioError, match=match):
        scenario(**changes)


def test_a_later_agent_can_fail_after_it_joined():
    sc = scenario(
        events=[
            {"at_s": 10, "kind": "agent_join", "count": 1},
            {"at_s": 20, "kind": "agent_failure", "agents": [6]},
        ]
    )
    assert len(sc.events) == 2


def test_an_event_generator_can_be_swept_by_its_index():
    sc = scenario(
        events=[{"kind": "task_arrivals", "rate_per_s": 0.05}],
        sweep={"events.0.rate_per_s": [0.05, 0.1]},
    )
    rates = [s.events[0].rate_per_s for _, s in sc.run_settings()]
    assert rates == [0.05, 0.1]
    data = copy.deepcopy(BASE)
    data["events"] = [{"kind": "task_arrivals", "rate_per_s": 0.05}]
    data["sweep"] = {"events.0.rate_per_s": [0.05, 0.1]}
    data["mission"] = {"duration_s": 40}
    runs = run_scenario(data).runs
    assert runs["events.0.rate_per_s"].tolist() == [0.05, 0.1]


# Results of a run without a mission ---------------------------------------------------


def test_a_run_without_a_mission_has_no_mission_measures_or_tables():
    data = copy.deepcopy(BASE)
    del data["mission"]
    results = run_scenario(data)
    runs = results.runs
    assert runs["tasks_total"].isna().all() and runs["reward_realised"].isna().all()
    assert results.tasks is None and results.events is None


# Execution ---------------------------------------------------------------------------


def test_agents_fly_to_their_tasks_and_serve_them_once_on_an_ideal_channel():
    out = outcome()
    mission = out.mission
    record, plan = mission.record, mission.plan
    starts = events(out, "service_start")
    assert {task for _, _, _, task, _ in starts} == set(range(10))
    assert np.all(record.services == 1)
    for t, _, agent, task, _ in starts:
        # Service starts where the task is, when the agent arrives there.
        here = mission.positions_at(t + 1e-9)[agent]
        assert np.allclose(here, plan.world.task_positions_m[task])
    # The reward is the value discounted from the reference at the service's start.
    for t, _, _, task, _ in starts:
        expected = 100.0 * np.exp(-0.01 * (t - plan.task_reference_s[task]))
        assert record.reward[task] == pytest.approx(expected, rel=1e-12)
    ends = {task: t for t, _, _, task, _ in events(out, "service_end")}
    for t, _, _, task, _ in starts:
        assert ends[task] == pytest.approx(t + 3.0)


def test_motion_between_waypoints_is_at_the_agents_speed():
    out = outcome()
    mission = out.mission
    times = np.arange(0.0, 60.0, 0.25)
    track = np.stack([mission.positions_at(t) for t in times])
    step = np.linalg.norm(np.diff(track, axis=0), axis=-1)
    assert step.max() <= 5.0 * 0.25 + 1e-9
    flown = step.sum(axis=0).sum()
    assert flown <= mission.record.distance_m + 1e-6


def test_a_crashed_agents_tasks_are_reassigned_and_served_none_lost_or_twice():
    for protocol in PROTOCOLS:
        out = outcome(
            algorithm__protocol=protocol,
            algorithm__failure_timeout_s=4.0,
            world__tasks__count=16,
            events=[{"at_s": 2.5, "kind": "agent_failure", "agents": [0, 3]}],
        )
        record = out.mission.record
        assert [e[2] for e in events(out, "agent_failure")] == [0, 3]
        lost = events(out, "service_lost")
        assert not lost, f"{protocol}: crashed during a service; pick another time"
        held = [task for t, _, a, task, _ in events(out, "service_start") if a in (0, 3)]
        assert not held, f"{protocol}: the crashed agents served before the crash"
        assert np.all(~np.isnan(record.completed_s)), f"{protocol}: a task was lost"
        assert np.all(record.services == 1), f"{protocol}: a task was served twice"
        presumed = events(out, "failure_presumed")
        assert {e[4] for e in presumed} == {0, 3}
        assert all(e[0] - 2.5 > 4.0 for e in presumed)


def test_without_a_failure_timeout_a_crashed_agents_tasks_stay_unserved():
    out = outcome(
        world__tasks__count=16, events=[{"at_s": 2.5, "kind": "agent_failure", "agents": [0, 3]}]
    )
    assert np.isnan(out.mission.record.completed_s).sum() > 0


def test_liveness_beacons_are_what_a_quiet_protocol_pays_to_be_noticed():
    results = {}
    for protocol in PROTOCOLS:
        out = outcome(algorithm__protocol=protocol, algorithm__failure_timeout_s=6.0)
        results[protocol] = out.mission.record.liveness_beacons
        # No agent failed: every presumption would be false, and there is none.
        assert not events(out, "failure_presumed")
    assert results["cbba"] == 0
    assert results["ed-cbba"] > 0


def _chain_mission(protocol, arrival_s):
    # Slow agents (1 cm/s): the multi-hop graph stays as it was over the check.
    sc = scenario(
        **{
            "algorithm__protocol": protocol,
            "algorithm__discount_per_s": 0.001,
            "world__agents": {"count": 8, "placement": "chained", "link_range_m": 10,
                              "speed_mps": 0.01},
            "world__area_m": [60, 60],
            "channel": {"range_m": 10},
            "events": [{"at_s": arrival_s, "kind": "task_arrival", "positions": [[30, 30]]}],
            "mission": {"duration_s": 60},
        }
    )  # fmt: skip
    return simulate(expand(sc)[0])


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_a_task_arriving_on_a_connected_network_is_agreed_within_diameter_plus_two(protocol):
    out = _chain_mission(protocol, 2.5)
    graph = nx.Graph()
    positions = out.mission.positions_at(2.5)
    n = positions.shape[0]
    graph.add_nodes_from(range(n))
    graph.add_edges_from(
        (a, b) for a in range(n) for b in range(a + 1, n)
        if np.hypot(*(positions[a] - positions[b])) <= 10
    )  # fmt: skip
    assert nx.is_connected(graph)
    diameter = nx.diameter(graph)
    task = out.world.n_tasks - 1
    record = out.mission.record
    latency = record.first_assigned_s[task] - out.mission.plan.task_arrival_s[task]
    assert 0 < latency <= diameter + 2


def test_a_partition_that_merges_again_ends_conflict_free():
    # Two groups 120 m apart (range 40) fly to tasks in the middle, where they meet.
    left = [[10, 95], [12, 100], [10, 105]]
    right = [[190, 95], [188, 100], [190, 105]]
    tasks = [[100, 60 + 10 * k] for k in range(8)]
    sc = scenario(
        **{
            "world__agents": {"count": 6, "placement": "explicit", "positions": left + right,
                              "speed_mps": 4.0},
            "world__tasks": {"count": 8, "placement": "explicit", "positions": tasks,
                             "duration_s": 20.0},
            "channel": {"range_m": 40},
            "algorithm__protocol": "ed-cbba",
            "mission": {"duration_s": 200},
        }
    )  # fmt: skip
    out = simulate(expand(sc)[0])
    mission = out.mission
    early = mission.positions_at(0.0)
    assert np.hypot(*(early[0] - early[3])) > 40  # partitioned at the start
    record = mission.record
    # Both sides claimed some task at once, before they could hear each other ...
    assert np.nanmax(record.first_assigned_s) > 0
    # ... and at the end every live view agrees, with no task in two bundles.
    assert out.log.converged
    assert record.services.sum() >= 8
    bundles = [t for s in out.states for t in s.bundle]
    assert len(bundles) == len(set(bundles))
    assert np.all(~np.isnan(record.completed_s))


def test_same_seed_same_mission_and_events_drawn_from_their_own_stream():
    gen = [{"kind": "task_arrivals", "rate_per_s": 0.1}, {"kind": "agent_failures",
                                                          "rate_per_s": 0.01}]  # fmt: skip
    a = outcome(events=gen)
    b = outcome(events=gen)
    assert a.mission.record.events == b.mission.record.events
    # The starting world is the allocation-only world of the same replicate.
    data = copy.deepcopy(BASE)
    del data["mission"]
    static = simulate(expand(parse_scenario(yaml.safe_dump(data)))[0])
    np.testing.assert_array_equal(a.world.agent_positions_m[:6], static.world.agent_positions_m)
    np.testing.assert_array_equal(a.world.task_positions_m[:10], static.world.task_positions_m)
    arrivals = a.mission.plan.task_arrival_s
    assert np.all(np.diff(arrivals) >= 0) and arrivals[10:].size > 0


def test_mission_results_tables_in_a_folder(tmp_path):
    data = copy.deepcopy(BASE)
    data["events"] = [{"at_s": 30, "kind": "task_arrival", "count": 3},
                      {"at_s": 40, "kind": "agent_failure", "agents": [1]}]  # fmt: skip
    data["algorithm"]["failure_timeout_s"] = 5.0
    data["replicates"] = 2
    results = run_scenario(data, out=tmp_path / "r")
    runs, tasks, ev = results.runs, results.tasks, results.events
    assert (runs["tasks_total"] == 13).all()
    assert (runs["agents_failed"] == 1).all()
    assert len(tasks) == 26
    for run_id, group in tasks.groupby("run_id"):
        row = runs.set_index("run_id").loc[run_id]
        assert row["tasks_completed"] == group["completed_s"].notna().sum()
        assert row["reward_realised"] == pytest.approx(group["reward"].sum())
        latency = (group["first_assigned_s"] - group["arrival_s"]).dropna()
        assert row["assignment_latency_max_s"] == pytest.approx(latency.max())
    kinds = set(ev["kind"])
    assert {"task_arrival", "agent_failure", "service_start", "service_end"} <= kinds
    assert (tmp_path / "r" / "tasks.parquet").is_file()


def test_positions_predicted_within_a_round_are_the_positions_flown():
    # The medium asks for positions during a round, before the mission has advanced
    # there: the prediction from the current paths must be what the agents then fly.
    spec = expand(scenario(world__tasks__count=14, world__tasks__earliest_s=3.0))[0]
    predicted = {}
    mission_of = {}

    def keep(r, team):
        mission = mission_of.get("m")
        if mission is not None:
            predicted[r] = [mission.positions_at(r + f).copy() for f in (0.25, 0.5, 0.999)]

    import edcbba.mission as mission_module

    original = mission_module.Mission.__init__

    def remember(self, *args, **kwargs):
        original(self, *args, **kwargs)
        mission_of["m"] = self

    mission_module.Mission.__init__ = remember
    try:
        out = simulate(spec, on_round=keep)
    finally:
        mission_module.Mission.__init__ = original
    mission = out.mission
    assert len(predicted) > 100
    for r, points in predicted.items():
        for f, point in zip((0.25, 0.5, 0.999), points, strict=True):
            np.testing.assert_allclose(point, mission.positions_at(r + f), atol=1e-9)
