"""ED-CBBA plus a full broadcast whenever ``period_rounds`` rounds passed without one."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from edcbba.protocols.base import MAX_PERIOD, Observation, Protocol, Send, is_round_count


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
        if not is_round_count(self.period_rounds):
            raise ValueError(
                f"period_rounds = {self.period_rounds!r:.80}: must be an integer in "
                f"[1, {MAX_PERIOD}]"
            )

    def new_state(self) -> HeartbeatState:  # noqa: D102
        return HeartbeatState()

    def decide(self, obs: Observation, state: HeartbeatState) -> Send:  # noqa: D102
        if obs.changed or obs.round_index - state.last_full >= self.period_rounds:
            state.last_full = obs.round_index
            return Send.FULL
        return Send.NOTHING

    def next_decision(self, state: HeartbeatState) -> int | None:  # noqa: D102
        return state.last_full + self.period_rounds
