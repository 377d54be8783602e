"""A run specification: everything that determines one run, and its random streams."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from edcbba.scenario import Scenario

__all__ = ["STREAMS", "RunSpec", "replicate_streams"]

#: Purposes of the random streams of a replicate, in spawn order. New ones go at the end.
STREAMS = ("agents", "tasks", "channel", "algorithm")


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
        text = json.dumps({"run": data, "replicate": self.replicate}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def replicate_streams(seed: int, replicate: int) -> dict[str, np.random.Generator]:
    """One generator per purpose for a replicate, the same whatever else is swept."""
    root = np.random.SeedSequence(seed, spawn_key=(replicate,))
    return {
        name: np.random.default_rng(child)
        for name, child in zip(STREAMS, root.spawn(len(STREAMS)), strict=True)
    }
