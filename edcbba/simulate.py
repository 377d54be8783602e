"""Simulate one run: build the world, the medium, the team and its protocol; drive it.

`simulate` has no I/O and measures nothing: it returns an `Outcome` (final states, the
driver's log, the channel's counters), which `edcbba.measure.measure` turns into rows.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import networkx as nx
import numpy as np
import simpy

from edcbba.asyncmode import run_async
from edcbba.core.mission_score import WindowedReward
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import TeamState
from edcbba.core.window_score import TimeWindowReward
from edcbba.messages import MessageSizes
from edcbba.mission import Mission, make_plan
from edcbba.mission_sync import run_mission
from edcbba.outcome import AgentClock, Outcome, RunContext, RunLog, Termination
from edcbba.protocols import make_protocol
from edcbba.spec import RunSpec, replicate_streams
from edcbba.sync import run_sync
from edcbba.trace import run_trace
from edcbba.world import make_mobility, make_world
from netsim import FrameTrace, Medium

__all__ = ["DRIVERS", "simulate"]

#: The driver of each ``algorithm.mode``.
DRIVERS: dict[str, Callable[[RunContext], RunLog]] = {"sync": run_sync, "async": run_async}


def simulate(
    spec: RunSpec,
    trace: bool | FrameTrace = False,
    on_round: Callable[[int, TeamState], None] | None = None,
) -> Outcome:
    """Run the simulation of ``spec`` and return what it produced.

    Args:
        spec: The run.
        trace: Keep every frame's outcome at every agent (`edcbba.trace.run_trace`),
            or the `FrameTrace` to fill in. Tracing never changes the run.
        on_round: Called with a round (async: slice) index and the team's state
            (`RunContext.on_round`); it only reads, so the run is the same.
    """
    sc = spec.scenario
    algo = sc.algorithm
    channel = sc.channel_config
    streams = replicate_streams(sc.seed, spec.replicate)
    world = make_world(sc.world, algo.discount_per_s, streams["agents"], streams["tasks"])
    mobility = make_mobility(sc.world, world.agent_positions_m, streams["mobility"])
    if sc.world.agents.mobility.model == "trace":
        # A trace says where the agents start too.
        world = dataclasses.replace(world, agent_positions_m=mobility.positions_at(0.0))
    mission = None
    team_score = None
    if sc.mission is not None:
        plan = make_plan(sc, world, streams["events"])
        world = plan.world
        team_score = WindowedReward(
            world.task_positions_m, world.task_values, world.task_durations_s,
            plan.task_reference_s, plan.task_earliest_s, plan.task_deadline_s,
            world.agent_speeds_mps, world.discount_per_s,
        )  # fmt: skip
        team = TeamState.initial(world.n_agents, world.n_tasks)
        mission = Mission(plan, team, team_score)
        mission.advance(0.0)
        mobility = mission
    env = simpy.Environment()
    observer = trace if isinstance(trace, FrameTrace) else None
    if trace is True:
        observer = run_trace(world.n_agents)
    start_m = world.agent_positions_m if mission is None else mission.positions_at(0.0)
    if channel.backend == "ns3":
        if observer is not None:
            raise ValueError("a traced run (--trace, show, animate) needs channel.backend netsim")
        from netsim.ns3 import Ns3Medium

        medium = Ns3Medium(env, channel, start_m, streams["channel"], mobility=mobility,
                           reactive=algo.mode == "async")  # fmt: skip
    else:
        medium = Medium(env, channel, start_m, streams["channel"], observer, mobility=mobility)
    try:
        return _drive(algo, channel, world, mission, team_score, env, medium, observer, on_round)
    finally:
        close = getattr(medium, "close", None)
        if close is not None:
            close()


def _drive(algo, channel, world, mission, team_score, env, medium, observer, on_round):
    """Build the team and its context on the medium, run the driver, gather the outcome."""
    protocol = make_protocol(algo.protocol, algo.params)
    # Full messages are sized with the neighbour bitmap whenever the protocol prunes
    # relays in sync mode, in either mode, so that both modes report the same size.
    pruning = protocol.sync_features(world.n_agents).pruning
    sizes = MessageSizes.measure(
        world.n_tasks, world.n_agents, with_neighbours=pruning.carries_neighbours
    )
    ctx = RunContext(
        env=env,
        team=mission.team if mission else TeamState.initial(world.n_agents, world.n_tasks),
        radios=[medium.radio(i) for i in range(world.n_agents)],
        score=team_score if team_score is not None else allocation_score(world),
        protocol=protocol,
        bundle_size=algo.bundle_size,
        round_s=algo.round_s,
        sizes=sizes,
        termination=Termination(
            algo.termination, algo.quiet_rounds or world.n_agents, algo.max_rounds, algo.rounds
        ),
        min_interval_s=algo.min_interval_s,
        # A full message's airtime plus the longest propagation delay within range.
        frame_s=medium.airtime_s(sizes.full) + channel.range_m / channel.propagation_speed_mps,
        on_round=on_round,
        channel_counts=medium.counts,
        broadcasts=getattr(medium, "collect_broadcasts", None),
        send_each=getattr(medium, "send_each", None),
        clock=AgentClock.start(world.n_agents) if algo.time_agents else None,
    )
    if mission is None:
        log = DRIVERS[algo.mode](ctx)
        graph = medium.graph()
    else:
        log = run_mission(ctx, mission, algo.failure_timeout_s)
        known = int(mission.known.sum())
        sizes = MessageSizes.measure(known, world.n_agents, pruning.carries_neighbours)
        graph = mission_graph(mission, channel.range_m)
    return Outcome(
        world, ctx.team.agents, log, medium.counts(), graph, sizes, observer, mission, ctx.score
    )


def allocation_score(world):
    """The score of an allocation run: MIT-ACL's with windows, else the default one."""
    if world.task_windows_s is not None:
        return TimeWindowReward(world)
    return TimeDiscountedReward(world)


def mission_graph(mission: Mission, range_m: float) -> nx.Graph:
    """The live agents' unit-disk graph at the mission's end (positions as ``pos``)."""
    positions = mission.positions_at(mission.now)
    graph = nx.Graph()
    live = np.flatnonzero(mission.live).tolist()
    graph.add_nodes_from((i, {"pos": tuple(map(float, positions[i]))}) for i in live)
    for n, a in enumerate(live):
        for b in live[n + 1 :]:
            distance = float(np.hypot(*(positions[a] - positions[b])))
            if distance <= range_m:
                graph.add_edge(a, b, distance_m=distance)
    return graph
