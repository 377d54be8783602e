"""The extra work some protocols need from the drivers, as objects chosen once per run.

Two features exist, each with a do-nothing default so that the drivers never test
which protocol runs:

- Stale evidence: remember what each agent last broadcast and, when a neighbour's
  message arrives, tell whether that neighbour evidently missed it (the information
  would still change its view). `SentHistory` in sync mode,
  `AsyncEvidence` per agent in async mode.
- Relay pruning (sync mode): track whom each agent has heard, carry that neighbour set
  in each full message, and flag an agent whose change only relays what every
  neighbour already heard (`RelayPruning`, rule in `covered_relays`).

Plus two switches: ``break_ties`` (consensus takes the sender's entry where equal
timestamps would deadlock two views, sync mode) and ``vouches`` (async mode: an agent
stamps its own standing bids with the sending time).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from edcbba.core.acbba import CONFIRM, RESET, UPDATE, acbba_decide
from edcbba.core.state import TeamState
from edcbba.messages import AsyncState, DeliveredStates, StateMessage

__all__ = [
    "AsyncEvidence",
    "AsyncFeatures",
    "NoAsyncEvidence",
    "NoEvidence",
    "NoPruning",
    "RelayPruning",
    "SentHistory",
    "SyncFeatures",
    "covered_relays",
]


# Stale evidence, sync mode ------------------------------------------------------------


class NoEvidence:
    """No stale evidence: nothing is remembered, no neighbour is ever stale."""

    def stale(self, states: DeliveredStates | None, n_agents: int, break_ties: bool) -> np.ndarray:
        """Per agent: did a message it received show a stale neighbour? Never."""
        return np.zeros(n_agents, dtype=bool)

    def sent(self, message: StateMessage) -> None:
        """An agent broadcast ``message``: nothing to remember."""


@dataclass
class SentHistory(NoEvidence):
    """Each agent's last two full broadcasts, to test what a neighbour had received.

    Kept as rows (``rows``: (y, z, s), the row of agent i's slot n at n N_a + i;
    ``newest`` the slot of its last, ``sent_in`` each slot's round), so that the test
    reads them where they are.
    """

    n_agents: int
    rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(init=False, default=None)
    newest: np.ndarray = field(init=False)
    sent_in: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.newest = np.zeros(self.n_agents, dtype=np.int64)
        # The round of each slot's broadcast (none yet: never before any round).
        self.sent_in = np.full((2, self.n_agents), np.iinfo(np.int64).max, dtype=np.int64)

    def sent(self, message: StateMessage) -> None:
        """An agent broadcast ``message``."""
        agent = message.sender
        arrays = message.arrays()
        if self.rows is None:
            self.rows = tuple(np.zeros((2 * self.n_agents, a.shape[0]), a.dtype) for a in arrays)
        slot = 1 - self.newest[agent]
        self.newest[agent] = slot
        self.sent_in[slot, agent] = message.round_index
        for kept, row in zip(self.rows, arrays, strict=True):
            kept[slot * self.n_agents + agent] = row

    def stale(self, states: DeliveredStates | None, n_agents: int, break_ties: bool) -> np.ndarray:
        """Per agent: did a full message it received show the sender missed its last one?

        The sender built its message after applying what reached it in earlier rounds;
        if the receiver's last broadcast from before then would still change the
        sender's view, that broadcast did not reach it. Every delivery in one compiled
        loop, each receiver's deliveries up to the first that shows it
        (`edcbba.core.evidence_kernel.senders_that_would_change`).
        """
        # Imported here: numba's import is heavy, and a run that reads no evidence skips it.
        from edcbba.core.evidence_kernel import senders_that_would_change  # noqa: PLC0415

        stale = np.zeros(n_agents, dtype=bool)
        if states is None or self.rows is None:
            return stale
        receivers, made = states.receivers, states.made_in
        # The receiver's last broadcast from a round before the message's, if any.
        newest = self.newest[receivers]
        slot = np.where(self.sent_in[newest, receivers] < made, newest, 1 - newest)
        has = np.flatnonzero(self.sent_in[slot, receivers] < made)
        if has.size:
            mine = slot[has] * self.n_agents + receivers[has]
            stale = senders_that_would_change(states.senders[has], receivers[has], states.arrays,
                                              states.rows[has], self.rows, mine, break_ties,
                                              n_agents)  # fmt: skip
        return stale


# Relay pruning, sync mode -------------------------------------------------------------


class NoPruning:
    """No relay pruning: full messages carry no neighbour set, nothing is covered."""

    carries_neighbours = False

    def heard(self, arrived: Sequence[Sequence]) -> None:
        """Everything that arrived this round: not tracked."""

    def heard_broadcasts(self, broadcasts: Sequence) -> None:
        """`heard`, from the round's whole broadcasts (`netsim.Broadcast`)."""

    def causes(self, n_agents: int) -> list[list] | None:
        """A list to collect, per agent, the deliveries that changed it; not wanted."""
        return None

    def covered(self, team, changed, last_bids, last_winners, causes) -> np.ndarray:
        """Per agent: is its change a relay every neighbour already heard? Never."""
        return np.zeros(len(team.agents), dtype=bool)

    def neighbours(self, agent: int) -> np.ndarray | None:
        """The neighbour set a full message of ``agent`` carries: none."""
        return None


@dataclass
class RelayPruning(NoPruning):
    """Self-pruning of relays, with the neighbour set carried as a bitmap.

    Attributes:
        heard_from: ``heard_from[i, k]``: agent i has received something from k, so
            knows k as a neighbour.
    """

    n_agents: int
    heard_from: np.ndarray = field(init=False)
    carries_neighbours = True

    def __post_init__(self) -> None:
        self.heard_from = np.zeros((self.n_agents, self.n_agents), dtype=bool)

    def heard(self, arrived: Sequence[Sequence]) -> None:  # noqa: D102
        for i, deliveries in enumerate(arrived):
            self.heard_from[i, [d.sender for d in deliveries]] = True

    def heard_broadcasts(self, broadcasts: Sequence) -> None:  # noqa: D102
        for b in broadcasts:
            self.heard_from[b.receivers, b.sender] = True

    def causes(self, n_agents: int) -> list[list]:  # noqa: D102
        return [[] for _ in range(n_agents)]

    def covered(self, team, changed, last_bids, last_winners, causes) -> np.ndarray:  # noqa: D102
        return covered_relays(team, changed, last_bids, last_winners, causes, self.heard_from)

    def neighbours(self, agent: int) -> np.ndarray:  # noqa: D102
        return self.heard_from[agent].copy()


def covered_relays(
    team: TeamState,
    changed: np.ndarray,
    last_bids: np.ndarray,
    last_winners: np.ndarray,
    causes: list[list],
    heard: np.ndarray,
) -> np.ndarray:
    """Per agent: changed only by adopting others' broadcasts that all its neighbours heard.

    Own bids (tasks the agent holds or held) always count as news. Otherwise the change
    came from the messages in ``causes``; it is covered if every neighbour the agent
    knows of is a neighbour (by that sender's own report) of every one of those senders.
    """
    # Imported here: numba's import is heavy, and a run without pruning skips it.
    from edcbba.core.evidence_kernel import relayed_only  # noqa: PLC0415

    covered = np.zeros(len(team.agents), dtype=bool)
    agents = [i for i in np.flatnonzero(changed).tolist() if causes[i]]
    if not agents:
        return covered
    # Own news, or an entry no message carried as it is now (a reset, or a mix): not
    # covered. The others, if every neighbour heard every one of those senders.
    relayed = relayed_only(agents, team.winning_bids, team.winners, last_bids, last_winners,
                           [causes[i] for i in agents])  # fmt: skip
    for i in np.asarray(agents)[relayed].tolist():
        covered[i] = all(_heard_by_others(message, heard[i]) for message in causes[i])
    return covered


def _heard_by_others(message, heard_row: np.ndarray) -> bool:
    # Every other neighbour must have heard this sender (a neighbour that is itself one
    # of the senders has its own news, not the others').
    others = heard_row.copy()
    others[message.sender] = False
    reported = message.payload.neighbours
    return reported is not None and not np.any(others & ~reported)


@dataclass(frozen=True)
class SyncFeatures:
    """What the sync driver does for a protocol beyond consensus and bundles."""

    evidence: NoEvidence
    pruning: NoPruning
    break_ties: bool = False
    #: Compare each full message heard with the receiver's own state (after consensus):
    #: a full message equal to it counts as a consistent message heard
    #: (`Observation.consistent_heard`), an acknowledgement by overhearing.
    overhears: bool = False

    @classmethod
    def none(cls, n_agents: int) -> SyncFeatures:
        """Plain CBBA / ED-CBBA: no evidence, no pruning, Table 1 as written."""
        return cls(NoEvidence(), NoPruning())


# Async mode ---------------------------------------------------------------------------


class NoAsyncEvidence:
    """No stale evidence in async mode."""

    def sent(self, message: AsyncState) -> None:
        """The agent broadcast ``message``: nothing to remember."""

    def stale(self, index: int, message: AsyncState, frame_s: float, vouched: bool = False) -> bool:
        """Does ``message`` show its sender missed this agent's last broadcast? Never."""
        return False


@dataclass
class AsyncEvidence(NoAsyncEvidence):
    """One agent's last two full broadcasts, tested against each message it applies."""

    history: list[AsyncState] = field(default_factory=list)

    def sent(self, message: AsyncState) -> None:  # noqa: D102
        self.history.append(message)
        del self.history[:-2]

    def stale(self, index: int, message: AsyncState, frame_s: float, vouched: bool = False) -> bool:
        """Does ``message`` show its sender missed this agent's last broadcast?

        The sender built its message after our last broadcast reached it (one frame
        time, ``frame_s``); if that broadcast would still change its view, it never
        arrived. ``vouched``: the agents vouch for their bids (the rules they apply,
        `edcbba.core.acbba.acbba_decide`).
        """
        for mine in reversed(self.history):
            if mine.sent_s + frame_s < message.sent_s:
                actions, _ = acbba_decide(
                    message.sender, index, message.bids, message.winners, message.times,
                    mine.bids, mine.winners, mine.times, vouched,
                )  # fmt: skip
                return bool(np.any(np.isin(actions, (UPDATE, CONFIRM, RESET))))
        return False


@dataclass(frozen=True)
class AsyncFeatures:
    """What the async driver does for a protocol, per agent."""

    evidence: NoAsyncEvidence
    vouches: bool = False

    @classmethod
    def none(cls) -> AsyncFeatures:
        """ACBBA / async ED-CBBA: no evidence, bids sent with their own times."""
        return cls(NoAsyncEvidence())
