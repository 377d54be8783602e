"""ED-CBBA (Eq. 6 of the ED-CBBA paper): a full message only when y or z changed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from edcbba.protocols.base import Observation, Protocol, Send


@dataclass(frozen=True)
class SendOnChange(Protocol):
    """ED-CBBA (Eq. 6): broadcast iff y_i(t) != y_i(t-1) or z_i(t) != z_i(t-1).

    An agent broadcasts whenever its state changes, so "the previous round's state" is
    also the last state it broadcast. On a lossy channel a lost message is never
    repeated, so this protocol can stall short of agreement.
    """

    name: ClassVar[str] = "ed-cbba"
    summary: ClassVar[str] = "ED-CBBA (the paper's Eq. 6): full state only when y or z changed"

    def decide(self, obs: Observation, state: Any = None) -> Send:  # noqa: D102
        return Send.FULL if obs.changed else Send.NOTHING

    def decide_round(self, changed: np.ndarray) -> np.ndarray:
        """Sync mode: a full message from every agent that changed."""
        return np.where(changed, Send.FULL, Send.NOTHING).astype(np.int64)
