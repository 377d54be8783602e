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

from typing import Annotated, Literal

from pydantic import Field, model_validator

from edcbba.scenario_types import NonNegativeFloat, Point, PositiveFloat, Strict

__all__ = ["EVENT_KINDS", "MAX_GENERATED", "EventConfig", "MissionConfig"]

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

    @property
    def size(self) -> int:
        """How many tasks or agents a timed event adds (0 for the others)."""
        if self.positions is not None:
            return len(self.positions)
        return self.count or 0
