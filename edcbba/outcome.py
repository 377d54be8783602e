"""What the drivers are given and what a simulation produced.

`RunContext` is everything the sync and async drivers share (the team, its radios, the
scoring, the protocol, the limits); `Termination` the rule that ends a run. A driver
returns a `RunLog`, and `edcbba.simulate.simulate` wraps it with the final states and
the channel's counters into an `Outcome`, which `edcbba.measure.measure` turns into
results rows.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np
import simpy

from edcbba.core.score import TimeDiscountedReward, World
from edcbba.core.state import AgentState, TeamState
from edcbba.messages import MessageSizes
from edcbba.protocols import Protocol
from netsim import FrameTrace, Port

__all__ = ["AgentClock", "Outcome", "RoundLog", "RunContext", "RunLog", "Sent", "Termination"]


@dataclass(frozen=True)
class Termination:
    """When a run ends, in rounds (async mode: in units of ``round_s``).

    Attributes:
        rule: ``quiet`` (no agent's bids or winners changed for `quiet_rounds`),
            ``oracle`` (at agreement) or ``rounds`` (after `fixed_rounds`).
        quiet_rounds: the quiet window.
        max_rounds: the cap, whatever the rule.
        fixed_rounds: the run length for rule ``rounds``.
    """

    rule: str
    quiet_rounds: int
    max_rounds: int
    fixed_rounds: int | None = None


@dataclass(frozen=True)
class RunContext:
    """What a driver needs to run a team: shared by the sync and async drivers.

    Attributes:
        env: the SimPy environment.
        team: every agent's view, one row per agent.
        radios: each agent's radio, by agent id.
        score: the scoring function bundles are built with.
        protocol: the team's protocol (its parameters; agents keep their own timers).
        bundle_size: K.
        round_s: the length of a round (async mode: the unit of protocol timers).
        sizes: the bytes of a full message and of a digest.
        termination: the rule that ends the run.
        min_interval_s: async mode: the shortest time between two sends of an agent.
        frame_s: async mode: the time a full message takes to reach a neighbour.
        on_round: called with a round index and the team; it may read the team, never
            change it. Sync mode: at every round, once every agent has its consensus and
            bundle for it (before the sends). Async mode: after every change of an
            agent's bids or winners, with the slice floor(now / round_s). None (the
            default): not called.
        channel_counts: the channel's counters so far (`netsim.Channel.counts`); the
            driver reads them at the moment of agreement. None: no channel counters.
        broadcasts: the medium's `netsim.Medium.collect_broadcasts`, where it has one:
            the sync driver may switch the medium to whole broadcasts with it.
        send_each: the medium's `netsim.Medium.send_each`, where it has one: the sync
            driver sends a round's messages with it, in one call.
        clock: sync mode: time each agent's consensus and bundle on its own
            (``algorithm.time_agents``); None (the default): the team is computed in
            bulk and nothing is timed.
    """

    env: simpy.Environment
    team: TeamState
    radios: Sequence[Port]
    score: TimeDiscountedReward
    protocol: Protocol
    bundle_size: int
    round_s: float
    sizes: MessageSizes
    termination: Termination
    min_interval_s: float = 0.0
    frame_s: float = 0.0
    on_round: Callable[[int, TeamState], None] | None = None
    channel_counts: Callable[[], Mapping[str, float | int]] | None = None
    broadcasts: Callable[[], Callable[[], list] | None] | None = None
    clock: AgentClock | None = None
    send_each: Callable[[Sequence[tuple[int, object, int]]], None] | None = None


@dataclass
class AgentClock:
    """The compute time of one agent in one round: its consensus and its bundle.

    The sync driver adds, per round, each agent's wall-clock time for applying the
    messages it received (Table 1 and the release of what it was outbid on) and for
    rebuilding its bundle, each computed for that agent alone. What the protocol does
    besides (stale evidence, relay pruning, the decision to send) and the channel are
    not counted.

    Attributes:
        spent_s: this round's time so far, per agent.
        total_s: the sum of every closed round's per-agent times.
        samples: how many (agent, round) times `total_s` sums.
        max_s: the largest of them.
    """

    spent_s: np.ndarray
    total_s: float = 0.0
    samples: int = 0
    max_s: float = 0.0

    @classmethod
    def start(cls, n_agents: int) -> AgentClock:
        """A clock for ``n_agents`` agents, nothing counted yet."""
        return cls(np.zeros(n_agents))

    def close_round(self, live: np.ndarray | None = None) -> None:
        """The round's work is done: count each (live) agent's time, start the next."""
        spent = self.spent_s if live is None else self.spent_s[live]
        if spent.size:
            self.total_s += float(spent.sum())
            self.samples += int(spent.size)
            self.max_s = max(self.max_s, float(spent.max()))
        self.spent_s[:] = 0.0

    def summary(self) -> tuple[float, float] | None:
        """(mean, max) seconds of one agent's round; None before any round."""
        if not self.samples:
            return None
        return self.total_s / self.samples, self.max_s


@dataclass
class RoundLog:
    """What was sent, and how many agents changed, in one round."""

    broadcasts: int = 0
    digests: int = 0
    bytes_sent: int = 0
    changed_agents: int = 0


@dataclass(frozen=True)
class Sent:
    """Counts of what the agents sent over some stretch of a run.

    Attributes:
        broadcasts: full messages.
        digests: digest beacons.
        bytes: message bytes of both kinds (headers excluded).
    """

    broadcasts: int
    digests: int
    bytes: int

    @classmethod
    def of(cls, entries: Sequence[RoundLog]) -> Sent:
        """The sums over some rounds' logs."""
        return cls(
            sum(e.broadcasts for e in entries),
            sum(e.digests for e in entries),
            sum(e.bytes_sent for e in entries),
        )


@dataclass(frozen=True)
class RunLog:
    """A driver's record of a run.

    Attributes:
        convergence_round: the first round whose start state satisfied the oracle
            (async: the agreement time in rounds, rounded up), None if never.
        convergence_time_s: the simulated time of agreement, None if never.
        rounds: the round at whose start the run ended.
        entries: one `RoundLog` per round, the last one the round the run ended in.
        to_agreement: sent before agreement; None if the team never agreed.
        total: sent up to termination.
        channel_at_agreement: the channel's counters at the moment of agreement (what
            started on the air before it); None if the team never agreed or the driver
            had no channel counters.
        agent_round_s: the mean and the largest compute time of one agent in one round
            (`AgentClock`), where the run timed its agents; None otherwise.
    """

    convergence_round: int | None
    convergence_time_s: float | None
    rounds: int
    entries: list[RoundLog]
    to_agreement: Sent | None
    total: Sent
    channel_at_agreement: Mapping[str, float | int] | None = None
    agent_round_s: tuple[float, float] | None = None

    @property
    def converged(self) -> bool:
        """Whether the oracle ever held."""
        return self.convergence_round is not None


@dataclass(frozen=True)
class Outcome:
    """What a simulation produced.

    Attributes:
        world: the instance (positions, values, scoring parameters).
        states: every agent's final view, bundle and path.
        log: the driver's `RunLog`.
        channel: the medium's counters (`netsim.Medium.counts`).
        graph: the communication graph the medium used.
        sizes: the bytes of a full message and of a digest.
        trace: the frame trace of a traced run, None otherwise.
        mission: mission mode: the mission (`edcbba.mission.Mission`: who lived, what
            was served, the events), None otherwise.
        score: the score the bundles were built with (it knows the planned starts).
    """

    world: World
    states: list[AgentState]
    log: RunLog
    channel: dict[str, float | int]
    graph: nx.Graph
    sizes: MessageSizes
    trace: FrameTrace | None = None
    mission: Any = None
    score: Any = None
