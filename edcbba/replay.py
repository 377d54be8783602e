"""One run replayed round by round: each agent's path and the frames of each round.

`replay` simulates a run once, traced, with a round observer (`RunContext.on_round`)
that copies every agent's path; neither changes the run. Sync mode: the paths at each
round. Async mode: rounds are slices of ``round_s``; a slice shows the paths after the
last change within it (or the slice before's, if nothing changed). The frames of round
r are those that started during it; for each, its sender, its kind (``full`` or
``digest``) and the agents in range that did not receive it (loss, collision, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from edcbba.core.state import TeamState
from edcbba.simulate import simulate
from edcbba.spec import RunSpec
from netsim.radio import OK, RANGE
from netsim.trace import UNFINISHED

__all__ = ["Replay", "RoundFrames", "replay"]


@dataclass(frozen=True)
class RoundFrames:
    """What went on the air in one round.

    Attributes:
        senders: the sender of each frame that started in the round.
        kinds: ``full`` or ``digest``, per frame.
        lost: per frame, the agents in range that did not receive it.
    """

    senders: list[int]
    kinds: list[str]
    lost: list[list[int]]


@dataclass(frozen=True)
class Replay:
    """A run, round by round.

    Attributes:
        agents_m: (N_a, 2) agent positions.
        tasks_m: (N_t, 2) task positions.
        links: pairs of agents in communication range.
        area_m: the area's size.
        paths: per round, each agent's path (tasks in visiting order) at that round.
        frames: per round, its `RoundFrames`.
        convergence_round: the first agreed round, None if never.
        mode: ``sync`` (rounds) or ``async`` (slices of ``round_s``).
        round_s: the length of a round or slice.
        positions: a mission: per round, every agent's position at its start (None:
            the agents stay at ``agents_m``).
        live: a mission: per round, which agents are alive.
        task_status: a mission: per round and task, 0 not arrived, 1 open, 2 being
            served, 3 done.
        range_m: a mission: the communication range (links are redrawn per round).
    """

    agents_m: np.ndarray
    tasks_m: np.ndarray
    links: list[tuple[int, int]]
    area_m: tuple[float, float]
    paths: list[list[list[int]]]
    frames: list[RoundFrames]
    convergence_round: int | None
    mode: str = "sync"
    round_s: float = 1.0
    positions: list[np.ndarray] | None = None
    live: list[np.ndarray] | None = None
    task_status: list[np.ndarray] | None = None
    range_m: float | None = None


def replay(spec: RunSpec) -> Replay:
    """Simulate ``spec`` traced, keeping every agent's path at every round (or slice)."""
    seen: dict[int, list[list[int]]] = {}

    def keep(round_index: int, team: TeamState) -> None:
        # Async: called at every change; the last one in a slice stands for it.
        seen[round_index] = [list(agent.path) for agent in team.agents]

    outcome = simulate(spec, trace=True, on_round=keep)
    paths = _filled(seen, len(outcome.log.entries), len(outcome.states))
    trace = outcome.trace
    per_frame = trace.frames()
    codes = trace.outcomes()
    kinds = trace.info()
    round_s = spec.scenario.algorithm.round_s
    rounds = [RoundFrames([], [], []) for _ in paths]
    which = np.floor(per_frame["t_start_s"] / round_s + 1e-9).astype(np.int64)
    # Clamped as the async log counts its sends: a frame after the last slice's start is its.
    which = np.minimum(which, len(rounds) - 1)
    for f, r in enumerate(which):
        sender = int(per_frame["sender"][f])
        row = codes[f]
        dropped = (row != OK) & (row != RANGE) & (row != UNFINISHED)
        dropped[sender] = False
        rounds[r].senders.append(sender)
        rounds[r].kinds.append(str(kinds[f]))
        rounds[r].lost.append([int(a) for a in np.flatnonzero(dropped)])
    world = outcome.world
    mission = {} if outcome.mission is None else _mission_frames(outcome.mission, len(paths),
                                                                round_s)  # fmt: skip
    return Replay(
        agents_m=np.asarray(world.agent_positions_m),
        tasks_m=np.asarray(world.task_positions_m),
        links=[(int(a), int(b)) for a, b in outcome.graph.edges()],
        area_m=tuple(spec.scenario.world.area_m),
        paths=paths,
        frames=rounds,
        convergence_round=outcome.log.convergence_round,
        mode=spec.scenario.algorithm.mode,
        round_s=round_s,
        range_m=spec.scenario.channel_config.range_m if mission else None,
        **mission,
    )


def _mission_frames(mission, n_rounds: int, round_s: float) -> dict:
    """Per round of a mission: positions, who lives, each task's status (from its events)."""
    times = [r * round_s for r in range(n_rounds)]
    plan, events = mission.plan, mission.record.events
    n_agents = plan.world.n_agents
    positions = [mission.positions_at(t).copy() for t in times]
    live, status = [], []
    for t in times:
        alive = plan.agent_join_s[:n_agents] <= t
        state = np.where(plan.task_arrival_s <= t, 1, 0)
        for when, kind, agent, task, _ in events:
            if when > t:
                continue
            if kind == "agent_failure":
                alive[agent] = False
            elif kind == "service_start":
                state[task] = max(state[task], 2)
            elif kind == "service_end":
                state[task] = 3
            elif kind == "service_lost" and state[task] == 2:
                state[task] = 1
        live.append(alive)
        status.append(state.astype(np.int8))
    return {"positions": positions, "live": live, "task_status": status}


def _filled(seen: dict[int, list[list[int]]], n_rounds: int, n_agents: int) -> list:
    """One entry per round: its paths, or the last round's before it where none were kept."""
    paths, last = [], [[] for _ in range(n_agents)]
    for r in range(n_rounds):
        last = seen.get(r, last)
        paths.append(last)
    return paths
