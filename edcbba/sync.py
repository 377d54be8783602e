"""Synchronous mode: lock-step rounds of consensus, bundle building and sending, on SimPy.

At the start of round r every agent applies the messages that reached it during the
rounds before (in sender order), releases what it was outbid on, and rebuilds its
bundle; the monitor then checks the oracle and the termination rule; then each agent
asks its send policy whether to broadcast, and the medium carries the frames. A message
that arrives after its round has ended is applied at the start of the next round.

In lock-step every agent wakes at the same instants and waits for the same barrier, so
one process drives the round for the whole team: the consensus phase is batched over
receivers (each receiver's messages stay sequential, in sender order), which is the
same computation as one process per agent, without the barrier's events.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import simpy

from edcbba.core.bundle import build_bundle, release_outbid
from edcbba.core.consensus import apply_messages_batch, would_change
from edcbba.core.convergence import team_converged
from edcbba.core.policy import Observation, Protocol, Send
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import TeamState
from edcbba.messages import MessageSizes, state_digest
from netsim import Delivery, Radio


@dataclass
class RoundLog:
    """What the monitor saw in one round."""

    broadcasts: int = 0
    digests: int = 0
    bytes_sent: int = 0
    changed_agents: int = 0


@dataclass
class SyncMonitor:
    """The global oracle and the termination rule; no agent sees it.

    Attributes:
        convergence_round: the first round whose start state satisfies the oracle.
        rounds: the round at whose start the run ended.
    """

    team: TeamState
    termination: str
    quiet_rounds: int
    max_rounds: int
    fixed_rounds: int | None = None
    convergence_round: int | None = None
    rounds: int = 0
    log: list[RoundLog] = field(default_factory=list)
    _quiet: int = 0

    def close_round(self, changed_agents: int) -> bool:
        """Every agent has its consensus and bundle for this round; should the run stop?"""
        r = len(self.log)
        self.log.append(RoundLog(changed_agents=changed_agents))
        self._quiet = 0 if changed_agents else self._quiet + 1
        team = self.team
        if self.convergence_round is None and team_converged(
            team.winning_bids, team.winners, team.agents
        ):
            self.convergence_round = r
        self.rounds = r
        return (
            (self.termination == "oracle" and self.convergence_round is not None)
            or (self.termination == "quiet" and self._quiet >= self.quiet_rounds)
            or (self.termination == "rounds" and r >= (self.fixed_rounds or 0))
            or r >= self.max_rounds
        )

    round_s: float = 1.0

    @property
    def convergence_time_s(self) -> float | None:
        """Start of the first agreed round."""
        r = self.convergence_round
        return None if r is None else r * self.round_s

    def count_sent(self, full: int, digests: int, bytes_sent: int) -> None:
        """Frames the agents put on the air in the current round."""
        entry = self.log[-1]
        entry.broadcasts += full
        entry.digests += digests
        entry.bytes_sent += bytes_sent

    def totals(self, upto: int | None = None) -> dict[str, int]:
        """Full broadcasts, digests and bytes sent in the rounds before ``upto`` (all if None)."""
        entries = self.log if upto is None else self.log[:upto]
        return {
            "broadcasts": sum(e.broadcasts for e in entries),
            "digests": sum(e.digests for e in entries),
            "bytes": sum(e.bytes_sent for e in entries),
        }


@dataclass(frozen=True, slots=True)
class StateMessage:
    """A full state message: row ``sender`` of the team's snapshot taken when it was sent.

    The snapshot arrays are never changed after the round that made them, so many
    messages can share them; the consensus phase then gathers a batch of messages with
    one index operation instead of stacking them one by one.
    """

    snapshot: tuple[np.ndarray, np.ndarray, np.ndarray]
    sender: int
    round_index: int
    neighbours: np.ndarray | None = None

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y_k, z_k, s_k) of the sender."""
        bids, winners, stamps = self.snapshot
        return bids[self.sender], winners[self.sender], stamps[self.sender]


@dataclass(frozen=True, slots=True)
class DigestMessage:
    """A digest beacon: the hash of the sender's (y, z) when it was sent."""

    sender: int
    digest: int
    round_index: int


def _stack(messages: Sequence[StateMessage]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y, z, s) of several full messages as (B, ...) arrays, one index per shared snapshot."""
    groups: dict[int, tuple[tuple, list[int], list[int]]] = {}
    for n, message in enumerate(messages):
        entry = groups.setdefault(id(message.snapshot), (message.snapshot, [], []))
        entry[1].append(n)
        entry[2].append(message.sender)
    if len(groups) == 1:
        snapshot, _, senders = next(iter(groups.values()))
        return snapshot[0][senders], snapshot[1][senders], snapshot[2][senders]
    first = messages[0].snapshot
    out = tuple(np.empty((len(messages), *a.shape[1:]), dtype=a.dtype) for a in first)
    for snapshot, positions, senders in groups.values():
        for n in range(3):
            out[n][positions] = snapshot[n][senders]
    return out  # type: ignore[return-value]


@dataclass
class SentHistory:
    """Each agent's last two full broadcasts, to test what a neighbour had received."""

    n_agents: int
    last: list[StateMessage | None] = field(init=False)
    previous: list[StateMessage | None] = field(init=False)

    def __post_init__(self) -> None:
        self.last = [None] * self.n_agents
        self.previous = [None] * self.n_agents

    def record(self, message: StateMessage) -> None:
        """An agent broadcast ``message``."""
        self.previous[message.sender] = self.last[message.sender]
        self.last[message.sender] = message

    def before(self, agent: int, round_index: int) -> StateMessage | None:
        """The agent's last full broadcast made in a round before ``round_index``."""
        for message in (self.last[agent], self.previous[agent]):
            if message is not None and message.round_index < round_index:
                return message
        return None


def _stale_senders(
    batch: list[Delivery], history: SentHistory, break_ties: bool = False
) -> np.ndarray:
    """Per delivery: does the sender's message show it missed the receiver's last broadcast?

    The sender built its message after applying what reached it in earlier rounds; if
    the receiver's last broadcast from before then would still change the sender's view,
    that broadcast did not reach it.
    """
    pairs = [(n, history.before(d.receiver, d.payload.round_index)) for n, d in enumerate(batch)]
    pairs = [(n, mine) for n, mine in pairs if mine is not None]
    stale = np.zeros(len(batch), dtype=bool)
    if not pairs:
        return stale
    theirs = _stack([batch[n].payload for n, _ in pairs])
    ours = _stack([mine for _, mine in pairs])
    moved = would_change(
        np.array([batch[n].sender for n, _ in pairs]),
        np.array([batch[n].receiver for n, _ in pairs]),
        *theirs,
        *ours,
        break_ties,
    )
    stale[[n for n, _ in pairs]] = moved
    return stale


def apply_arrived(
    team: TeamState,
    arrived: Sequence[list[Delivery]],
    history: SentHistory | None = None,
    causes: list[list[Delivery]] | None = None,
    break_ties: bool = False,
) -> np.ndarray:
    """Consensus phase: each agent applies its full messages in order, batched over agents.

    Step q applies every agent's q-th message at once; an agent's messages stay in
    sender order, and each step is followed by the release of the agents it changed,
    as if each agent applied its messages one by one.

    Returns:
        Per agent: whether a message it applied showed a stale neighbour (only when
        ``history`` is given; all False otherwise). If ``causes`` is given, the
        deliveries that changed each agent's view are appended to ``causes[agent]``.
    """
    stale = np.zeros(len(team.agents), dtype=bool)
    depth = max((len(d) for d in arrived), default=0)
    for q in range(depth):
        batch = [d[q] for d in arrived if len(d) > q]
        receivers = np.fromiter((m.receiver for m in batch), dtype=np.int64, count=len(batch))
        senders = np.fromiter((m.sender for m in batch), dtype=np.int64, count=len(batch))
        bids_k, winners_k, stamps_k = _stack([d.payload for d in batch])
        if history is not None:
            stale[receivers[_stale_senders(batch, history, break_ties)]] = True
        touched = apply_messages_batch(
            team.winning_bids,
            team.winners,
            team.timestamps,
            receivers,
            senders,
            bids_k,
            winners_k,
            stamps_k,
            np.fromiter((m.arrival_s for m in batch), dtype=np.float64, count=len(batch)),
            break_ties,
        )
        for receiver in touched:
            release_outbid(team.agents[receiver])
        if causes is not None and touched.size:
            by_receiver = {m.receiver: m for m in batch}
            for receiver in touched:
                causes[receiver].append(by_receiver[int(receiver)])
    return stale


def _covered_relays(
    team: TeamState,
    changed: np.ndarray,
    last_bids: np.ndarray,
    last_winners: np.ndarray,
    causes: list[list[Delivery]],
    heard: np.ndarray,
) -> np.ndarray:
    """Per agent: changed only by adopting others' broadcasts that all its neighbours heard.

    Own bids (tasks the agent holds or held) always count as news. Otherwise the change
    came from the messages in ``causes``; it is covered if every neighbour the agent
    knows of is a neighbour (by that sender's own report) of every one of those senders.
    """
    covered = np.zeros(len(team.agents), dtype=bool)
    for i in np.flatnonzero(changed):
        senders = causes[i]
        if not senders:
            continue
        mine = (team.winners[i] == i) | (last_winners[i] == i)
        moved = (team.winners[i] != last_winners[i]) | (team.winning_bids[i] != last_bids[i])
        if np.any(mine & moved):
            continue
        # Only entries taken as they were sent: a reset, or a mix of entries that no
        # message carried, is this agent's own news.
        carried = np.zeros(moved.shape, dtype=bool)
        for message in senders:
            bids_k, winners_k, _ = message.payload.arrays()
            carried |= (winners_k == team.winners[i]) & (bids_k == team.winning_bids[i])
        if np.any(moved & ~carried):
            continue
        ok = True
        for message in senders:
            # Every other neighbour must have heard this sender (a neighbour that is
            # itself one of the senders has its own news, not the others').
            others = heard[i].copy()
            others[message.sender] = False
            reported = message.payload.neighbours
            if reported is None or np.any(others & ~reported):
                ok = False
                break
        covered[i] = ok
    return covered


def sync_team(
    env: simpy.Environment,
    team: TeamState,
    radios: Sequence[Radio],
    score: TimeDiscountedReward,
    policies: Sequence[Protocol],
    bundle_size: int,
    round_s: float,
    sizes: MessageSizes,
    monitor: SyncMonitor,
):
    """The team in lock-step rounds: consensus, bundles, oracle, sends, wait."""
    n_agents = len(team.agents)
    evidence = policies[0].uses_evidence
    history = SentHistory(n_agents) if evidence else None
    pruning = policies[0].uses_pruning
    break_ties = policies[0].breaks_ties
    # heard[i, k]: agent i has received something from k, so knows k as a neighbour.
    heard = np.zeros((n_agents, n_agents), dtype=bool)
    last_bids, last_winners = team.winning_bids.copy(), team.winners.copy()
    round_index = 0
    while True:
        stale = np.zeros(n_agents, dtype=bool)
        mismatch = np.zeros(n_agents, dtype=bool)
        matched = np.zeros(n_agents, dtype=bool)
        if round_index == 0:
            dirty = np.ones(n_agents, dtype=bool)
            digests_heard: list[list[DigestMessage]] = [[] for _ in range(n_agents)]
        else:
            bids_before, winners_before = team.winning_bids.copy(), team.winners.copy()
            arrived = [radio.take_arrived() for radio in radios]
            full = [[d for d in a if isinstance(d.payload, StateMessage)] for a in arrived]
            digests_heard = [
                [d.payload for d in a if isinstance(d.payload, DigestMessage)] for a in arrived
            ]
            if pruning:
                for i, deliveries in enumerate(arrived):
                    heard[i, [d.sender for d in deliveries]] = True
            causes: list[list[Delivery]] = [[] for _ in range(n_agents)]
            stale = apply_arrived(
                team, full, history, causes if pruning else None, break_ties
            )
            dirty = np.any(team.winning_bids != bids_before, axis=1) | np.any(
                team.winners != winners_before, axis=1
            )
        # Bundle building depends only on y, z and the bundle: unchanged, it adds nothing.
        for i in np.flatnonzero(dirty):
            build_bundle(team.agents[i], score, bundle_size)
        changed = np.any(team.winning_bids != last_bids, axis=1) | np.any(
            team.winners != last_winners, axis=1
        )
        covered = (
            _covered_relays(team, changed, last_bids, last_winners, causes, heard)
            if pruning and round_index > 0
            else np.zeros(n_agents, dtype=bool)
        )
        if changed.any():
            # New arrays, never mutated: sent payloads may keep views of their rows.
            last_bids, last_winners = team.winning_bids.copy(), team.winners.copy()
        for i, beacons in enumerate(digests_heard):
            if beacons:
                own = state_digest(team.winning_bids[i], team.winners[i])
                mismatch[i] = any(m.digest != own for m in beacons)
                matched[i] = not mismatch[i]
        if monitor.close_round(int(np.count_nonzero(changed))):
            return
        full_sent = digests_sent = bytes_sent = 0
        snapshot = None
        for i, radio in enumerate(radios):
            action = policies[i].decide(
                Observation(
                    round_index,
                    bool(changed[i]),
                    bool(stale[i]),
                    bool(mismatch[i]),
                    bool(covered[i]),
                    digest_match=bool(matched[i]),
                )
            )
            if action == Send.FULL:
                if snapshot is None:
                    snapshot = (last_bids, last_winners, team.timestamps.copy())
                message = StateMessage(
                    snapshot, i, round_index, heard[i].copy() if pruning else None
                )
                radio.send(message, sizes.full)
                if history is not None:
                    history.record(message)
                full_sent += 1
                bytes_sent += sizes.full
            elif action == Send.DIGEST:
                digest = state_digest(team.winning_bids[i], team.winners[i])
                radio.send(DigestMessage(i, digest, round_index), sizes.digest)
                digests_sent += 1
                bytes_sent += sizes.digest
        monitor.count_sent(full_sent, digests_sent, bytes_sent)
        yield env.timeout(round_s)
        round_index += 1
