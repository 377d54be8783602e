"""The mission sections of a scenario: ``mission`` and ``events``.

With a ``mission`` section the agents fly their paths while they allocate, serve the
tasks they reach and earn each task's reward when its service starts; ``events`` adds
tasks, failures and new agents over time (edcbba/mission.py runs them). Without it a
run is the allocation-only run.

Events, each a mapping with a ``kind``:

- ``task_arrival``: at ``at_s``, ``count`` tasks uniform in the area or tasks at
  ``positions``; ``value``, ``duration_s``, ``earliest_s`` and ``deadline_s`` (the
  window, in seconds after the arrival) default to ``world.tasks``'.
- ``agent_failure``: at ``at_s`` the ``agents`` listed crash: silent from then on.
- ``agent_join``: at ``at_s``, ``count`` agents uniform in the area or at ``positions``;
  they take the next ids.
- ``task_arrivals``: tasks arriving as a Poisson process of ``rate_per_s`` between
  ``start_s`` and ``end_s`` (default: the whole mission), drawn from the run's
  ``events`` stream, with the keys of ``task_arrival`` but ``count``.
- ``agent_failures``: crashes as a Poisson process of ``rate_per_s``, each of an agent
  drawn uniformly among those alive at that time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field, model_validator

from edcbba.scenario_types import MAX_ROUNDS, NonNegativeFloat, Point, PositiveFloat, Strict

if TYPE_CHECKING:
    from edcbba.scenario import Scenario

__all__ = [
    "EVENT_KINDS",
    "MAX_GENERATED",
    "EventConfig",
    "MissionConfig",
    "check_mission",
    "generated_bound",
]

#: Most tasks or failures one generator may expect over its span (rate x span).
MAX_GENERATED = 100_000


class MissionConfig(Strict):
    """A mission: agents execute their plans for ``duration_s`` seconds."""

    duration_s: PositiveFloat


#: Each event kind and the keys it reads (besides ``kind``).
EVENT_KINDS: dict[str, tuple[str, ...]] = {
    "task_arrival": ("at_s", "count", "positions", "value", "duration_s", "earliest_s",
                     "deadline_s"),
    "agent_failure": ("at_s", "agents"),
    "agent_join": ("at_s", "count", "positions"),
    "task_arrivals": ("rate_per_s", "start_s", "end_s", "value", "duration_s", "earliest_s",
                      "deadline_s"),
    "agent_failures": ("rate_per_s", "start_s", "end_s"),
}  # fmt: skip


class EventConfig(Strict):
    """One timed event or one generator of events (see the module's list)."""

    kind: Literal["task_arrival", "agent_failure", "agent_join", "task_arrivals",
                  "agent_failures"]  # fmt: skip
    at_s: NonNegativeFloat | None = None
    count: Annotated[int, Field(gt=0, le=1_000_000, strict=True)] | None = None
    positions: Annotated[list[Point], Field(min_length=1, max_length=1_000_000)] | None = None
    agents: (
        Annotated[list[Annotated[int, Field(ge=0, strict=True)]], Field(min_length=1)] | None
    ) = None
    value: PositiveFloat | None = None
    duration_s: NonNegativeFloat | None = None
    earliest_s: NonNegativeFloat | None = None
    deadline_s: NonNegativeFloat | None = None
    rate_per_s: NonNegativeFloat | None = None
    start_s: NonNegativeFloat | None = None
    end_s: NonNegativeFloat | None = None

    @model_validator(mode="after")
    def _keys_of_the_kind(self) -> EventConfig:
        read = EVENT_KINDS[self.kind]
        for key in type(self).model_fields:
            if key != "kind" and getattr(self, key) is not None and key not in read:
                raise ValueError(
                    f"{key} = {getattr(self, key)!r:.60} is not read by an event of kind "
                    f"{self.kind!r}; it reads: {', '.join(read)}"
                )
        if "at_s" in read and self.at_s is None:
            raise ValueError(f"an event of kind {self.kind!r} needs at_s")
        if "rate_per_s" in read and self.rate_per_s is None:
            raise ValueError(f"an event of kind {self.kind!r} needs rate_per_s")
        if self.kind in ("task_arrival", "agent_join") and (self.count is None) == (
            self.positions is None
        ):
            raise ValueError(f"an event of kind {self.kind!r} needs one of count or positions")
        if self.kind == "agent_failure" and self.agents is None:
            raise ValueError("an event of kind 'agent_failure' needs agents: a list of ids")
        if (
            self.earliest_s is not None
            and self.deadline_s is not None
            and self.deadline_s < self.earliest_s
        ):
            raise ValueError(
                f"deadline_s = {self.deadline_s} is before earliest_s = {self.earliest_s}: "
                "the window is empty"
            )
        if self.start_s is not None and self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s = {self.end_s} must be after start_s = {self.start_s}")
        return self

    def span_s(self, duration_s: float) -> tuple[float, float]:
        """A generator's ``(start, end)`` inside a mission of ``duration_s``."""
        start = self.start_s or 0.0
        end = min(self.end_s if self.end_s is not None else duration_s, duration_s)
        return start, end

    @property
    def size(self) -> int:
        """How many tasks or agents a timed event adds (0 for the others)."""
        if self.positions is not None:
            return len(self.positions)
        return self.count or 0


def generated_bound(expected: float) -> int:
    """The most events a Poisson generator of mean ``expected`` is allowed to draw.

    Ten standard deviations above the mean: the tables are sized for it, and a draw
    beyond it (probability below 1e-20) is cut there.
    """
    return int(math.ceil(expected + 10.0 * math.sqrt(expected) + 10.0))


def check_mission(sc: Scenario, max_agents: int, max_cells: int) -> None:
    """The rules that tie ``mission``, ``events`` and mobility together (see the README).

    Args:
        sc: the scenario.
        max_agents: the most agents a run may hold, joins included.
        max_cells: the most agent-task cells, every arrival included.
    """
    if not _check_modes(sc):
        return
    duration = sc.mission.duration_s
    tasks = sc.world.tasks.count
    for n, event in enumerate(sc.events):
        tasks += _check_event(sc, f"events[{n}]", event, duration)
    joined_at = [0.0] * sc.world.agents.count
    for event in sorted((e for e in sc.events if e.at_s is not None), key=lambda e: e.at_s):
        if event.kind == "agent_join":
            joined_at += [event.at_s] * event.size
        elif event.kind == "task_arrival":
            tasks += event.size
    for n, event in enumerate(sc.events):
        for agent in event.agents or []:
            if agent >= len(joined_at) or joined_at[agent] > event.at_s:
                raise ValueError(
                    f"events[{n}].agents: agent {agent} does not exist at at_s = {event.at_s} "
                    f"(agents 0..{sc.world.agents.count - 1} start; joins add the next ids)"
                )
    if len(joined_at) > max_agents:
        raise ValueError(
            f"world.agents.count + joins = {len(joined_at)}: at most {max_agents} agents"
        )
    if len(joined_at) * tasks > max_cells:
        raise ValueError(
            f"agents x tasks over the mission (arrivals included, generators at their "
            f"bound) = {len(joined_at)} x {tasks}: at most {max_cells}"
        )


def _check_modes(sc: Scenario) -> bool:
    """Mission, mobility and mode agree; whether there is a mission to check further."""
    model = sc.world.agents.mobility.model
    if sc.mission is None:
        if sc.events:
            raise ValueError("events: timed events need a mission section (mission.duration_s)")
        if model == "follow_plan":
            raise ValueError(
                "world.agents.mobility.model = 'follow_plan': agents follow their plans only "
                "in a mission; add mission.duration_s or choose another model"
            )
        return False
    if model not in ("static", "follow_plan"):
        raise ValueError(
            f"world.agents.mobility.model = {model!r}: in a mission the agents fly their "
            "paths; allowed: follow_plan (the mission's default)"
        )
    if sc.algorithm.mode != "sync":
        raise ValueError(
            "algorithm.mode = 'async': mission mode runs in sync rounds; allowed: sync"
        )
    duration = sc.mission.duration_s
    if duration / sc.algorithm.round_s > MAX_ROUNDS:
        raise ValueError(
            f"mission.duration_s = {duration}: at most {MAX_ROUNDS} rounds of "
            f"algorithm.round_s = {sc.algorithm.round_s}"
        )
    return True


def _check_event(sc: Scenario, where: str, event: EventConfig, duration: float) -> int:
    """One event's checks against the world; the tasks a generator may add at most."""
    width, height = sc.world.area_m
    if event.kind == "agent_join" and isinstance(sc.world.agents.speed_mps, list):
        raise ValueError(
            f"{where}: agents that join fly at world.agents.speed_mps, which is a list; "
            "give one speed for all agents in a mission with joins"
        )
    for key in ("value", "duration_s"):
        if (
            event.kind in ("task_arrival", "task_arrivals")
            and getattr(event, key) is None
            and isinstance(getattr(sc.world.tasks, key), list)
        ):
            raise ValueError(
                f"{where}.{key}: required, since world.tasks.{key} is a list (one per "
                "task of the world)"
            )
    if event.at_s is not None and event.at_s >= duration:
        raise ValueError(
            f"{where}.at_s = {event.at_s}: never happens in a mission of "
            f"mission.duration_s = {duration}"
        )
    if event.start_s is not None and event.start_s >= duration:
        raise ValueError(f"{where}.start_s = {event.start_s}: at or after the mission's end")
    for m, (x, y) in enumerate(event.positions or []):
        if not (0 <= x <= width and 0 <= y <= height):
            raise ValueError(
                f"{where}.positions[{m}] = [{x}, {y}] lies outside area_m [{width}, {height}]"
            )
    if event.rate_per_s is None:
        return 0
    start, end = event.span_s(duration)
    expected = event.rate_per_s * (end - start)
    if expected > MAX_GENERATED:
        raise ValueError(
            f"{where}.rate_per_s = {event.rate_per_s}: {expected:.0f} expected events "
            f"over {end - start} s; at most {MAX_GENERATED}"
        )
    return generated_bound(expected) if event.kind == "task_arrivals" else 0
