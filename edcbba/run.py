"""One run: build the world, the medium, the agents and the monitor; simulate; measure.

``run_one`` has no I/O. It returns plain rows for the results store.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np
import simpy

from edcbba.asyncmode import AsyncMonitor, AsyncSummary, run_async
from edcbba.core.convergence import allocation_conflicts, disagreements
from edcbba.core.policy import make_protocol
from edcbba.core.score import TimeDiscountedReward, World
from edcbba.core.state import NO_WINNER, AgentState, TeamState
from edcbba.messages import MessageSizes
from edcbba.scenario import Scenario
from edcbba.sync import SyncMonitor, sync_team
from edcbba.world import make_world
from netsim import Medium

#: Purposes of the random streams of a replicate, in spawn order. New ones go at the end.
STREAMS = ("agents", "tasks", "channel", "algorithm")


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run.

    Attributes:
        scenario: the scenario with this run's sweep values applied (no sweep left).
        replicate: replicate index; selects the random streams.
        swept: the sweep values of this run, dotted key -> value.
        index: position in the batch, for ordering.
    """

    scenario: Scenario
    replicate: int
    swept: tuple[tuple[str, Any], ...] = ()
    index: int = 0

    @property
    def run_id(self) -> str:
        """A stable hash of every parameter of the run and its replicate."""
        data = self.scenario.model_dump(mode="json", exclude={"name", "replicates", "sweep"})
        text = json.dumps({"run": data, "replicate": self.replicate}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class RunResult:
    """The rows one run contributes to each results table."""

    run: dict[str, Any]
    assignments: list[dict[str, Any]] = field(default_factory=list)
    world: list[dict[str, Any]] = field(default_factory=list)
    rounds: list[dict[str, Any]] = field(default_factory=list)


def replicate_streams(seed: int, replicate: int) -> dict[str, np.random.Generator]:
    """One generator per purpose for a replicate, the same whatever else is swept."""
    root = np.random.SeedSequence(seed, spawn_key=(replicate,))
    return {
        name: np.random.default_rng(child)
        for name, child in zip(STREAMS, root.spawn(len(STREAMS)), strict=True)
    }


def _diameter(graph: nx.Graph) -> int | None:
    if graph.number_of_nodes() == 0 or not nx.is_connected(graph):
        return None
    return int(nx.diameter(graph))


def simulate(
    spec: RunSpec,
) -> tuple[World, list[AgentState], SyncMonitor | AsyncSummary, Medium, MessageSizes]:
    """Run the simulation of ``spec`` and return its final state (for tests and tools)."""
    sc = spec.scenario
    algo = sc.algorithm
    streams = replicate_streams(sc.seed, spec.replicate)
    world = make_world(sc.world, algo.discount_per_s, streams["agents"], streams["tasks"])
    env = simpy.Environment()
    medium = Medium(env, sc.channel_config, world.agent_positions_m, streams["channel"])
    score = TimeDiscountedReward(world)
    team = TeamState.initial(world.n_agents, world.n_tasks)
    quiet_rounds = algo.quiet_rounds or world.n_agents
    policies = [make_protocol(algo.protocol, algo.params) for _ in range(world.n_agents)]
    sizes = MessageSizes.measure(
        world.n_tasks, world.n_agents, with_neighbours=policies[0].uses_pruning
    )
    radios = [medium.radio(i) for i in range(world.n_agents)]
    if algo.mode == "async":
        monitor = AsyncMonitor(
            env,
            team,
            termination=algo.termination,
            quiet_s=quiet_rounds * algo.round_s,
            max_s=algo.max_rounds * algo.round_s,
            fixed_s=algo.rounds * algo.round_s if algo.rounds else None,
        )
        channel = sc.channel_config
        frame_s = medium.airtime_s(sizes.full) + channel.range_m / channel.propagation_speed_mps
        run_async(
            env, team, radios, score, policies, algo.bundle_size, algo.round_s,
            algo.min_interval_s, frame_s, sizes, monitor,
        )  # fmt: skip
        return world, team.agents, AsyncSummary(monitor, algo.round_s, env.now), medium, sizes
    monitor = SyncMonitor(
        team,
        termination=algo.termination,
        quiet_rounds=quiet_rounds,
        max_rounds=algo.max_rounds,
        fixed_rounds=algo.rounds,
        round_s=algo.round_s,
    )
    process = env.process(
        sync_team(
            env, team, radios, score, policies, algo.bundle_size, algo.round_s, sizes, monitor,
        )
    )
    env.run(until=process)
    return world, team.agents, monitor, medium, sizes


def spec_columns(spec: RunSpec) -> dict[str, Any]:
    """Identifiers and parameters of a run: the leading columns of its row."""
    sc = spec.scenario
    channel = sc.channel_config
    row: dict[str, Any] = {
        "run_id": spec.run_id,
        "scenario": sc.name,
        "replicate": spec.replicate,
        "seed": sc.seed,
        "protocol": sc.algorithm.protocol,
        "mode": sc.algorithm.mode,
        "n_agents": sc.world.agents.count,
        "n_tasks": sc.world.tasks.count,
        "bundle_size": sc.algorithm.bundle_size,
        "range_m": channel.range_m,
        "bitrate_bps": channel.bitrate_bps,
        "loss_model": channel.loss.model,
        "loss_p": channel.loss.p,
        "loss_mean": channel.loss.mean_loss(),
        "reception": channel.reception,
        "mac": channel.mac.kind,
    }
    # The swept values as the schema resolved them (a YAML 0 for a float key is 0.0).
    row.update({key: _resolved(sc, key) for key, _ in spec.swept})
    return row


def _resolved(scenario: Scenario, dotted: str) -> Any:
    parts = dotted.split(".")
    node: Any = scenario
    if parts[0] == "channel":
        # As the medium sees it (preset and defaults applied), where it is a field there.
        node, parts = scenario.channel_config, parts[1:]
    for part in parts:
        if isinstance(node, dict):
            node = node.get(part)
        elif hasattr(node, part):
            node = getattr(node, part)
        else:
            return _raw(scenario, dotted)
    return node


def _raw(scenario: Scenario, dotted: str) -> Any:
    node: Any = scenario.model_dump()
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def failed_result(spec: RunSpec, error: str, details: str = "") -> RunResult:
    """The row of a run that raised: its parameters and the error, no measures."""
    row = spec_columns(spec)
    row["error"] = error
    row["error_details"] = details
    return RunResult(row)


def run_one(spec: RunSpec) -> RunResult:
    """Simulate one run and measure it: the DESIGN.md results columns."""
    started = time.perf_counter()
    sc = spec.scenario
    world, states, monitor, medium, sizes = simulate(spec)
    score = TimeDiscountedReward(world)
    run_id = spec.run_id
    diameter = _diameter(medium.graph())
    n_min = min(world.n_tasks, sc.algorithm.bundle_size * world.n_agents)
    converged = monitor.convergence_round is not None
    total = monitor.totals()
    # Counted up to convergence: what was sent in the rounds before the agreed round.
    upto = monitor.totals(monitor.convergence_round) if converged else total
    net = medium.counts()

    assignments = []
    for state in states:
        for order, task in enumerate(state.path):
            assignments.append(
                {
                    "run_id": run_id,
                    "agent": state.index,
                    "order": order,
                    "task": int(task),
                    "bid": float(state.winning_bids[task]),
                }
            )
    held = {row["task"] for row in assignments}
    row = spec_columns(spec)
    row.update(
        {
            "converged": converged,
            "convergence_round": monitor.convergence_round,
            "convergence_time_s": monitor.convergence_time_s,
            "rounds": monitor.rounds,
            "broadcasts": upto["broadcasts"],
            "broadcasts_total": total["broadcasts"],
            "digests": upto["digests"],
            "digests_total": total["digests"],
            "messages_full": total["broadcasts"],
            "messages_digest": total["digests"],
            "message_bytes": sizes.full,
            "digest_bytes": sizes.digest,
            "bytes_sent": upto["bytes"],
            "bytes_sent_total": total["bytes"],
            "transmissions": int(net["transmissions"]),
            "frames": int(net.get("frames", net["transmissions"])),
            "receptions": int(net["receptions"]),
            **{key: int(value) for key, value in net.items() if key.startswith("drops_")},
            "airtime_s": float(net["airtime_s"]),
            "busy_fraction": float(net.get("busy_fraction", 0.0)),
            "total_score": float(sum(score.path_score(s.index, s.path) for s in states)),
            "total_distance_m": float(sum(score.path_length_m(s.index, s.path) for s in states)),
            "assigned_tasks": len(held),
            "n_min": n_min,
            "conflicts": allocation_conflicts(states),
            "disagreements": disagreements(states),
            "unassigned_claims": int(
                sum(np.count_nonzero(s.winners == NO_WINNER) for s in states)
            ),
            "diameter": diameter,
            "round_bound": n_min * diameter if diameter is not None else None,
            "wall_time_s": time.perf_counter() - started,
            "error": None,
            "error_details": None,
        }
    )
    world_rows = [
        {"run_id": run_id, "kind": "agent", "id": i, "x": float(x), "y": float(y)}
        for i, (x, y) in enumerate(world.agent_positions_m)
    ] + [
        {"run_id": run_id, "kind": "task", "id": j, "x": float(x), "y": float(y)}
        for j, (x, y) in enumerate(world.task_positions_m)
    ]
    round_rows = [
        {
            "run_id": run_id,
            "round": r,
            "broadcasts": entry.broadcasts,
            "digests": entry.digests,
            "changed_agents": entry.changed_agents,
        }
        for r, entry in enumerate(monitor.log)
    ]
    return RunResult(row, assignments, world_rows, round_rows)
