"""ED-CBBA plus a full broadcast whenever ``period_rounds`` rounds passed without one."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from edcbba.protocols.base import Observation, Protocol, Send


@dataclass
class HeartbeatState:
    """One agent's heartbeat timer: the round of its last full message."""

    last_full: int = -(10**9)


@dataclass(frozen=True)
class Heartbeat(Protocol):
    """ED-CBBA + a full message every ``period_rounds`` rounds of silence."""

    name: ClassVar[str] = "ed-cbba-heartbeat"
    summary: ClassVar[str] = "ED-CBBA + full state every period_rounds rounds of silence"
    period_rounds: int = 3

    def __post_init__(self) -> None:
        if not isinstance(self.period_rounds, int) or self.period_rounds < 1:
            raise ValueError(f"period_rounds = {self.period_rounds!r}: must be an integer >= 1")

    def new_state(self) -> HeartbeatState:  # noqa: D102
        return HeartbeatState()

    def decide(self, obs: Observation, state: HeartbeatState) -> Send:  # noqa: D102
        if obs.changed or obs.round_index - state.last_full >= self.period_rounds:
            state.last_full = obs.round_index
            return Send.FULL
        return Send.NOTHING

    def next_decision(self, state: HeartbeatState) -> int | None:  # noqa: D102
        return state.last_full + self.period_rounds
