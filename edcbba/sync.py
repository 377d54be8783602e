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
from edcbba.core.consensus import apply_messages_batch
from edcbba.core.convergence import team_converged
from edcbba.core.policy import SendPolicy
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import TeamState
from netsim import Delivery, Radio


@dataclass
class RoundLog:
    """What the monitor saw in one round."""

    broadcasts: int = 0
    changed_agents: int = 0


@dataclass
class SyncMonitor:
    """The global oracle and the termination rule; no agent sees it.

    Attributes:
        convergence_round: the first round whose start state satisfies the oracle.
        broadcasts_to_convergence: broadcasts sent in the rounds before it.
        rounds: the round at whose start the run ended.
    """

    team: TeamState
    termination: str
    quiet_rounds: int
    max_rounds: int
    fixed_rounds: int | None = None
    convergence_round: int | None = None
    broadcasts_to_convergence: int | None = None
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
            self.broadcasts_to_convergence = sum(entry.broadcasts for entry in self.log[:-1])
        self.rounds = r
        return (
            (self.termination == "oracle" and self.convergence_round is not None)
            or (self.termination == "quiet" and self._quiet >= self.quiet_rounds)
            or (self.termination == "rounds" and r >= (self.fixed_rounds or 0))
            or r >= self.max_rounds
        )

    def count_broadcasts(self, n: int) -> None:
        """Agents broadcast ``n`` frames in the current round."""
        self.log[-1].broadcasts += n


@dataclass(frozen=True, slots=True)
class StateMessage:
    """A full state message: row ``sender`` of the team's snapshot taken when it was sent.

    The snapshot arrays are never changed after the round that made them, so many
    messages can share them; the consensus phase then gathers a batch of messages with
    one index operation instead of stacking them one by one.
    """

    snapshot: tuple[np.ndarray, np.ndarray, np.ndarray]
    sender: int

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y_k, z_k, s_k) of the sender."""
        bids, winners, stamps = self.snapshot
        return bids[self.sender], winners[self.sender], stamps[self.sender]


def _gather(batch: list[Delivery]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    snapshot = batch[0].payload.snapshot
    senders = [m.sender for m in batch]
    if all(m.payload.snapshot is snapshot for m in batch):
        return snapshot[0][senders], snapshot[1][senders], snapshot[2][senders]
    rows = [m.payload.arrays() for m in batch]
    return tuple(np.stack([r[n] for r in rows]) for n in range(3))  # type: ignore[return-value]


def apply_arrived(team: TeamState, arrived: Sequence[list[Delivery]]) -> None:
    """Consensus phase: each agent applies its deliveries in order, batched over agents.

    Step q applies every agent's q-th delivery at once; an agent's deliveries stay in
    sender order, and each step is followed by the release of the agents it changed,
    as if each agent applied its messages one by one.
    """
    depth = max((len(d) for d in arrived), default=0)
    for q in range(depth):
        batch = [d[q] for d in arrived if len(d) > q]
        receivers = np.fromiter((m.receiver for m in batch), dtype=np.int64, count=len(batch))
        senders = np.fromiter((m.sender for m in batch), dtype=np.int64, count=len(batch))
        bids_k, winners_k, stamps_k = _gather(batch)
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
        )
        for receiver in touched:
            release_outbid(team.agents[receiver])


def sync_team(
    env: simpy.Environment,
    team: TeamState,
    radios: Sequence[Radio],
    score: TimeDiscountedReward,
    policies: Sequence[SendPolicy],
    bundle_size: int,
    round_s: float,
    message_bytes: int,
    monitor: SyncMonitor,
):
    """The team in lock-step rounds: consensus, bundles, oracle, sends, wait."""
    n_agents = len(team.agents)
    last_bids, last_winners = team.winning_bids.copy(), team.winners.copy()
    round_index = 0
    while True:
        if round_index == 0:
            dirty = np.ones(n_agents, dtype=bool)
        else:
            bids_before, winners_before = team.winning_bids.copy(), team.winners.copy()
            apply_arrived(team, [radio.take_arrived() for radio in radios])
            dirty = np.any(team.winning_bids != bids_before, axis=1) | np.any(
                team.winners != winners_before, axis=1
            )
        # Bundle building depends only on y, z and the bundle: unchanged, it adds nothing.
        for i in np.flatnonzero(dirty):
            build_bundle(team.agents[i], score, bundle_size)
        changed = np.any(team.winning_bids != last_bids, axis=1) | np.any(
            team.winners != last_winners, axis=1
        )
        if changed.any():
            # New arrays, never mutated: sent payloads may keep views of their rows.
            last_bids, last_winners = team.winning_bids.copy(), team.winners.copy()
        if monitor.close_round(int(np.count_nonzero(changed))):
            return
        sent = 0
        snapshot = None
        for i, radio in enumerate(radios):
            if policies[i].should_send(bool(changed[i]), round_index):
                if snapshot is None:
                    snapshot = (last_bids, last_winners, team.timestamps.copy())
                radio.send(StateMessage(snapshot, i), message_bytes)
                sent += 1
        monitor.count_broadcasts(sent)
        yield env.timeout(round_s)
        round_index += 1
