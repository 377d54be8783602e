"""Measure one run: every results row of a run, built from its spec and its outcome.

The columns are those of `edcbba.schema`, in its order; a test holds the two together.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np

from edcbba.core.convergence import allocation_conflicts, disagreements
from edcbba.core.score import TimeDiscountedReward
from edcbba.core.state import NO_WINNER
from edcbba.outcome import Outcome
from edcbba.scenario import Scenario
from edcbba.schema import MISSION_MEASURES
from edcbba.spec import RunSpec
from edcbba.trace import frame_rows

__all__ = ["RunResult", "failed_result", "measure", "spec_columns"]


@dataclass
class RunResult:
    """The rows one run contributes to each results table.

    ``frames`` holds tuples in `edcbba.schema` column order (one per frame and
    receiver: many), empty unless the run was traced.
    """

    run: dict[str, Any]
    assignments: list[dict[str, Any]] = field(default_factory=list)
    world: list[dict[str, Any]] = field(default_factory=list)
    rounds: list[dict[str, Any]] = field(default_factory=list)
    frames: list[tuple[Any, ...]] = field(default_factory=list)
    tasks: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)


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
    # The swept values as the schema resolved them (a YAML 0 for a float key is 0.0);
    # a list or a mapping (types per agent, counts per type) as its JSON text, so that
    # runs group and pair by it.
    row.update({key: _cell(_resolved(sc, key)) for key, _ in spec.swept})
    return row


def _cell(value: Any) -> Any:
    if isinstance(value, dict | list | tuple):
        return json.dumps(value, separators=(", ", ": "))
    return value


def _resolved(scenario: Scenario, dotted: str) -> Any:
    parts = dotted.split(".")
    node: Any = scenario
    if parts[0] == "channel":
        # As the medium sees it (preset and defaults applied), where it is a field there.
        node, parts = scenario.channel_config, parts[1:]
    for part in parts:
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]  # a list item (events.0.rate_per_s)
        elif isinstance(node, dict):
            node = node.get(part)
        elif hasattr(node, part) and not callable(getattr(node, part)):
            node = getattr(node, part)
        else:
            return _raw(scenario, dotted)
    return node


def _raw(scenario: Scenario, dotted: str) -> Any:
    node: Any = scenario.model_dump()
    for part in dotted.split("."):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            node = node.get(part) if isinstance(node, dict) else None
    return node


def failed_result(spec: RunSpec, error: str, details: str = "") -> RunResult:
    """The row of a run that raised: its parameters and the error, no measures."""
    row = spec_columns(spec)
    row["error"] = error
    row["error_details"] = details
    return RunResult(row)


def _diameter(graph: nx.Graph) -> int | None:
    """The hop diameter, None if the graph is empty or disconnected (`nx.diameter`'s value).

    Breadth-first from every node in scipy's compiled shortest paths: networkx's own
    took seconds at a few hundred agents (`benchmarks/README.md`). A run does not need
    scipy (the analysis does): without it, networkx's.
    """
    if graph.number_of_nodes() == 0:
        return None
    try:
        from scipy.sparse.csgraph import shortest_path
    except ModuleNotFoundError:
        return int(nx.diameter(graph)) if nx.is_connected(graph) else None
    adjacency = nx.to_scipy_sparse_array(graph, nodelist=list(graph.nodes), format="csr")
    hops = shortest_path(adjacency, method="D", directed=False, unweighted=True)
    if np.isinf(hops).any():
        return None
    return int(hops.max())


def _frame_counts(
    at_agreement: Mapping[str, float | int] | None, net: Mapping[str, float | int]
) -> dict[str, Any]:
    """Frames, their on-air bytes and airtime: before agreement (NA if none) and in all."""
    upto = at_agreement or {}
    return {
        "frames": _int_or_none(upto.get("frames")),
        "frames_total": int(net["frames"]),
        "frame_bytes": _int_or_none(upto.get("bytes_sent")),
        "frame_bytes_total": int(net["bytes_sent"]),
        "airtime_s": None if at_agreement is None else float(upto["airtime_s"]),
        "airtime_s_total": float(net["airtime_s"]),
    }


def _int_or_none(value: float | int | None) -> int | None:
    return None if value is None else int(value)


def _mission_measures(outcome: Outcome) -> dict[str, Any]:
    """The mission columns: NA without a mission."""
    mission = outcome.mission
    if mission is None:
        return dict.fromkeys(MISSION_MEASURES)
    record = mission.record
    known = mission.known
    completed = known & ~np.isnan(record.completed_s)
    latency = (record.first_assigned_s - mission.plan.task_arrival_s)[known]
    latency = latency[~np.isnan(latency)]
    presumed = [e for e in record.events if e[1] == "failure_presumed"]
    failed_at = {e[2]: e[0] for e in record.events if e[1] == "agent_failure"}
    false = sum(1 for e in presumed if e[4] not in failed_at or failed_at[e[4]] > e[0])
    return {
        "tasks_total": int(known.sum()),
        "tasks_completed": int(completed.sum()),
        "tasks_unfinished": int(known.sum() - completed.sum()),
        "tasks_served_twice": int(np.count_nonzero(record.services >= 2)),
        "reward_realised": float(record.reward.sum()),
        "assignment_latency_mean_s": float(latency.mean()) if latency.size else None,
        "assignment_latency_max_s": float(latency.max()) if latency.size else None,
        "agents_failed": len(failed_at),
        "failures_presumed": len(presumed),
        "false_presumptions": false,
        "liveness_beacons": record.liveness_beacons,
    }


def _measures(spec: RunSpec, outcome: Outcome, held: set[int]) -> dict[str, Any]:
    """The measure columns of a completed run, in the schema's order (wall time apart)."""
    log, net, sizes, states = outcome.log, outcome.channel, outcome.sizes, outcome.states
    world = outcome.world
    score = outcome.score if outcome.score is not None else TimeDiscountedReward(world)
    mission = outcome.mission
    if mission is not None:
        # The agents alive at the end; what they plan from where they are.
        states = [s for s in states if mission.live[s.index]]
        score = mission.score
    n_min = min(world.n_tasks, spec.scenario.algorithm.bundle_size * world.n_agents)
    diameter = _diameter(outcome.graph)
    upto, total = log.to_agreement, log.total
    return {
        "converged": log.converged,
        "convergence_round": log.convergence_round,
        "convergence_time_s": log.convergence_time_s,
        "rounds": log.rounds,
        **_frame_counts(log.channel_at_agreement, net),
        "broadcasts": None if upto is None else upto.broadcasts,
        "broadcasts_total": total.broadcasts,
        "digests": None if upto is None else upto.digests,
        "digests_total": total.digests,
        "message_bytes": sizes.full,
        "digest_bytes": sizes.digest,
        "bytes_sent": None if upto is None else upto.bytes,
        "bytes_sent_total": total.bytes,
        "transmissions": int(net["transmissions"]),
        "receptions": int(net["receptions"]),
        **{key: int(value) for key, value in net.items() if key.startswith("drops_")},
        "topology_changes": int(net["topology_changes"]),
        "busy_fraction": float(net["busy_fraction"]),
        "total_score": float(sum(score.path_score(s.index, s.path) for s in states)),
        "total_distance_m": (
            float(sum(score.path_length_m(s.index, s.path) for s in states))
            if mission is None
            else mission.record.distance_m
        ),
        "assigned_tasks": len(held),
        "n_min": n_min,
        "conflicts": allocation_conflicts(states) if states else 0,
        "disagreements": disagreements(states) if states else 0,
        "unassigned_claims": int(sum(np.count_nonzero(s.winners == NO_WINNER) for s in states)),
        "diameter": diameter,
        "round_bound": n_min * diameter if diameter is not None else None,
        **_mission_measures(outcome),
    }


def measure(spec: RunSpec, outcome: Outcome, wall_time_s: float | None = None) -> RunResult:
    """Every results row of a completed run.

    Args:
        spec: the run's specification.
        outcome: what its simulation produced.
        wall_time_s: how long the run took on its worker, if measured.
    """
    run_id = spec.run_id
    mission = outcome.mission
    score = outcome.score if outcome.score is not None else TimeDiscountedReward(outcome.world)
    assignments = [
        {
            "run_id": run_id,
            "agent": state.index,
            "order": order,
            "task": int(task),
            "bid": float(state.winning_bids[task]),
            "start_s": float(start),
        }
        for state in outcome.states
        if mission is None or mission.live[state.index]
        for order, (task, start) in enumerate(
            zip(state.path, score.planned_starts_s(state.index, state.path), strict=True)
        )
    ]
    row = spec_columns(spec)
    row.update(_measures(spec, outcome, {a["task"] for a in assignments}))
    timed = outcome.log.agent_round_s
    row.update({
        "wall_time_s": wall_time_s,
        "agent_round_mean_s": None if timed is None else timed[0],
        "agent_round_max_s": None if timed is None else timed[1],
        "error": None,
        "error_details": None,
    })  # fmt: skip
    world = outcome.world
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
        for r, entry in enumerate(outcome.log.entries)
    ]
    trace = outcome.trace
    frames = frame_rows(run_id, trace) if trace is not None else []
    tasks, events = _mission_rows(run_id, outcome)
    return RunResult(row, assignments, world_rows, round_rows, frames, tasks, events)


def _na(value: float) -> float | None:
    return None if np.isnan(value) else float(value)


def _mission_rows(run_id: str, outcome: Outcome) -> tuple[list[dict], list[dict]]:
    """The tasks and events rows of a mission (none otherwise)."""
    mission = outcome.mission
    if mission is None:
        return [], []
    record, plan = mission.record, mission.plan
    tasks = [
        {
            "run_id": run_id,
            "task": j,
            "arrival_s": float(plan.task_arrival_s[j]),
            "first_assigned_s": _na(record.first_assigned_s[j]),
            "completed_s": _na(record.completed_s[j]),
            "agent": int(record.completed_by[j]) if record.completed_by[j] >= 0 else None,
            "reward": float(record.reward[j]),
            "services": int(record.services[j]),
        }
        for j in np.flatnonzero(mission.known).tolist()
    ]
    events = [
        {"run_id": run_id, "t_s": float(t), "kind": kind, "agent": agent, "task": task,
         "peer": peer}
        for t, kind, agent, task, peer in sorted(record.events, key=lambda e: e[0])
    ]  # fmt: skip
    return tasks, events
