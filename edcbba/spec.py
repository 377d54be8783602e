"""A run specification: everything that determines one run, and its random streams."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from edcbba.scenario import Scenario
from edcbba.scenario_hetero import ordered_types

__all__ = ["LATER_DEFAULTS", "STREAMS", "RunSpec", "replicate_streams"]

_MOBILITY_PARAMS = (
    "speed_min_mps", "speed_max_mps", "pause_s", "mean_speed_mps", "speed_sigma_mps",
    "heading_sigma_rad", "alpha", "step_s", "samples",
)  # fmt: skip

#: Purposes of the random streams of a replicate, in spawn order. New ones go at the end.
STREAMS = ("agents", "tasks", "channel", "algorithm", "mobility", "events")

#: Keys added after results were stored, with the value that means "as before": left
#: out of the hash at that value, so stored results keep their ids (and a stored
#: scenario without them is the same scenario, `edcbba.store`).
LATER_DEFAULTS = (
    (("mission",), None),
    (("events",), []),
    (("algorithm", "failure_timeout_s"), None),
    (("world", "tasks", "earliest_s"), None),
    (("world", "tasks", "deadline_s"), None),
    (("world", "agents", "types"), None),
    (("world", "agents", "available_s"), 0.0),
    (("world", "tasks", "types"), None),
    (("world", "tasks", "window_s"), None),
    (("world", "compatibility"), None),
    (("algorithm", "time_agents"), False),
)


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run.

    Attributes:
        scenario: the scenario with this run's sweep values applied (no sweep left).
        replicate: replicate index; selects the random streams.
        swept: the sweep values of this run, dotted key -> value.
        index: position in the batch, for ordering.
    """

    scenario: Scenario
    replicate: int
    swept: tuple[tuple[str, Any], ...] = ()
    index: int = 0

    @property
    def run_id(self) -> str:
        """A stable hash of every parameter of the run and its replicate."""
        data = self.scenario.model_dump(mode="json", exclude={"name", "replicates", "sweep"})
        # Static agents, the default, hash as before mobility existed: stored results
        # keep their ids.
        agents = data["world"]["agents"]
        if agents.get("mobility") == {"model": "static", **dict.fromkeys(_MOBILITY_PARAMS)}:
            del agents["mobility"]
        for path, default in LATER_DEFAULTS:
            *parents, last = path
            node = data
            for part in parents:
                node = node[part]
            if node.get(last, default) == default:
                node.pop(last, None)
        text = json.dumps({"run": ordered_types(data), "replicate": self.replicate}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def replicate_streams(seed: int, replicate: int) -> dict[str, np.random.Generator]:
    """One generator per purpose for a replicate, the same whatever else is swept."""
    root = np.random.SeedSequence(seed, spawn_key=(replicate,))
    return {
        name: np.random.default_rng(child)
        for name, child in zip(STREAMS, root.spawn(len(STREAMS)), strict=True)
    }
