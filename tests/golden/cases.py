"""The golden cases: which shipped scenarios, which of their runs, which tables."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import yaml

from edcbba.experiment import expand
from edcbba.run import run_one
from edcbba.scenario import load_scenario
from edcbba.schema import MACHINE_MEASURES

SCENARIOS = Path(__file__).parents[2] / "scenarios"

#: case name -> (scenario file, replicates kept, sweep filter on the run's swept values).
CASES: dict[str, tuple[str, int, dict[str, Any]]] = {
    "quick": ("quick.yaml", 2, {}),
    "channel-csma": ("channel-csma.yaml", 1, {}),
    "async-loss": ("async-loss.yaml", 1, {"channel.loss.p": 0.1}),
    "channel-sinr": ("channel-sinr.yaml", 1, {}),
    # The presets' SINR thresholds of before the error-rate models: these rows were
    # made before those models existed and must never change.
    "channel-sinr-threshold": ("channel-sinr.yaml", 1, {}),
    "channel-802154-threshold": ("channel-802154.yaml", 1, {}),
}

#: case name -> channel sections (phy, mac) written over the scenario's channel: the
#: settings of before the error-rate models, the 802.15.4 interframe spacing and
#: ns-3's CCA sampling.
PHY_OVERRIDES: dict[str, dict[str, dict[str, Any]]] = {
    "channel-sinr-threshold": {"phy": {"error_model": "threshold", "sinr_threshold_db": 4.0}},
    "channel-802154-threshold": {
        "phy": {"error_model": "threshold", "sinr_threshold_db": 2.0},
        "mac": {"sifs_s": 0.0, "lifs_s": 0.0, "cca_samples": "window"},
    },
}

#: Columns that measure the machine, not the run.
UNPINNED = MACHINE_MEASURES


def golden_rows(name: str) -> dict[str, list[dict[str, Any]]]:
    """Run the case's runs now and return their runs and assignments rows."""
    file, replicates, where = CASES[name]
    path = SCENARIOS / file
    if name in PHY_OVERRIDES:
        mapping = yaml.safe_load(path.read_text())
        channel = mapping.setdefault("channel", {})
        for section, values in PHY_OVERRIDES[name].items():
            channel[section] = {**channel.get(section, {}), **values}
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / file
            path.write_text(yaml.safe_dump(mapping))
            scenario, _ = load_scenario(path)
    else:
        scenario, _ = load_scenario(path)
    runs, assignments = [], []
    for spec in expand(scenario):
        swept = dict(spec.swept)
        if spec.replicate >= replicates or any(swept.get(k) != v for k, v in where.items()):
            continue
        result = run_one(spec)
        runs.append({k: v for k, v in result.run.items() if k not in UNPINNED})
        assignments.extend(result.assignments)
    return {"runs": runs, "assignments": assignments}
