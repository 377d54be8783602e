"""Heterogeneous teams and tasks in a scenario: per-entity values, types, compatibility.

A per-entity key (``world.agents.speed_mps``, ``available_s``; ``world.tasks.value``,
``duration_s``, ``window_s``) is one value for every agent or task, or a list with one
entry per agent or task. Types are one name for all, a list of names (one per agent or
task), or counts per type (``{quad: 3, car: 2}``: the first three agents are quads),
whose sum is the count. ``world.compatibility`` maps an agent type to the task types it
may serve; without it every agent may serve every task.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from edcbba.scenario_types import Float

__all__ = [
    "TypeName",
    "TypeSpec",
    "counts_from_types",
    "expand_types",
    "ordered_types",
    "per_entity",
    "check_length",
    "compatibility_mask",
]

#: A type's name: a short identifier.
TypeName = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_-]{0,39}$")]
#: Types as written: one name, one per entity, or counts per type.
TypeSpec = (
    TypeName
    | Annotated[list[TypeName], Field(min_length=1)]
    | Annotated[dict[TypeName, Annotated[int, Field(ge=0, strict=True)]], Field(min_length=1)]
)

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]{0,39}$")


def counts_from_types(data: Any) -> Any:
    """Before validation: counts per type give the count when it is not written."""
    if isinstance(data, dict) and isinstance(data.get("types"), dict) and "count" not in data:
        values = data["types"].values()
        if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            data = {**data, "count": sum(values)}
    return data


def ordered_types(dumped: dict) -> dict:
    """A dumped scenario whose counts per type are ``[name, count]`` pairs, in order.

    The order of counts per type gives the ids (``{quad: 3, car: 2}``: agents 0-2 are
    quads), which a mapping's comparison and a sorted hash would ignore.
    """
    world = dumped.get("world") or {}
    for section in ("agents", "tasks"):
        node = world.get(section) or {}
        if isinstance(node.get("types"), dict):
            node["types"] = [[name, n] for name, n in node["types"].items()]
    return dumped


def expand_types(types: str | list[str] | dict[str, int] | None, count: int) -> list[str] | None:
    """One type name per entity (None: no types)."""
    if types is None:
        return None
    if isinstance(types, str):
        return [types] * count
    if isinstance(types, dict):
        return [name for name, n in types.items() for _ in range(n)]
    return list(types)


def check_length(where: str, key: str, value: Any, count: int, what: str) -> None:
    """A list for ``key`` must have one entry per entity."""
    if isinstance(value, list | tuple) and not _is_pair(key, value) and len(value) != count:
        raise ValueError(
            f"{where}.{key} has {len(value)} entries but {where}.count is {count}: give one "
            f"value for every {what} or one per {what}"
        )


def _is_pair(key: str, value: Any) -> bool:
    """``window_s: [start, end]`` is one window for all, not a list of two windows."""
    return key == "window_s" and len(value) == 2 and not isinstance(value[0], list | tuple)


def per_entity(value: Any, count: int, key: str = "") -> np.ndarray:
    """The value of each entity as an array (windows: ``(count, 2)``)."""
    if key == "window_s":
        if _is_pair(key, value):
            return np.tile(np.asarray(value, dtype=np.float64), (count, 1))
        return np.asarray(value, dtype=np.float64).reshape(count, 2)
    if isinstance(value, list | tuple):
        return np.asarray(value, dtype=np.float64)
    return np.full(count, float(value))


def windows_nonempty(where: str, windows: Sequence[Sequence[float]]) -> None:
    """Every window ``[start, end]`` has ``start <= end``."""
    for n, (start, end) in enumerate(windows):
        if end < start:
            raise ValueError(
                f"{where}.window_s[{n}] = [{start}, {end}]: the window is empty (end before start)"
            )


def compatibility_mask(
    agent_types: list[str] | None,
    task_types: list[str] | None,
    compatibility: dict[str, list[str]] | None,
) -> np.ndarray | None:
    """``(N_a, N_t)``: may agent i serve task j (None: every agent every task)."""
    if compatibility is None or agent_types is None or task_types is None:
        return None
    allowed = {a: set(tasks) for a, tasks in compatibility.items()}
    return np.array([[t in allowed.get(a, set()) for t in task_types] for a in agent_types])


def check_compatibility(
    compatibility: dict[str, list[str]] | None,
    agent_types: list[str] | None,
    task_types: list[str] | None,
) -> None:
    """Every type the compatibility names exists; it needs both sides' types."""
    if compatibility is None:
        return
    if agent_types is None or task_types is None:
        side = "world.agents.types" if agent_types is None else "world.tasks.types"
        raise ValueError(f"world.compatibility needs {side}: the types it maps")
    known_agents, known_tasks = sorted(set(agent_types)), sorted(set(task_types))
    for agent_type, tasks in compatibility.items():
        if agent_type not in known_agents:
            raise ValueError(
                f"world.compatibility: agent type {agent_type!r} is not in world.agents.types "
                f"({', '.join(known_agents)})"
            )
        for task_type in tasks:
            if task_type not in known_tasks:
                raise ValueError(
                    f"world.compatibility.{agent_type}: task type {task_type!r} is not in "
                    f"world.tasks.types ({', '.join(known_tasks)})"
                )


#: A per-entity float: one for all, or one per entity.
PerFloat = Float | Annotated[list[Float], Field(min_length=1)]
