"""The golden cases: which shipped scenarios, which of their runs, which tables."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from edcbba.experiment import expand
from edcbba.run import run_one
from edcbba.scenario import load_scenario

SCENARIOS = Path(__file__).parents[2] / "scenarios"

#: case name -> (scenario file, replicates kept, sweep filter on the run's swept values).
CASES: dict[str, tuple[str, int, dict[str, Any]]] = {
    "quick": ("quick.yaml", 2, {}),
    "channel-csma": ("channel-csma.yaml", 1, {}),
    "async-loss": ("async-loss.yaml", 1, {"channel.loss.p": 0.1}),
}

#: Columns that measure the machine, not the run.
UNPINNED = ("wall_time_s",)


def golden_rows(name: str) -> dict[str, list[dict[str, Any]]]:
    """Run the case's runs now and return their runs and assignments rows."""
    file, replicates, where = CASES[name]
    scenario, _ = load_scenario(SCENARIOS / file)
    runs, assignments = [], []
    for spec in expand(scenario):
        swept = dict(spec.swept)
        if spec.replicate >= replicates or any(swept.get(k) != v for k, v in where.items()):
            continue
        result = run_one(spec)
        runs.append({k: v for k, v in result.run.items() if k not in UNPINNED})
        assignments.extend(result.assignments)
    return {"runs": runs, "assignments": assignments}
