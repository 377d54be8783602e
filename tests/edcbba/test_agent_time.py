"""Per-agent compute time (``algorithm.time_agents``): what it measures, and that it changes nothing else.

A timed run computes each agent's consensus and bundle on its own; every results row
must equal the untimed run's, but for the run id (the key is a parameter) and the
machine's measures. The clock must charge each agent its own time: an agent made slow
shows up in the largest time, not spread over the team.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import edcbba.sync
from edcbba.experiment import expand
from edcbba.outcome import AgentClock
from edcbba.run import run_one
from edcbba.scenario import parse_scenario
from edcbba.schema import MACHINE_MEASURES
from edcbba.simulate import simulate

ROOT = Path(__file__).resolve().parents[2]

BASE = """
name: timed
seed: 3
replicates: 2
world:
  area_m: [100, 100]
  agents: {{count: 12, placement: chained, link_range_m: 10}}
  tasks: {{count: 24}}
algorithm: {{protocol: {protocol}, bundle_size: 3, termination: quiet{timed}}}
channel: {{range_m: 10, loss: {{model: bernoulli, p: 0.2}}}}
"""


def _spec(text: str, timed: bool, replicate: int = 0):
    mapping = yaml.safe_load(text)
    if timed:
        mapping["algorithm"]["time_agents"] = True
    return expand(parse_scenario(yaml.safe_dump(mapping)))[replicate]


def _rows(result):
    drop = {"run_id", *MACHINE_MEASURES}
    run = {k: v for k, v in result.run.items() if k not in drop}
    strip = lambda rows: [{k: v for k, v in r.items() if k != "run_id"} for r in rows]  # noqa: E731
    return run, strip(result.assignments), strip(result.rounds)


@pytest.mark.parametrize("protocol", ["cbba", "ed-cbba", "ed-cbba-digest"])
@pytest.mark.parametrize("replicate", [0, 1])
def test_a_timed_run_has_every_result_of_the_untimed_one(protocol, replicate):
    text = BASE.format(protocol=protocol, timed="")
    plain = run_one(_spec(text, False, replicate))
    timed = run_one(_spec(text, True, replicate))
    assert _rows(timed) == _rows(plain)
    assert plain.run["agent_round_mean_s"] is None and plain.run["agent_round_max_s"] is None
    mean, largest = timed.run["agent_round_mean_s"], timed.run["agent_round_max_s"]
    assert 0.0 < mean <= largest
    # The agents' work is part of the run's: the whole team's rounds fit in its wall time.
    agent_rounds = timed.run["n_agents"] * (timed.run["rounds"] + 1)
    assert mean * agent_rounds < timed.run["wall_time_s"]
    assert timed.run["run_id"] != plain.run["run_id"]


def test_a_mission_timed_has_every_result_of_the_untimed_one():
    text = (ROOT / "scenarios" / "mission-demo.yaml").read_text()
    plain = run_one(_spec(text, False))
    timed = run_one(_spec(text, True))
    assert _rows(timed) == _rows(plain)
    assert 0.0 < timed.run["agent_round_mean_s"] <= timed.run["agent_round_max_s"]


def test_the_clock_charges_an_agent_its_own_time(monkeypatch):
    """Agent 0's bundle takes 20 ms more each time it is built: the max sees it, the mean
    sees it once per team."""
    slow_s = 0.02
    built = []
    original = edcbba.sync.build_bundle

    def slow_for_agent_zero(state, score, bundle_size):
        if state.index == 0:
            built.append(1)
            time.sleep(slow_s)
        return original(state, score, bundle_size)

    monkeypatch.setattr(edcbba.sync, "build_bundle", slow_for_agent_zero)
    out = simulate(_spec(BASE.format(protocol="cbba", timed=""), True))
    mean, largest = out.log.agent_round_s
    assert largest >= slow_s
    samples = len(out.log.entries) * 12
    # The sleeps are agent 0's alone: the team's mean carries them once, over the samples.
    assert mean >= slow_s * len(built) / samples
    assert mean < largest / 2


def test_the_clock_sums_rounds_over_the_live_agents():
    clock = AgentClock.start(3)
    clock.spent_s[:] = [0.1, 0.2, 0.4]
    clock.close_round()
    assert clock.spent_s.tolist() == [0.0, 0.0, 0.0]
    clock.spent_s[:] = [0.3, 9.0, 0.1]
    clock.close_round(np.array([True, False, True]))
    mean, largest = clock.summary()
    assert mean == pytest.approx((0.1 + 0.2 + 0.4 + 0.3 + 0.1) / 5)
    assert largest == pytest.approx(0.4)
    assert AgentClock.start(2).summary() is None
