"""What every protocol shares: the send decision, what an agent observes, the base class.

A protocol is a frozen dataclass of its parameters, one object for the whole team. What
changes as a run goes on (a heartbeat's last send, a digest timer) is each agent's own
state, made by `Protocol.new_state` and passed to `Protocol.decide`. The drivers
(`edcbba.sync`, `edcbba.asyncmode`) ask the protocol for the extra work it needs done
each round or after each event (`Protocol.sync_features`, `Protocol.async_features`);
by default it needs none.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from edcbba.protocols.features import AsyncFeatures, SyncFeatures

__all__ = ["MAX_PERIOD", "Observation", "Protocol", "Send", "is_round_count"]

#: Longest period, in rounds, a protocol parameter takes (a run's round limit).
MAX_PERIOD = 1_000_000


def is_round_count(value: object) -> bool:
    """An integer number of rounds in ``[1, MAX_PERIOD]`` (``true`` is not a number)."""
    return type(value) is int and 1 <= value <= MAX_PERIOD


class Send(enum.IntEnum):
    """What an agent puts on the air this time."""

    NOTHING = 0
    FULL = 1
    DIGEST = 2


@dataclass(slots=True)
class Observation:
    """What an agent knows when it decides whether to send.

    Attributes:
        round_index: the round (sync) or the elapsed time in rounds of ``round_s``
            (async).
        changed: its winning bids or winners differ from when it last decided.
        stale_neighbour: a full message it just applied shows the sender had not
            received what this agent last broadcast (that information would still
            change the sender's view). Computed only for protocols whose features
            include stale evidence.
        digest_mismatch: a digest it just received differs from its own state's.
        covered_relay: it changed only by adopting what some neighbours broadcast, and
            every neighbour it knows of is a neighbour of each of them (so, barring
            loss, already has it): the self-pruning rule of flooding.
        rebroadcast: the consensus rules ask for a rebroadcast. Always true in sync mode
            (CBBA sends every round); in async mode, ACBBA's table decides.
        digest_match: it heard digests and every one equalled its own state's.
        consistent_from: the senders of the messages it heard this time whose state
            equals its own (digests, and full messages: acknowledgement by overhearing),
            if the protocol's features overhear; else empty.
    """

    round_index: int
    changed: bool
    stale_neighbour: bool = False
    digest_mismatch: bool = False
    covered_relay: bool = False
    rebroadcast: bool = True
    digest_match: bool = False
    consistent_from: frozenset[int] = frozenset()


@dataclass(frozen=True)
class Protocol:
    """Base of the protocols; each subclass sets ``name`` and ``summary`` and decides."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""

    def new_state(self) -> Any:
        """One agent's timers, fresh at the start of a run (None if it keeps none)."""
        return None

    def decide(self, obs: Observation, state: Any) -> Send:
        """What to send now; may update the agent's ``state``."""
        raise NotImplementedError

    def decide_round(self, changed: np.ndarray) -> np.ndarray | None:
        """Every agent's sync-mode `decide` at once, for a protocol that reads only this.

        ``changed``: per agent, `Observation.changed`. A protocol that keeps no timers
        and whose sync decision reads nothing else of its observation (``rebroadcast``
        is always true in sync mode) returns each agent's `Send`; None (the default):
        the driver asks each agent.
        """
        return None

    def next_decision(self, state: Any) -> int | None:
        """The round at which the agent wants to decide again even if nothing arrives.

        Its timers, in async mode; None if it only reacts to messages.
        """
        return None

    def sync_features(self, n_agents: int) -> SyncFeatures:
        """The per-round work the sync driver does for this protocol."""
        return SyncFeatures.none(n_agents)

    def async_features(self) -> AsyncFeatures:
        """The per-agent work the async driver does for this protocol."""
        return AsyncFeatures.none()
