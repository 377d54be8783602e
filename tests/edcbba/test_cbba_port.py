"""Against the public Python port of MIT-ACL's CBBA, on instances it solved offline.

``validation/cbba_python/reference.json`` holds 12 instances (two agent types, two task
types, a compatibility mapping, per-agent speeds and availability, per-task values,
durations and time windows, on unit disk graphs of 2 to 7 hops) and the port's paths,
planned starts and total score (``validation/cbba_python/make_reference.py`` made them).
Each runs here as a scenario: CBBA, sync rounds, the quiet rule (N_a rounds without a
change, the port's own rule), and an ideal channel whose range gives the same graph.
Every instance ends in the port's paths, to the task, with the same planned starts and
total score: no tie and no port defect intervenes (the port's known scoring defect, its
issue #6, is in the branch without time windows, which these instances never take).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from edcbba.experiment import expand
from edcbba.scenario import parse_scenario
from edcbba.simulate import simulate

REFERENCE = Path(__file__).parents[2] / "validation" / "cbba_python" / "reference.json"
CASES = json.loads(REFERENCE.read_text())["cases"]


def scenario_of(inst: dict) -> dict:
    agents, tasks = inst["agents"], inst["tasks"]
    return {
        "name": f"port-{inst['seed']}",
        "world": {
            "area_m": [100, 100],
            "agents": {"count": len(agents["positions"]), "placement": "explicit",
                       "positions": agents["positions"], "types": agents["types"],
                       "speed_mps": agents["speed_mps"], "available_s": agents["available_s"]},
            "tasks": {"count": len(tasks["positions"]), "placement": "explicit",
                      "positions": tasks["positions"], "types": tasks["types"],
                      "value": tasks["value"], "duration_s": tasks["duration_s"],
                      "window_s": tasks["window_s"]},
            "compatibility": inst["compatibility"],
        },
        "algorithm": {"protocol": "cbba", "mode": "sync", "bundle_size": inst["bundle_size"],
                      "discount_per_s": inst["discount_per_s"], "termination": "quiet"},
        "channel": {"range_m": inst["range_m"]},
    }  # fmt: skip


def run(inst: dict):
    return simulate(expand(parse_scenario(yaml.safe_dump(scenario_of(inst))))[0])


@pytest.mark.parametrize("case", CASES, ids=[f"seed{c['instance']['seed']}" for c in CASES])
def test_the_same_paths_starts_and_score_as_the_port(case):
    inst, port = case["instance"], case["port"]
    out = run(inst)
    assert out.log.converged
    score = out.score
    paths = [s.path for s in out.states]
    assert paths == port["paths"]
    for state, starts in zip(out.states, port["start_s"], strict=True):
        np.testing.assert_allclose(score.planned_starts_s(state.index, state.path), starts,
                                   rtol=1e-12, atol=1e-9)  # fmt: skip
    total = sum(score.path_score(s.index, s.path) for s in out.states)
    assert total == pytest.approx(port["total_score"], rel=1e-9)


@pytest.mark.parametrize("case", CASES, ids=[f"seed{c['instance']['seed']}" for c in CASES])
def test_every_path_respects_compatibility_windows_and_availability(case):
    inst = case["instance"]
    out = run(inst)
    agents, tasks = inst["agents"], inst["tasks"]
    held = [t for s in out.states for t in s.path]
    assert len(held) == len(set(held))  # conflict-free
    for state in out.states:
        kind = agents["types"][state.index]
        starts = out.score.planned_starts_s(state.index, state.path)
        clock, here = (
            agents["available_s"][state.index],
            np.asarray(agents["positions"][state.index]),
        )
        for task, start in zip(state.path, starts, strict=True):
            assert tasks["types"][task] in inst["compatibility"][kind]
            opens, closes = tasks["window_s"][task]
            travel = np.hypot(*(np.asarray(tasks["positions"][task]) - here))
            assert opens - 1e-9 <= start <= closes + 1e-9
            assert start >= clock + travel / agents["speed_mps"][state.index] - 1e-9
            clock, here = start + tasks["duration_s"][task], np.asarray(tasks["positions"][task])
