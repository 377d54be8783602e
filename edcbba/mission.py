"""Mission mode: agents fly their paths and serve tasks while they go on allocating.

`make_plan` draws, at the start of a run, everything the mission will hold: every task
(those of ``world.tasks`` arrive at 0, the others at their events' times), every agent
(those that join later take the next ids) and every crash, from the run's ``events``
stream, so the team's tables are sized once and a replicate's events are the same for
every protocol.

`Mission` is the physical side of the run, which no agent's view decides alone:

- Motion (`positions_at`, the medium's mobility model): an agent flies in a straight
  line at its speed to the first task of its path, waits there for the task's window
  to open, and serves it for the task's duration. Where it has been is kept as
  waypoints; where it goes next is predicted from its current path, which changes
  only at round starts.
- Service: when an agent starts serving task j it commits to it: its bid on j becomes
  ``inf`` (no bid can beat a task under way, so the claim spreads by the ordinary
  consensus), and j leaves its bundle and path. The task's reward is
  ``value exp(-discount (start - reference))``, earned when that service ends. An
  agent that reaches a task after its deadline drops it. An agent that believes it
  won a task another agent already serves serves it too: that task is served twice.
- Events, at their exact times: tasks become known to every live agent (the mission's
  operator announces them; this is not counted on the channel), agents crash (silent;
  a service under way is lost), agents join where they appear.

A crashed agent, or one that has not joined yet, is placed far outside the area, so
the channel neither delivers to it nor hears from it.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from edcbba.core.mission_score import WindowedReward
from edcbba.core.score import World
from edcbba.core.state import NO_WINNER, TeamState
from edcbba.scenario import Scenario
from edcbba.scenario_mission import generated_bound

__all__ = ["FAR_M", "Mission", "MissionPlan", "MissionRecord", "make_plan"]

#: Where an absent agent is: this far outside the area, and this far from any other.
FAR_M = 1e12


@dataclass(frozen=True)
class MissionPlan:
    """Every task, agent and crash of a mission, drawn at its start.

    Attributes:
        world: every agent (at its start or join position) and every task.
        task_arrival_s: when each task becomes known.
        task_earliest_s: the earliest start of each task's service (absolute).
        task_deadline_s: the latest start (absolute; ``inf``: none).
        agent_join_s: when each agent appears (0 for the starting team).
        failures: ``(t_s, agent)`` crashes in time order.
        duration_s: the mission's length.
    """

    world: World
    task_arrival_s: np.ndarray
    task_earliest_s: np.ndarray
    task_deadline_s: np.ndarray
    agent_join_s: np.ndarray
    failures: tuple[tuple[float, int], ...]
    duration_s: float

    @property
    def task_reference_s(self) -> np.ndarray:
        """Where each task's discount starts: its window's opening (its arrival, at least)."""
        return self.task_earliest_s

    @property
    def last_event_s(self) -> float:
        """The time of the last arrival, join or crash (0 if none)."""
        times = [0.0, *self.task_arrival_s.tolist(), *self.agent_join_s.tolist()]
        times += [t for t, _ in self.failures]
        return max(times)


def _window(arrival: np.ndarray, earliest: float | None, deadline: float | None):
    early = arrival + (earliest or 0.0)
    late = arrival + (deadline if deadline is not None else math.inf)
    return early, late


def make_plan(sc: Scenario, world: World, rng: np.random.Generator) -> MissionPlan:
    """Draw the mission's tasks, agents and crashes (joins first, then tasks, then crashes)."""
    assert sc.mission is not None
    duration = sc.mission.duration_s
    width, height = sc.world.area_m
    defaults = sc.world.tasks
    area = ((0.0, 0.0), (width, height))

    def placed(event) -> np.ndarray:
        if event.positions is not None:
            return np.asarray(event.positions, dtype=np.float64).reshape(-1, 2)
        return rng.uniform(*area, size=(event.count, 2))

    order = sorted(range(len(sc.events)), key=lambda n: sc.events[n].at_s or 0.0)
    # Joins, in time order (the ids validation assigned).
    agent_pos = [world.agent_positions_m]
    join_s = [np.zeros(world.n_agents)]
    for n in order:
        event = sc.events[n]
        if event.kind == "agent_join":
            where = placed(event)
            agent_pos.append(where)
            join_s.append(np.full(where.shape[0], event.at_s))
    # Tasks: the world's, then each arrival event's (in time order), then generated ones.
    early, late = _window(np.zeros(world.n_tasks), defaults.earliest_s, defaults.deadline_s)
    batches = [(np.zeros(world.n_tasks), world.task_positions_m, world.task_values,
                world.task_durations_s, early, late)]  # fmt: skip
    for n in [*order, *(m for m in range(len(sc.events)) if sc.events[m].at_s is None)]:
        event = sc.events[n]
        if event.kind not in ("task_arrival", "task_arrivals"):
            continue
        if event.kind == "task_arrival":
            where = placed(event)
            times = np.full(where.shape[0], event.at_s)
        else:
            start, end = event.span_s(duration)
            expected = event.rate_per_s * (end - start)
            count = min(int(rng.poisson(expected)), generated_bound(expected))
            times = np.sort(rng.uniform(start, end, size=count))
            where = rng.uniform(*area, size=(count, 2))
        value = event.value if event.value is not None else defaults.value
        service = event.duration_s if event.duration_s is not None else defaults.duration_s
        earliest = event.earliest_s if event.earliest_s is not None else defaults.earliest_s
        deadline = event.deadline_s if event.deadline_s is not None else defaults.deadline_s
        early, late = _window(times, earliest, deadline)
        k = times.shape[0]
        batches.append((times, where, np.full(k, value), np.full(k, service), early, late))
    columns = [np.concatenate(parts) for parts in zip(*batches, strict=True)]
    arrival, positions, values, durations, early, late = columns
    by_time = np.argsort(arrival, kind="stable")
    arrival, positions, values, durations = (a[by_time] for a in (arrival, positions, values,
                                                                     durations))  # fmt: skip
    early, late = early[by_time], late[by_time]
    agents_m = np.concatenate(agent_pos)
    joins = np.concatenate(join_s)
    failures = _crashes(sc, joins, duration, rng)
    joined = agents_m.shape[0] - world.n_agents
    speeds = np.concatenate([world.agent_speeds_mps, np.full(joined, world.agent_speeds_mps[0])])
    full = World(
        agent_positions_m=agents_m,
        agent_speeds_mps=speeds,
        task_positions_m=positions,
        task_values=values,
        task_durations_s=durations,
        discount_per_s=world.discount_per_s,
    )
    return MissionPlan(full, arrival, early, late, joins, failures, duration)


def _crashes(sc: Scenario, joins: np.ndarray, duration: float, rng: np.random.Generator):
    """Every crash in time order; a generated one picks among the agents alive then."""
    timed: list[tuple[float, int, int | None]] = []
    for n, event in enumerate(sc.events):
        if event.kind == "agent_failure":
            timed.extend((event.at_s, n, agent) for agent in event.agents)
        elif event.kind == "agent_failures":
            start, end = event.span_s(duration)
            expected = event.rate_per_s * (end - start)
            count = min(int(rng.poisson(expected)), generated_bound(expected))
            timed.extend((float(t), n, None) for t in np.sort(rng.uniform(start, end, count)))
    timed.sort(key=lambda item: (item[0], item[1]))
    dead: set[int] = set()
    out = []
    for t, _, agent in timed:
        if agent is None:
            alive = [a for a in range(joins.shape[0]) if joins[a] <= t and a not in dead]
            if not alive:
                continue
            agent = alive[int(rng.integers(len(alive)))]
        if agent in dead:
            continue
        dead.add(agent)
        out.append((t, agent))
    return tuple(out)


@dataclass
class MissionRecord:
    """What happened in a mission, for the results tables.

    Attributes:
        events: ``(t_s, kind, agent, task, peer)`` rows in time order; kinds
            task_arrival, agent_join, agent_failure, service_start, service_end,
            service_lost, task_dropped, failure_presumed (``agent`` presumed ``peer``).
        first_assigned_s: per task, the first round start at which every live agent
            named the same live winner (NaN: never).
        completed_s, completed_by, reward: per task, the first completed service.
        services: per task, how many services of it started.
    """

    n_tasks: int
    events: list[tuple[float, str, int | None, int | None, int | None]] = field(
        default_factory=list
    )
    first_assigned_s: np.ndarray = field(init=False)
    completed_s: np.ndarray = field(init=False)
    completed_by: np.ndarray = field(init=False)
    reward: np.ndarray = field(init=False)
    services: np.ndarray = field(init=False)
    liveness_beacons: int = 0
    distance_m: float = 0.0

    def __post_init__(self) -> None:
        self.first_assigned_s = np.full(self.n_tasks, np.nan)
        self.completed_s = np.full(self.n_tasks, np.nan)
        self.completed_by = np.full(self.n_tasks, -1, dtype=np.int64)
        self.reward = np.zeros(self.n_tasks)
        self.services = np.zeros(self.n_tasks, dtype=np.int64)


class Mission:
    """The mission's physical state: who is alive, where, serving what; the events.

    Args:
        plan: the mission's draws.
        team: the team's views; service commits write into them.
        score: the planning score; its origins and available tasks are kept here.

    Attributes:
        moving: always True (the medium asks for positions at every frame).
        live: agents that have joined and not crashed.
        known: tasks that have arrived.
    """

    moving = True

    def __init__(self, plan: MissionPlan, team: TeamState, score: WindowedReward) -> None:
        world = plan.world
        self.plan = plan
        self.team = team
        self.score = score
        n_agents, n_tasks = world.n_agents, world.n_tasks
        self.n = n_agents
        self.live = np.zeros(n_agents, dtype=bool)
        self.known = np.zeros(n_tasks, dtype=bool)
        self.record = MissionRecord(n_tasks)
        self._tasks_m = world.task_positions_m
        self._speeds = world.agent_speeds_mps
        self._far = np.column_stack(
            [-FAR_M * (1.0 + np.arange(n_agents)), np.full(n_agents, -FAR_M)]
        )
        self._pos = self._far.copy()
        self._clock = np.zeros(n_agents)
        self._serving = np.full(n_agents, -1, dtype=np.int64)
        self._busy_until = np.zeros(n_agents)
        self._service_start = np.zeros(n_agents)
        self._history_t: list[list[float]] = [[0.0] for _ in range(n_agents)]
        self._history_m: list[list[np.ndarray]] = [[self._far[i].copy()] for i in range(n_agents)]
        self.now = -math.inf
        # Every event, in time order: (t, order, kind, payload).
        timeline: list[tuple[float, int, str, int]] = []
        timeline += [(float(t), 0, "join", a) for a, t in enumerate(plan.agent_join_s)]
        timeline += [(float(t), 1, "crash", a) for t, a in plan.failures]
        timeline += [(float(t), 2, "task", j) for j, t in enumerate(plan.task_arrival_s)]
        timeline.sort()
        self._timeline = timeline
        self._next = 0
        self.changed_tasks = False
        self._cache: tuple[float, np.ndarray] | None = None

    def event_times(self) -> list[float]:
        """The distinct times after 0 at which something happens, in order."""
        return sorted({t for t, *_ in self._timeline if t > 0.0})

    # The medium's mobility model ---------------------------------------------------

    @property
    def start_m(self) -> np.ndarray:
        """Positions at time 0 (the medium is built with them)."""
        return self.positions_at(0.0)

    def positions_at(self, t_s: float) -> np.ndarray:
        """``(n, 2)`` positions at `t_s`: flown (waypoints) or predicted from the paths."""
        if self._cache is not None and self._cache[0] == t_s:
            return self._cache[1]
        out = np.empty((self.n, 2))
        for i in range(self.n):
            if t_s >= self._clock[i] and t_s >= self.now:
                out[i] = self._predict(i, t_s)
            else:
                out[i] = self._flown(i, t_s)
        self._cache = (t_s, out)
        return out

    def _flown(self, i: int, t_s: float) -> np.ndarray:
        times, points = self._history_t[i], self._history_m[i]
        k = bisect.bisect_right(times, t_s)
        if k == 0:
            return points[0]
        if k == len(times):
            return points[-1]
        t0, t1 = times[k - 1], times[k]
        if t1 <= t0:
            return points[k]
        frac = (t_s - t0) / (t1 - t0)
        return points[k - 1] + frac * (points[k] - points[k - 1])

    def _predict(self, i: int, t_s: float) -> np.ndarray:
        if not self.live[i]:
            return self._pos[i]
        pos, clock = self._pos[i].copy(), self._clock[i]
        if self._serving[i] >= 0:
            if self._busy_until[i] >= t_s:
                return pos
            clock = self._busy_until[i]
        for task in self.team.agents[i].path:
            goal = self._tasks_m[task]
            gap = float(np.hypot(*(goal - pos)))
            arrive = clock + gap / self._speeds[i]
            if arrive >= t_s:
                if gap == 0.0:
                    return pos
                return pos + (goal - pos) * ((t_s - clock) * self._speeds[i] / gap)
            pos = goal.copy()
            start = max(arrive, self.plan.task_earliest_s[task])
            end = start + self.plan.world.task_durations_s[task]
            if end >= t_s:
                return pos
            clock = end
        return pos

    def track(self, i: int) -> np.ndarray:
        """``(k, 2)`` waypoints agent `i` flew through while present, in time order."""
        points = np.array(self._history_m[i])
        return points[np.abs(points).max(axis=1) < FAR_M / 2]

    # Advancing time ------------------------------------------------------------------

    def advance(self, t_s: float) -> None:
        """Everything up to `t_s`: motion, services, arrivals, joins, crashes, in time order."""
        if t_s <= self.now:
            return
        self._cache = None
        timeline = self._timeline
        while self._next < len(timeline) and timeline[self._next][0] <= t_s:
            t, _, kind, who = timeline[self._next]
            self._move_all(t)
            self._happen(t, kind, who)
            self._next += 1
        self._move_all(t_s)
        self.now = t_s

    def _happen(self, t: float, kind: str, who: int) -> None:
        events = self.record.events
        if kind == "task":
            self.known[who] = True
            self.changed_tasks = True
            events.append((t, "task_arrival", None, who, None))
        elif kind == "join":
            self.live[who] = True
            self._pos[who] = self.plan.world.agent_positions_m[who]
            self._clock[who] = t
            self._waypoint(who, t)
            events.append((t, "agent_join", who, None, None))
        else:
            if not self.live[who]:
                return
            if self._serving[who] >= 0:
                events.append((t, "service_lost", who, int(self._serving[who]), None))
                self._serving[who] = -1
            self._waypoint(who, t)
            self.live[who] = False
            self._pos[who] = self._far[who]
            self._clock[who] = t
            self._waypoint(who, t)
            events.append((t, "agent_failure", who, None, None))

    def _waypoint(self, i: int, t: float) -> None:
        times, points = self._history_t[i], self._history_m[i]
        if times and times[-1] == t and np.array_equal(points[-1], self._pos[i]):
            return
        times.append(t)
        points.append(self._pos[i].copy())

    def _move_all(self, t_s: float) -> None:
        for i in np.flatnonzero(self.live):
            self._move(int(i), t_s)

    def _move(self, i: int, t_to: float) -> None:
        """Agent `i` executes its path from its clock to `t_to`."""
        agent = self.team.agents[i]
        speed = self._speeds[i]
        plan = self.plan
        while self._clock[i] < t_to:
            clock = self._clock[i]
            if self._serving[i] >= 0:
                if self._busy_until[i] > t_to:
                    self._clock[i] = t_to
                    break
                self._complete(i, self._busy_until[i])
                continue
            if not agent.path:
                self._clock[i] = t_to
                break
            task = agent.path[0]
            goal = self._tasks_m[task]
            gap = float(np.hypot(*(goal - self._pos[i])))
            arrive = clock + gap / speed
            if arrive > t_to:
                step = (t_to - clock) * speed
                self._pos[i] = self._pos[i] + (goal - self._pos[i]) * (step / gap)
                self.record.distance_m += step
                self._clock[i] = t_to
                break
            if gap > 0.0:
                self.record.distance_m += gap
                self._pos[i] = goal.copy()
                self._clock[i] = arrive
                self._waypoint(i, arrive)
            start = max(arrive, plan.task_earliest_s[task])
            if start > plan.task_deadline_s[task]:
                self._drop(i, task, arrive)
                continue
            if start > t_to:
                self._clock[i] = t_to
                break
            self._begin(i, task, start)
        self._waypoint(i, t_to)

    def _drop(self, i: int, task: int, t: float) -> None:
        agent = self.team.agents[i]
        agent.path.remove(task)
        agent.bundle.remove(task)
        if agent.winners[task] == i:
            agent.winning_bids[task] = 0.0
            agent.winners[task] = NO_WINNER
        self.record.events.append((float(t), "task_dropped", i, task, None))

    def _begin(self, i: int, task: int, start: float) -> None:
        """Agent `i` starts serving `task`: it commits (bid inf) and the task leaves its plan."""
        agent = self.team.agents[i]
        agent.path.remove(task)
        agent.bundle.remove(task)
        agent.winning_bids[task] = math.inf
        agent.winners[task] = i
        self._serving[i] = task
        self._service_start[i] = start
        self._busy_until[i] = start + self.plan.world.task_durations_s[task]
        self._clock[i] = start
        self._waypoint(i, start)
        self.record.services[task] += 1
        self.record.events.append((float(start), "service_start", i, task, None))

    def _complete(self, i: int, t: float) -> None:
        task = int(self._serving[i])
        record = self.record
        self._serving[i] = -1
        self._clock[i] = t
        self._waypoint(i, t)  # it has stood here since it arrived
        record.events.append((float(t), "service_end", i, task, None))
        if np.isnan(record.completed_s[task]):
            record.completed_s[task] = t
            record.completed_by[task] = i
            start = np.array([self._service_start[i]])
            record.reward[task] = float(self.score.rewards([task], start)[0])

    # Planning --------------------------------------------------------------------------

    def update_score(self) -> None:
        """Each live agent plans from where it is now (or from the end of its service)."""
        score = self.score
        plan = self.plan
        score.available = self.known & (plan.task_deadline_s >= self.now)
        for i in np.flatnonzero(self.live):
            if self._serving[i] >= 0:
                task = self._serving[i]
                score.set_origin(int(i), self._tasks_m[task], self._busy_until[i])
            else:
                score.set_origin(int(i), self._pos[i], self.now)

    def serving(self, i: int) -> int:
        """The task agent `i` is serving (-1: none)."""
        return int(self._serving[i])
