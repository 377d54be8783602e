"""The sync driver of mission mode: rounds of allocation while the agents fly and serve.

Round r starts at t = r round_s. The mission is first advanced to t (`edcbba.mission`:
motion, services started and ended, arrivals, joins, crashes, each at its exact time; a
separate process also advances it at every event's time, so a crashed radio goes quiet
at once). Then, as in `edcbba.sync`, every live agent applies what reached it, releases
what it was outbid on and, from where it is now, rebuilds its bundle (every round: its
bids change as it moves and time passes); the monitor records, per task, the first
round at which every live agent names the same live winner; then the live agents'
protocols decide and the radios send. The run ends at ``mission.duration_s``.

Failures (``algorithm.failure_timeout_s``): an agent takes a neighbour it has heard
before (any frame) for failed after that long without a frame from it. It then releases
every task it believes that agent holds but has not started (a started service,
bid inf, stands: done or lost, no one can tell), and stamps its
information about that agent with the present time (``s_ik = now``), so that the
release wins Table 1's timestamp test at agents that still hold the older claim and
spreads by ordinary consensus; a frame heard from it later clears the presumption. An
agent shows it is alive by whatever it sends; a protocol silent for
``failure_timeout_s / 3`` (at least one round) sends a liveness beacon, a digest of its
state (counted as a digest and in ``liveness_beacons``): CBBA, which sends every round,
never needs one; ED-CBBA pays one per quiet interval; the digest protocol's own beacons
count, so it pays only where Trickle's interval is longer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from edcbba.core.state import NO_WINNER
from edcbba.messages import DigestMessage, MessageSizes, state_digest
from edcbba.mission import Mission
from edcbba.outcome import RoundLog, RunContext, RunLog
from edcbba.sync import SyncMonitor, _consensus_phase, _observe, _send_phase, build_timed

__all__ = ["MissionMonitor", "run_mission"]


@dataclass
class MissionMonitor(SyncMonitor):
    """The oracle of a mission: over the live agents and the known tasks.

    `convergence_round` is the first round, at or after the last event (arrival, join
    or crash), whose start state satisfies the oracle; the counts "to agreement" stop
    there.
    """

    mission: Mission | None = None
    after_s: float = 0.0
    end_s: float = math.inf
    _first: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def close_round(self, changed_agents: int) -> bool:
        """Record agreement per task and for the team; stop at the mission's end."""
        r = len(self.log)
        self.log.append(RoundLog(changed_agents=changed_agents))
        mission = self.mission
        assert mission is not None
        now = mission.now
        live = np.flatnonzero(mission.live)
        record = mission.record
        if live.size:
            winners = self.team.winners[live]
            first = winners[0]
            same = np.all(winners == first, axis=0)
            named = (first != NO_WINNER) & mission.live[np.maximum(first, 0)]
            new = mission.known & same & named & np.isnan(record.first_assigned_s)
            record.first_assigned_s[new] = now
            if (
                self.convergence_round is None
                and now >= self.after_s
                and _mission_agreed(self.team, mission, live)
            ):
                self.convergence_round = r
                if self.channel_counts is not None:
                    self.at_agreement = dict(self.channel_counts())
        self.rounds = r
        return now + 1e-9 * self.round_s >= self.end_s


def _mission_agreed(team, mission: Mission, live: np.ndarray) -> bool:
    """Live agents agree on every known task; each uncommitted claim is in its bundle."""
    tasks = np.flatnonzero(mission.known)
    bids = team.winning_bids[np.ix_(live, tasks)]
    winners = team.winners[np.ix_(live, tasks)]
    if not (np.all(winners == winners[0]) and np.all(bids == bids[0])):
        return False
    held = winners[0]
    open_claims = np.isfinite(bids[0])
    # An open claim of a crashed agent is a task no one will serve.
    if np.any(open_claims & (held != NO_WINNER) & ~mission.live[np.maximum(held, 0)]):
        return False
    for i in live:
        owned = set(tasks[(held == i) & open_claims].tolist())
        if owned != set(team.agents[i].bundle):
            return False
    return True


def _presume_failures(ctx: RunContext, mission: Mission, last_heard, presumed, timeout_s):
    """Each live agent presumes failed the neighbours silent for the timeout; who changed."""
    team = ctx.team
    now = mission.now
    silent = (last_heard >= 0.0) & (now - last_heard > timeout_s) & ~presumed
    silent[~mission.live] = False
    changed = np.zeros(len(team.agents), dtype=bool)
    for i, k in zip(*np.nonzero(silent), strict=True):
        presumed[i, k] = True
        agent = team.agents[i]
        # Claims under way or done (bid inf) stand: the task was served, or its service
        # was lost with the agent, which no one else can tell apart.
        held = (agent.winners == k) & np.isfinite(agent.winning_bids)
        agent.winning_bids[held] = 0.0
        agent.winners[held] = NO_WINNER
        agent.timestamps[k] = now
        changed[i] = True
        mission.record.events.append((now, "failure_presumed", int(i), None, int(k)))
    return changed


def _events_process(ctx: RunContext, mission: Mission):
    """Advance the mission at every event's own time (a crash silences a radio at once)."""
    for t in mission.event_times():
        if t >= mission.plan.duration_s:
            return
        yield ctx.env.timeout(t - ctx.env.now)
        mission.advance(t)


def run_mission(ctx: RunContext, mission: Mission, timeout_s: float | None) -> RunLog:
    """Run a mission in rounds until ``mission.duration_s``."""
    monitor = MissionMonitor(
        ctx.team,
        ctx.termination,
        ctx.round_s,
        channel_counts=ctx.channel_counts,
        mission=mission,
        after_s=mission.plan.last_event_s,
        end_s=mission.plan.duration_s,
    )
    ctx.env.process(_events_process(ctx, mission))
    process = ctx.env.process(_mission_team(ctx, mission, monitor, timeout_s))
    ctx.env.run(until=process)
    return monitor.run_log(ctx.clock)


def _mission_team(ctx: RunContext, mission: Mission, monitor: MissionMonitor, timeout_s):
    team, protocol = ctx.team, ctx.protocol
    n_agents = len(team.agents)
    features = protocol.sync_features(n_agents)
    states = [protocol.new_state() for _ in team.agents]
    last = (team.winning_bids.copy(), team.winners.copy())
    last_heard = np.full((n_agents, n_agents), -1.0)
    presumed = np.zeros((n_agents, n_agents), dtype=bool)
    last_sent = np.zeros(n_agents, dtype=np.int64)
    beacon_rounds = None if timeout_s is None else max(1, int(timeout_s / (3 * ctx.round_s)))
    sizes: dict[int, int] = {}
    carries = features.pruning.carries_neighbours
    round_index = 0
    while True:
        now = ctx.env.now
        mission.advance(min(now, mission.plan.duration_s))
        heard = _consensus_phase(ctx, features, round_index, absent=~mission.live)
        for i, deliveries in enumerate(heard.arrived):
            for d in deliveries:
                last_heard[i, d.sender] = d.arrival_s
                presumed[i, d.sender] = False
        if timeout_s is not None:
            _presume_failures(ctx, mission, last_heard, presumed, timeout_s)
        mission.update_score()
        live = np.flatnonzero(mission.live)
        build_timed(ctx, live.tolist())
        if ctx.clock is not None:
            ctx.clock.close_round(mission.live)
        seen, last = _observe(team, features, heard, last, round_index, mission.live)
        if ctx.on_round is not None:
            ctx.on_round(round_index, team)
        if monitor.close_round(int(np.count_nonzero(seen.changed))):
            return
        known = int(np.count_nonzero(mission.known))
        if known not in sizes:
            sizes[known] = MessageSizes.measure(known, n_agents, with_neighbours=carries).full
        full, digests, sent_bytes, senders = _send_phase(
            ctx, features, states, seen, last, live.tolist(), sizes[known]
        )
        last_sent[senders] = round_index
        if beacon_rounds is not None:
            quiet = live[round_index - last_sent[live] >= beacon_rounds]
            for i in quiet.tolist():
                digest = state_digest(team.winning_bids[i], team.winners[i])
                ctx.radios[i].send(DigestMessage(i, digest, round_index), ctx.sizes.digest)
                last_sent[i] = round_index
            digests += len(quiet)
            sent_bytes += len(quiet) * ctx.sizes.digest
            mission.record.liveness_beacons += len(quiet)
        monitor.count_sent(full, digests, sent_bytes)
        yield ctx.env.timeout(ctx.round_s)
        round_index += 1
