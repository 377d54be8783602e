"""Every shipped scenario validates and its first and last runs complete."""

from __future__ import annotations

from pathlib import Path

import pytest

from edcbba.experiment import expand
from edcbba.run import run_one
from edcbba.scenario import load_scenario
from tests.ns3_available import ns3_missing

SCENARIOS = sorted((Path(__file__).parents[2] / "scenarios").glob("*.yaml"))


def test_there_are_scenarios():
    assert any(p.name == "quick.yaml" for p in SCENARIOS)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_runs_briefly(path):
    scenario, _ = load_scenario(path)
    specs = expand(scenario)
    if any(spec.scenario.channel_config.backend == "ns3" for spec in specs):
        missing = ns3_missing()
        if missing is not None:
            pytest.skip(f"ns-3 absent: {missing}")
    for spec in (specs[0], specs[-1]):
        row = run_one(spec).run
        assert row["rounds"] >= 1
        assert row["broadcasts_total"] >= 1
