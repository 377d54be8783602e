"""CBBA (Choi, Brunet & How 2009): every agent broadcasts its full state every round."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from edcbba.protocols.base import Observation, Protocol, Send


@dataclass(frozen=True)
class AlwaysSend(Protocol):
    """CBBA: a full message every round (async mode: whenever the ACBBA rules ask)."""

    name: ClassVar[str] = "cbba"
    summary: ClassVar[str] = "CBBA: every agent broadcasts its full state every round"

    def decide(self, obs: Observation, state: Any = None) -> Send:  # noqa: D102
        return Send.FULL if obs.rebroadcast or obs.changed else Send.NOTHING

    def decide_round(self, changed: np.ndarray) -> np.ndarray:
        """Sync mode: every agent a full message (``rebroadcast`` is always true there)."""
        return np.full(changed.shape, Send.FULL, dtype=np.int64)
