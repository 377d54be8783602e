"""Synchronous mode: lock-step rounds of bundle building, sending and consensus, on SimPy.

At the start of round r every agent applies the messages that reached it during round
r-1 (in sender order), releases what it was outbid on, rebuilds its bundle and reports
to the monitor. Once all have reported, the monitor checks the oracle and the
termination rule; then each agent asks its send policy whether to broadcast. A message
that arrives after its round has ended waits for the next round.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import simpy

from edcbba.core.bundle import build_bundle
from edcbba.core.consensus import apply_message
from edcbba.core.convergence import is_converged
from edcbba.core.policy import SendPolicy
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import AgentState
from netsim import Radio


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
        rounds: rounds started when the run ended.
    """

    env: simpy.Environment
    states: list[AgentState]
    termination: str
    quiet_rounds: int
    max_rounds: int
    fixed_rounds: int | None = None
    convergence_round: int | None = None
    broadcasts_to_convergence: int | None = None
    rounds: int = 0
    stopped: bool = False
    log: list[RoundLog] = field(default_factory=list)
    done: simpy.Event = field(init=False)
    _quiet: int = 0
    _reports: int = 0
    _changed: int = 0
    _gate: simpy.Event = field(init=False)

    def __post_init__(self) -> None:
        self.done = self.env.event()
        self._gate = self.env.event()

    def report(self, changed: bool) -> simpy.Event:
        """An agent has finished its round's consensus and bundle; wait for the others.

        Returns:
            An event whose value is True if the run stops now (before anyone sends).
        """
        self._reports += 1
        self._changed += int(changed)
        gate = self._gate
        if self._reports == len(self.states):
            self._close_round()
        return gate

    def count_broadcast(self) -> None:
        """An agent broadcast in the current round."""
        self.log[-1].broadcasts += 1

    def _close_round(self) -> None:
        r = len(self.log)
        self.log.append(RoundLog(changed_agents=self._changed))
        self._quiet = 0 if self._changed else self._quiet + 1
        if self.convergence_round is None and is_converged(self.states):
            self.convergence_round = r
            self.broadcasts_to_convergence = sum(entry.broadcasts for entry in self.log[:-1])
        stop = (
            (self.termination == "oracle" and self.convergence_round is not None)
            or (self.termination == "quiet" and self._quiet >= self.quiet_rounds)
            or (self.termination == "rounds" and r >= (self.fixed_rounds or 0))
            or r >= self.max_rounds
        )
        self.rounds = r
        self.stopped = stop
        self._reports = 0
        self._changed = 0
        gate, self._gate = self._gate, self.env.event()
        gate.succeed(stop)
        if stop:
            self.done.succeed()


def sync_agent(
    env: simpy.Environment,
    state: AgentState,
    radio: Radio,
    score: TimeDiscountedReward,
    policy: SendPolicy,
    bundle_size: int,
    round_s: float,
    message_bytes: int,
    monitor: SyncMonitor,
):
    """One robot in lock-step rounds: consensus, bundle, report, maybe send, wait."""
    last_bids, last_winners = state.winning_bids.copy(), state.winners.copy()
    round_index = 0
    while True:
        dirty = round_index == 0
        for delivery in radio.take_arrived():
            bids, winners, stamps = delivery.payload
            dirty |= apply_message(state, delivery.sender, bids, winners, stamps, delivery.arrival_s)
        if dirty:
            # Bundle building depends only on y, z and the bundle: unchanged, it adds nothing.
            build_bundle(state, score, bundle_size)
        changed = not (
            np.array_equal(state.winning_bids, last_bids)
            and np.array_equal(state.winners, last_winners)
        )
        if changed:
            last_bids, last_winners = state.winning_bids.copy(), state.winners.copy()
        stop = yield monitor.report(changed)
        if stop:
            return
        if policy.should_send(changed, round_index):
            payload = (last_bids, last_winners, state.timestamps.copy())
            radio.send(payload, message_bytes)
            monitor.count_broadcast()
        yield env.timeout(round_s)
        round_index += 1
