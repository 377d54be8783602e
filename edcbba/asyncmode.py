"""Asynchronous mode: no rounds; each agent reacts to each message as it arrives.

An agent applies a message when it arrives (the ACBBA rules, per-task bid times),
releases what it was outbid on, rebuilds its bundle, and asks its protocol what to send.
Sends are rate-limited to one every ``min_interval_s``: a send asked for sooner waits,
and then carries the agent's newest state. Protocol timers (heartbeats, digest beacons)
count in units of ``round_s``. A monitor checks the oracle after every change and ends
the run by the same termination rules as sync mode, measured in time: ``quiet`` ends it
once no agent's bids or winners changed for ``quiet_rounds * round_s`` seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import simpy

from edcbba.core.acbba import acbba_apply
from edcbba.core.bundle import build_bundle, release_outbid
from edcbba.core.convergence import team_converged
from edcbba.core.state import TeamState
from edcbba.messages import AsyncDigest, AsyncState, state_digest
from edcbba.outcome import RoundLog, RunContext, RunLog, Sent, Termination
from edcbba.protocols import Observation, Send

__all__ = ["AsyncMonitor", "run_async"]


@dataclass
class AsyncMonitor:
    """Oracle, counters and the termination rule, in time."""

    env: simpy.Environment
    team: TeamState
    termination: Termination
    round_s: float
    convergence_s: float | None = None
    last_change_s: float = 0.0
    done: simpy.Event = field(init=False)
    sent: list[tuple[float, int, int]] = field(default_factory=list)  # (time, kind, bytes)
    # Read-only observer of every change, with the slice floor(now / round_s); see RunContext.
    on_change: Callable[[int, TeamState], None] | None = None
    # The channel's counters, read once at agreement (see RunContext.channel_counts).
    channel_counts: Callable[[], Mapping[str, float | int]] | None = None
    at_agreement: Mapping[str, float | int] | None = None
    # len(sent) at agreement: sends before it, in event order (same instant included).
    sent_at_agreement: int | None = None

    def __post_init__(self) -> None:
        self.done = self.env.event()

    def changed(self) -> None:
        """Some agent's bids or winners changed just now."""
        self.last_change_s = self.env.now
        self.check()
        if self.on_change is not None:
            self.on_change(int(self.env.now // self.round_s), self.team)

    def check(self) -> None:
        """Test the oracle now (after a change)."""
        team = self.team
        if self.convergence_s is None and team_converged(
            team.winning_bids, team.winners, team.agents
        ):
            self.convergence_s = self.env.now
            self.sent_at_agreement = len(self.sent)
            if self.channel_counts is not None:
                self.at_agreement = dict(self.channel_counts())
            if self.termination.rule == "oracle" and not self.done.triggered:
                self.done.succeed()

    def record(self, kind: int, size: int) -> None:
        """A frame was sent."""
        self.sent.append((self.env.now, kind, size))

    def watchdog(self):
        """End the run by the quiet rule, the fixed duration or the time cap.

        No polling: it wakes only at the next deadline.
        """
        rule, round_s = self.termination, self.round_s
        while not self.done.triggered:
            deadlines = [rule.max_rounds * round_s]
            if rule.rule == "quiet":
                deadlines.append(self.last_change_s + rule.quiet_rounds * round_s)
            if rule.rule == "rounds" and rule.fixed_rounds:
                deadlines.append(rule.fixed_rounds * round_s)
            deadline = min(deadlines)
            if self.env.now >= deadline:
                self.done.succeed()
                return
            yield self.env.timeout(deadline - self.env.now) | self.done

    def _sent(self, rows: list[tuple[float, int, int]]) -> Sent:
        return Sent(
            sum(1 for s in rows if s[1] == Send.FULL),
            sum(1 for s in rows if s[1] == Send.DIGEST),
            sum(s[2] for s in rows),
        )

    def run_log(self, end_s: float) -> RunLog:
        """The run in rounds of ``round_s``: agreement and length rounded up, sends per slice."""
        round_s = self.round_s
        rounds = math.ceil(end_s / round_s - 1e-9)
        entries = [RoundLog() for _ in range(rounds + 1)]
        for t, kind, size in self.sent:
            entry = entries[min(int(t // round_s), rounds)]
            if kind == Send.FULL:
                entry.broadcasts += 1
            else:
                entry.digests += 1
            entry.bytes_sent += size
        t, mark = self.convergence_s, self.sent_at_agreement
        total = self._sent(self.sent)
        return RunLog(
            convergence_round=None if t is None else math.ceil(t / round_s - 1e-9),
            convergence_time_s=t,
            rounds=rounds,
            entries=entries,
            # What was sent by the moment of agreement, like the channel's counters.
            to_agreement=None if mark is None else self._sent(self.sent[:mark]),
            total=total,
            channel_at_agreement=self.at_agreement,
        )


def _stamp_local_changes(
    bids: np.ndarray, winners: np.ndarray, times: np.ndarray, before: tuple, now_s: float
) -> None:
    """Entries the agent itself changed (its bids, its releases) were made now."""
    moved = (bids != before[0]) | (winners != before[1])
    times[moved] = now_s


def _vouched(times: np.ndarray, winners: np.ndarray, index: int, now_s: float) -> np.ndarray:
    """The times an agent sends: its own entries stamped with the sending time.

    A bid time alone cannot tell a standing bid from one its holder released: rows
    (m, i) and (m, none) leave a relayed claim older than the receiver's entry. A holder
    that kept an old, higher bid would then never displace a newer, lower one that a
    neighbour made, and the two claims would alternate at the agents between them for
    ever. Stamped when its holder sends it, a standing claim is as new as the holder's
    last word; a released one stops being sent and keeps its old time. The agent's own
    table keeps its bid times: only what it sends is re-stamped.
    """
    sent = times.copy()
    sent[winners == index] = now_s
    return sent


class _AsyncAgent:
    """One robot without rounds: wait for a message or a timer, merge, rebuild, maybe send."""

    def __init__(self, ctx: RunContext, times: np.ndarray, index: int, monitor: AsyncMonitor):
        self.ctx, self.env, self.index, self.monitor = ctx, ctx.env, index, monitor
        self.radio = ctx.radios[index]
        self.agent = ctx.team.agents[index]
        self.bids, self.winners = self.agent.winning_bids, self.agent.winners
        self.times = times[index]
        self.features = ctx.protocol.async_features()
        self.timers = ctx.protocol.new_state()
        self.last_sent_s = -math.inf
        self.pending = Send.NOTHING
        self.last_bids, self.last_winners = self.bids.copy(), self.winners.copy()

    def rebuild(self) -> None:
        """Release what it was outbid on, rebuild its bundle, stamp what it changed."""
        before = (self.bids.copy(), self.winners.copy())
        release_outbid(self.agent)
        build_bundle(self.agent, self.ctx.score, self.ctx.bundle_size)
        _stamp_local_changes(self.bids, self.winners, self.times, before, self.env.now)

    def send(self, kind: Send) -> None:
        """Put a full message or a digest on the air now."""
        now, sizes = self.env.now, self.ctx.sizes
        if kind == Send.FULL:
            # A vouching agent stamps its own bids with now: a claim its holder still
            # makes is current, however old the bid (see ``_vouched``).
            times = self.times
            sent_times = (
                _vouched(times, self.winners, self.index, now)
                if self.features.vouches
                else times.copy()
            )
            message = AsyncState(self.index, self.bids.copy(), self.winners.copy(), sent_times, now)
            self.radio.send(message, sizes.full)
            self.features.evidence.sent(message)
            self.monitor.record(Send.FULL, sizes.full)
        else:
            digest = AsyncDigest(self.index, state_digest(self.bids, self.winners), now)
            self.radio.send(digest, sizes.digest)
            self.monitor.record(Send.DIGEST, sizes.digest)
        self.last_sent_s = now

    def note_change(self) -> bool:
        """Tell the monitor if its bids or winners moved since it last looked."""
        if np.array_equal(self.bids, self.last_bids) and np.array_equal(
            self.winners, self.last_winners
        ):
            return False
        self.last_bids, self.last_winners = self.bids.copy(), self.winners.copy()
        self.monitor.changed()
        return True

    def handle_arrived(self, changed: bool) -> Observation:
        """Apply everything that arrived, in sender order; what the agent now observes."""
        rebroadcast = saw_stale = mismatch = matched = False
        for delivery in self.radio.take_arrived():
            message = delivery.payload
            if isinstance(message, AsyncDigest):
                same = message.digest == state_digest(self.bids, self.winners)
                mismatch |= not same
                matched |= same
                continue
            saw_stale |= self.features.evidence.stale(
                self.index, message, self.ctx.frame_s, self.features.vouches
            )
            moved, asked = acbba_apply(
                self.index, self.bids, self.winners, self.times, message.sender,
                message.bids, message.winners, message.times, self.env.now,
                self.features.vouches, sent_s=message.sent_s,
            )  # fmt: skip
            rebroadcast |= asked
            if moved:
                self.rebuild()
        changed = self.note_change() or changed
        return Observation(
            int(self.env.now // self.ctx.round_s), changed, saw_stale, mismatch, False,
            rebroadcast, digest_match=matched and not mismatch,
        )  # fmt: skip

    def wake_events(self, ready_s: float) -> list[simpy.Event]:
        """What ends its wait: a message, the end of its send interval, a timer, the end."""
        env = self.env
        wake = [self.radio.arrival()]
        if self.pending != Send.NOTHING:
            wake.append(env.timeout(max(ready_s - env.now, 0.0)))
        timer = self.ctx.protocol.next_decision(self.timers)
        if timer is not None:
            wake.append(env.timeout(max(timer * self.ctx.round_s - env.now, 0.0) + 1e-9))
        wake.append(self.monitor.done)
        return wake

    def run(self):
        """The agent's process."""
        self.rebuild()
        self.note_change()
        changed = True
        while True:
            obs = self.handle_arrived(changed)
            changed = False
            action = self.ctx.protocol.decide(obs, self.timers)
            if action != Send.NOTHING:
                # A full message supersedes a pending digest; the newest state goes out.
                self.pending = Send.FULL if Send.FULL in (action, self.pending) else action
            # A tolerance, or float rounding could leave a send forever a hair too early.
            ready_s = self.last_sent_s + self.ctx.min_interval_s
            if self.pending != Send.NOTHING and self.env.now >= ready_s - 1e-12:
                self.send(self.pending)
                self.pending = Send.NOTHING
            wake = self.wake_events(ready_s)
            # Whatever woke it, everything that arrived stays in the inbox until the
            # next take_arrived: a wake-up never consumes a delivery.
            yield simpy.AnyOf(self.env, wake)
            if self.monitor.done.triggered:
                return


def run_async(ctx: RunContext) -> RunLog:
    """Start every agent and the watchdog; run until the monitor ends the run."""
    env = ctx.env
    monitor = AsyncMonitor(
        env,
        ctx.team,
        ctx.termination,
        ctx.round_s,
        on_change=ctx.on_round,
        channel_counts=ctx.channel_counts,
    )
    times = np.zeros_like(ctx.team.winning_bids)
    for i in range(len(ctx.team.agents)):
        env.process(_AsyncAgent(ctx, times, i, monitor).run())
    env.process(monitor.watchdog())
    env.run(until=monitor.done)
    # Oracle checks run after changes; agreement reached by a last change is seen there.
    monitor.check()
    return monitor.run_log(env.now)
