"""Synchronous mode: lock-step rounds of consensus, bundle building and sending, on SimPy.

At the start of round r every agent applies the messages that reached it during the
rounds before (in sender order), releases what it was outbid on, and rebuilds its
bundle; the monitor then checks the oracle and the termination rule; then each agent
asks its protocol whether to send, and the medium carries the frames. A message that
arrives after its round has ended is applied at the start of the next round.

In lock-step every agent wakes at the same instants and waits for the same barrier, so
one process drives the round for the whole team: the consensus phase is batched over
receivers (each receiver's messages stay sequential, in sender order), which is the
same computation as one process per agent, without the barrier's events. What a
protocol needs beyond that (stale evidence, relay pruning, the tie-break) comes from
its `SyncFeatures`, chosen once per run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from time import perf_counter

import numpy as np

from edcbba.core.bundle import build_bundle, build_bundles, release_outbid
from edcbba.core.consensus import apply_messages_batch
from edcbba.core.consensus_kernel import apply_pairs
from edcbba.core.convergence import team_converged
from edcbba.core.evidence_kernel import equal_rows
from edcbba.core.state import TeamState
from edcbba.messages import (
    DeliveredStates,
    DigestMessage,
    HeardDigests,
    StateMessage,
    stack_states,
    state_digest,
)
from edcbba.outcome import AgentClock, RoundLog, RunContext, RunLog, Sent, Termination
from edcbba.protocols import Observation, Send
from edcbba.protocols.features import NoEvidence, NoPruning, SyncFeatures
from edcbba.sync_bulk import BulkArrivals, RowHashes, apply_broadcasts, split_broadcasts
from netsim import Delivery

__all__ = ["SyncMonitor", "apply_arrived", "build_timed", "run_sync"]


@dataclass
class SyncMonitor:
    """The global oracle and the termination rule; no agent sees it.

    Attributes:
        convergence_round: the first round whose start state satisfies the oracle.
        rounds: the round at whose start the run ended.
    """

    team: TeamState
    termination: Termination
    round_s: float = 1.0
    convergence_round: int | None = None
    rounds: int = 0
    log: list[RoundLog] = field(default_factory=list)
    # The channel's counters, read once at agreement (see RunContext.channel_counts).
    channel_counts: Callable[[], Mapping[str, float | int]] | None = None
    at_agreement: Mapping[str, float | int] | None = None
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
            # Before this round's sends: every frame counted so far started before it.
            if self.channel_counts is not None:
                self.at_agreement = dict(self.channel_counts())
        self.rounds = r
        rule = self.termination
        return (
            (rule.rule == "oracle" and self.convergence_round is not None)
            or (rule.rule == "quiet" and self._quiet >= rule.quiet_rounds)
            or (rule.rule == "rounds" and r >= (rule.fixed_rounds or 0))
            or r >= rule.max_rounds
        )

    def count_sent(self, full: int, digests: int, bytes_sent: int) -> None:
        """Frames the agents put on the air in the current round."""
        entry = self.log[-1]
        entry.broadcasts += full
        entry.digests += digests
        entry.bytes_sent += bytes_sent

    def run_log(self, clock: AgentClock | None = None) -> RunLog:
        """The record of the run: agreement, length and what was sent per round.

        With ``clock`` (the agents were timed), their compute time per round too.
        """
        r = self.convergence_round
        total = Sent.of(self.log)
        return RunLog(
            convergence_round=r,
            convergence_time_s=None if r is None else r * self.round_s,
            rounds=self.rounds,
            entries=self.log,
            # Sent in the rounds before the agreed one.
            to_agreement=None if r is None else Sent.of(self.log[:r]),
            total=total,
            channel_at_agreement=self.at_agreement,
            agent_round_s=None if clock is None else clock.summary(),
        )


def apply_arrived(
    team: TeamState,
    arrived: Sequence[list[Delivery]],
    causes: list[list[Delivery]] | None = None,
    break_ties: bool = False,
) -> None:
    """Consensus phase: each agent applies its full messages in order, batched over agents.

    Step q applies every agent's q-th message at once; an agent's messages stay in
    sender order, and each step is followed by the release of the agents it changed,
    as if each agent applied its messages one by one. If ``causes`` is given, the
    deliveries that changed each agent's view are appended to ``causes[agent]``.
    """
    depth = max((len(d) for d in arrived), default=0)
    for q in range(depth):
        batch = [d[q] for d in arrived if len(d) > q]
        receivers = np.fromiter((m.receiver for m in batch), dtype=np.int64, count=len(batch))
        senders = np.fromiter((m.sender for m in batch), dtype=np.int64, count=len(batch))
        bids_k, winners_k, stamps_k = stack_states([d.payload for d in batch])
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


@dataclass
class _Heard:
    """What one round's consensus phase saw: per agent, stale evidence and digests."""

    stale: np.ndarray
    digests: HeardDigests
    #: Per agent, the messages that changed it (deliveries, or the broadcasts of a round
    #: read whole: each has its ``sender`` and ``payload``), where the pruning asks.
    causes: list[list] | None
    dirty: np.ndarray
    full: Sequence[Sequence[Delivery]]
    arrived: Sequence[Sequence[Delivery]]
    #: ``full`` as arrays (None: no full message arrived, or the broadcasts were read plain).
    states: DeliveredStates | None = None


def _consensus_phase(
    ctx: RunContext,
    features: SyncFeatures,
    round_index: int,
    absent: np.ndarray | None = None,
    bulk: BulkArrivals | None = None,
    hashes: RowHashes | None = None,
) -> _Heard:
    """Apply what arrived since the last round; which agents' views moved.

    ``absent`` (mission mode): agents whose arrivals are discarded unread. ``bulk``:
    read the medium's whole broadcasts instead of the radios' deliveries (the same
    result; see `edcbba.sync_bulk`). ``hashes``: the team's row hashes, up to date, for
    the deliveries' path to recognise messages equal to their receiver's view.
    """
    team = ctx.team
    n_agents = len(team.agents)
    causes = features.pruning.causes(n_agents)
    if round_index == 0:
        no_full = [[] for _ in range(n_agents)]
        return _Heard(
            np.zeros(n_agents, dtype=bool), HeardDigests.none(), causes, np.ones(n_agents, bool),
            no_full, [[] for _ in range(n_agents)],
        )  # fmt: skip
    nothing: list[Sequence[Delivery]] = [()] * n_agents
    if bulk is not None and bulk.plain:
        heard_digests, dirty = apply_broadcasts(team, bulk.take(), bulk)
        stale = np.zeros(n_agents, dtype=bool)
        return _Heard(stale, heard_digests, None, dirty, nothing, nothing)
    if bulk is not None:
        # The deliveries' arrays made of whole broadcasts: the same deliveries, each
        # receiver's in the same order, with no `Delivery` made.
        broadcasts = bulk.take()
        digests, full_broadcasts = split_broadcasts(broadcasts)
        features.pruning.heard_broadcasts(broadcasts)
        states = DeliveredStates.of_broadcasts(full_broadcasts)
        stale = features.evidence.stale(states, n_agents, features.break_ties)
        moved = apply_compiled(team, states, causes, features.break_ties, hashes)
        return _Heard(stale, digests, causes, moved, nothing, nothing, states)
    arrived = [radio.take_arrived() for radio in ctx.radios]
    if absent is not None:
        arrived = [[] if absent[i] else a for i, a in enumerate(arrived)]
    full = [[d for d in a if isinstance(d.payload, StateMessage)] for a in arrived]
    digests = HeardDigests.of(
        [[d.payload for d in a if isinstance(d.payload, DigestMessage)] for a in arrived]
    )
    features.pruning.heard(arrived)
    states = DeliveredStates.of(full)
    stale = features.evidence.stale(states, n_agents, features.break_ties)
    if ctx.clock is None:
        moved = apply_compiled(team, states, causes, features.break_ties, hashes)
    else:
        # One agent at a time, each timed: the same result as the batch (each agent
        # reads and writes only its own rows).
        bids_before, winners_before = team.winning_bids.copy(), team.winners.copy()
        spent = ctx.clock.spent_s
        for i, messages in enumerate(full):
            if messages:
                started = perf_counter()
                apply_arrived(team, [messages], causes, features.break_ties)
                spent[i] += perf_counter() - started
        moved = _moved(team, bids_before, winners_before)
    return _Heard(stale, digests, causes, moved, full, arrived, states)


def apply_compiled(
    team: TeamState,
    states: DeliveredStates | None,
    causes: list[list] | None = None,
    break_ties: bool = False,
    hashes: RowHashes | None = None,
) -> np.ndarray:
    """`apply_arrived` in one compiled loop (`consensus_kernel.apply_pairs`), the same result.

    With ``hashes`` (the team's row hashes, up to date), a message whose (y, z) row
    equals its receiver's is recognised by hash and only merges timestamps. ``causes``:
    per agent, the messages that changed it are appended (`DeliveredStates.carried`).

    Returns:
        Per agent: do its winning bids or winners differ from before?
    """
    if states is None:
        return np.zeros(len(team.agents), dtype=bool)
    compared = None if hashes is None else (hashes.digests, states.sender_hashes(hashes))
    moved, touched = apply_pairs(team, states.receivers, states.senders, states.rows,
                                 states.received_s, states.arrays, break_ties,
                                 compared)  # fmt: skip
    if causes is not None:
        pairs = np.flatnonzero(touched)
        receivers = states.receivers[pairs].tolist()
        for receiver, message in zip(receivers, states.carried(pairs), strict=True):
            causes[receiver].append(message)
    return moved


def build_timed(ctx: RunContext, agents: Sequence[int]) -> None:
    """Rebuild these agents' bundles: side by side, or one by one and timed (``ctx.clock``).

    Both give the same bundles (`edcbba.core.bundle.build_bundles`).
    """
    team = ctx.team
    if ctx.clock is None:
        build_bundles(team, agents, ctx.score, ctx.bundle_size)
        return
    spent = ctx.clock.spent_s
    for i in agents:
        started = perf_counter()
        build_bundle(team.agents[i], ctx.score, ctx.bundle_size)
        spent[i] += perf_counter() - started


def _moved(team: TeamState, bids_before: np.ndarray, winners_before: np.ndarray) -> np.ndarray:
    """Per agent: do its winning bids or winners differ from these?"""
    return np.any(team.winning_bids != bids_before, axis=1) | np.any(
        team.winners != winners_before, axis=1
    )


class OwnDigests:
    """Each agent's `state_digest`, hashed again only after its row may have changed."""

    def __init__(self, team: TeamState) -> None:
        self.team = team
        self._digests: list[int | None] = [None] * len(team.agents)

    def changed(self, agents: Sequence[int]) -> None:
        """These agents' rows may have been written since their digests were taken."""
        for i in agents:
            self._digests[i] = None

    def of(self, i: int) -> int:
        """Agent ``i``'s digest of its current (y, z)."""
        digest = self._digests[i]
        if digest is None:
            team = self.team
            digest = self._digests[i] = state_digest(team.winning_bids[i], team.winners[i])
        return digest


def _digest_checks(
    team: TeamState, heard: _Heard, overhears: bool, own_digests: OwnDigests | None = None
):
    """What each agent's digests and overheard full messages show of its state.

    Per agent: a digest it heard differs from its own state's; all it heard matched;
    and, if ``overhears``, whose messages (digests or full) carried its own state.
    ``own_digests``: the agents' digests, kept up to date by the caller (default: each
    hashed now).
    """
    n_agents = len(team.agents)
    mismatch = np.zeros(n_agents, dtype=bool)
    matched = np.zeros(n_agents, dtype=bool)
    consistent: list[frozenset[int]] = [frozenset()] * n_agents
    own_digests = OwnDigests(team) if own_digests is None else own_digests
    beacons = heard.digests
    equal = np.zeros(0, dtype=bool)
    if beacons:
        receivers = beacons.receivers
        heard_by = np.unique(receivers)
        own = np.zeros(n_agents, dtype=np.uint64)
        own[heard_by] = np.fromiter((own_digests.of(i) for i in heard_by.tolist()), np.uint64,
                                    heard_by.size)  # fmt: skip
        equal = beacons.digests == own[receivers]
        mismatch[receivers[~equal]] = True
        matched[heard_by] = ~mismatch[heard_by]
    if overhears:
        carrying = _carrying_own_state(team, heard.states)
        if equal.any():
            # The senders whose beacons equal their receiver's state, receiver by receiver.
            order = np.argsort(beacons.receivers[equal], kind="stable")
            receivers = beacons.receivers[equal][order]
            senders = beacons.senders[equal][order].tolist()
            firsts, starts = np.unique(receivers, return_index=True)
            ends = np.append(starts[1:], receivers.size).tolist()
            for i, start, end in zip(firsts.tolist(), starts.tolist(), ends, strict=True):
                consistent[i] = frozenset(senders[start:end])
        for i, senders in carrying.items():
            consistent[i] = consistent[i] | senders
    return mismatch, matched, consistent


def _carrying_own_state(team: TeamState, states: DeliveredStates | None) -> dict[int, set[int]]:
    """Per receiver, the senders of its full messages whose (y, z) row equals its own.

    Every delivery's sender row (in the snapshot it carries) against the receiver's
    current row, in one compiled loop that stops at the first entry that differs.
    """
    if states is None:
        return {}
    bids_k, winners_k, _ = states.arrays
    receivers = states.receivers
    equal = equal_rows(bids_k, winners_k, states.rows, team.winning_bids, team.winners, receivers)
    carrying: dict[int, set[int]] = {}
    for n in np.flatnonzero(equal).tolist():
        carrying.setdefault(int(receivers[n]), set()).add(int(states.senders[n]))
    return carrying


@dataclass(frozen=True)
class _Observed:
    """What every agent observes this round, one array entry per agent."""

    round_index: int
    changed: np.ndarray
    stale: np.ndarray
    mismatch: np.ndarray
    covered: np.ndarray
    matched: np.ndarray
    consistent: list[frozenset[int]]

    def of(self, i: int) -> Observation:
        """Agent ``i``'s observation."""
        return Observation(
            self.round_index,
            bool(self.changed[i]),
            bool(self.stale[i]),
            bool(self.mismatch[i]),
            bool(self.covered[i]),
            digest_match=bool(self.matched[i]),
            consistent_from=self.consistent[i],
        )


def _observe(
    team: TeamState,
    features: SyncFeatures,
    heard: _Heard,
    last: tuple[np.ndarray, np.ndarray],
    round_index: int,
    live: np.ndarray | None = None,
    touched: np.ndarray | None = None,
    own_digests: OwnDigests | None = None,
) -> tuple[_Observed, tuple[np.ndarray, np.ndarray]]:
    """What every agent observes once its bundle is built, and the state its messages carry.

    ``last`` is the (y, z) of the last round in which some agent changed; an agent
    changed if its row differs from it (``live``, mission mode: only live agents count).
    ``touched``: the only agents whose rows this round may have written (consensus or
    bundle); every other row is the previous round's, which equals ``last`` (it was
    taken then, or no row differed from it), so only these are compared.
    ``own_digests``: the agents' digests, up to date (`OwnDigests`).
    """
    last_bids, last_winners = last
    if touched is None:
        changed = np.any(team.winning_bids != last_bids, axis=1) | np.any(
            team.winners != last_winners, axis=1
        )
    else:
        changed = np.zeros(len(team.agents), dtype=bool)
        changed[touched] = np.any(team.winning_bids[touched] != last_bids[touched], axis=1) | (
            np.any(team.winners[touched] != last_winners[touched], axis=1)
        )
    if live is not None:
        changed &= live
    covered = features.pruning.covered(team, changed, last_bids, last_winners, heard.causes)
    if changed.any():
        # New arrays, never mutated: sent payloads may keep views of their rows.
        last = (team.winning_bids.copy(), team.winners.copy())
    mismatch, matched, consistent = _digest_checks(team, heard, features.overhears, own_digests)
    seen = _Observed(round_index, changed, heard.stale, mismatch, covered, matched, consistent)
    return seen, last


def _send_phase(
    ctx: RunContext,
    features: SyncFeatures,
    states: list,
    seen: _Observed,
    last_state: tuple[np.ndarray, np.ndarray],
    agents: Sequence[int] | None = None,
    full_bytes: int | None = None,
    own_digests: OwnDigests | None = None,
) -> tuple[int, int, int, list[int]]:
    """Each agent asks its protocol what to send and sends it.

    Args:
        ctx: the run.
        features: the protocol's extra work.
        states: each agent's protocol timers.
        seen: what every agent observes this round.
        last_state: the bids and winners the full messages carry.
        agents: who may send (mission mode: the live agents); default every agent.
        full_bytes: a full message's size, if not ``ctx.sizes.full`` (mission mode).
        own_digests: the agents' digests, up to date (`OwnDigests`; default: each
            hashed now).

    Returns:
        Full messages, digests and bytes sent, and the agents that sent.
    """
    team, sizes, protocol = ctx.team, ctx.sizes, ctx.protocol
    full_size = sizes.full if full_bytes is None else full_bytes
    round_index = seen.round_index
    full_sent = digests_sent = bytes_sent = 0
    own_digests = OwnDigests(team) if own_digests is None else own_digests
    senders: list[int] = []
    sends: list[tuple[int, object, int]] = []
    snapshot = None
    deciding = range(len(ctx.radios)) if agents is None else agents
    # Decided at once where the protocol reads nothing but `changed`; then only the
    # agents that send are visited.
    decided = protocol.decide_round(seen.changed)
    if decided is not None:
        deciding = np.asarray(deciding, dtype=np.int64)
        deciding = deciding[decided[deciding] != Send.NOTHING].tolist()
        decided = decided.tolist()
    full, digest_only = Send.FULL, Send.DIGEST
    neighbours, sent = features.pruning.neighbours, features.evidence.sent
    for i in deciding:
        action = decided[i] if decided is not None else protocol.decide(seen.of(i), states[i])
        if action == full:
            if snapshot is None:
                snapshot = (*last_state, team.timestamps.copy())
            message = StateMessage(snapshot, i, round_index, neighbours(i))
            sends.append((i, message, full_size))
            sent(message)
            full_sent += 1
            bytes_sent += full_size
            senders.append(i)
        elif action == digest_only:
            digest = own_digests.of(i)
            sends.append((i, DigestMessage(i, digest, round_index), sizes.digest))
            digests_sent += 1
            bytes_sent += sizes.digest
            senders.append(i)
    # Nothing above reads the medium, so sending after the loop, in the same order, is
    # sending in it.
    if ctx.send_each is not None:
        ctx.send_each(sends)
    else:
        for i, message, size in sends:
            ctx.radios[i].send(message, size)
    return full_sent, digests_sent, bytes_sent, senders


def sync_team(ctx: RunContext, monitor: SyncMonitor):
    """The team in lock-step rounds: consensus, bundles, oracle, sends, wait."""
    team, protocol = ctx.team, ctx.protocol
    features = protocol.sync_features(len(team.agents))
    states = [protocol.new_state() for _ in team.agents]
    last = (team.winning_bids.copy(), team.winners.copy())
    bulk = _bulk_reader(ctx, features)
    # On the deliveries' path the compiled consensus compares rows by hash too.
    hashes = bulk if bulk is not None or ctx.clock is not None else RowHashes.of_team(team)
    own_digests = OwnDigests(team)
    round_index = 0
    while True:
        heard = _consensus_phase(ctx, features, round_index, bulk=bulk, hashes=hashes)
        # Bundle building depends only on y, z and the bundle: unchanged, it adds nothing.
        dirty = np.flatnonzero(heard.dirty)
        build_timed(ctx, dirty.tolist())
        if ctx.clock is not None:
            ctx.clock.close_round()
        own_digests.changed(dirty.tolist())
        seen, last = _observe(team, features, heard, last, round_index, touched=dirty,
                              own_digests=own_digests)  # fmt: skip
        if hashes is not None:
            # Every row consensus or a bundle changed (a row changed and changed back
            # keeps its hash).
            hashes.refresh(team, dirty)
            hashes.sent(last[0])
        if ctx.on_round is not None:
            if bulk is not None:
                bulk.flush(team)
            ctx.on_round(round_index, team)
        if monitor.close_round(int(np.count_nonzero(seen.changed))):
            if bulk is not None:
                bulk.flush(team)
            return
        sent = _send_phase(ctx, features, states, seen, last, own_digests=own_digests)
        monitor.count_sent(*sent[:3])
        yield ctx.env.timeout(ctx.round_s)
        round_index += 1


def _bulk_reader(ctx: RunContext, features: SyncFeatures) -> BulkArrivals | None:
    """Whole broadcasts, where the medium offers them and no agent is timed.

    Plain CBBA and ED-CBBA read only the states (`apply_broadcasts`); a protocol with
    stale evidence, relay pruning, overhearing or the tie-break reads each delivery, and
    gets the deliveries' arrays made of the broadcasts. A run that times its agents
    (``ctx.clock``) computes them one by one, so it reads deliveries.
    """
    if ctx.clock is not None or ctx.broadcasts is None:
        return None
    take = ctx.broadcasts()
    if take is None:
        return None
    plain = (
        type(features.evidence) is NoEvidence
        and type(features.pruning) is NoPruning
        and not features.overhears
        and not features.break_ties
    )
    return BulkArrivals.start(take, ctx.team, plain)


def run_sync(ctx: RunContext) -> RunLog:
    """Run the team in rounds until the termination rule ends the run."""
    monitor = SyncMonitor(
        ctx.team, ctx.termination, ctx.round_s, channel_counts=ctx.channel_counts
    )
    process = ctx.env.process(sync_team(ctx, monitor))
    ctx.env.run(until=process)
    return monitor.run_log(ctx.clock)
