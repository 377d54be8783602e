"""ED-CBBA plus a repeat when a neighbour's message shows it missed the last broadcast."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from edcbba.protocols.base import Observation, Protocol, Send
from edcbba.protocols.features import (
    AsyncEvidence,
    AsyncFeatures,
    NoPruning,
    SentHistory,
    SyncFeatures,
)


@dataclass(frozen=True)
class SendOnChangeOrStale(Protocol):
    """ED-CBBA + a full message again on evidence of a stale neighbour."""

    name: ClassVar[str] = "ed-cbba-stale"
    summary: ClassVar[str] = (
        "ED-CBBA + full state again when a neighbour's message shows it missed ours"
    )

    def decide(self, obs: Observation, state: Any = None) -> Send:  # noqa: D102
        return Send.FULL if obs.changed or obs.stale_neighbour else Send.NOTHING

    def sync_features(self, n_agents: int) -> SyncFeatures:  # noqa: D102
        return SyncFeatures(SentHistory(n_agents), NoPruning())

    def async_features(self) -> AsyncFeatures:  # noqa: D102
        return AsyncFeatures(AsyncEvidence())
