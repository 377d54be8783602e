"""An agent's local view: winning bids, winners, timestamps, bundle and path."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Named sentinel for "no agent holds this task" in a ``winners`` array.
NO_WINNER: int = -1


@dataclass
class AgentState:
    """Everything one agent knows and has decided (y, z, s, b, p of the papers).

    Attributes:
        index: the agent's id, 0..N_a-1.
        winning_bids: y_i, float array of length N_t.
        winners: z_i, int array of length N_t, ``NO_WINNER`` where none.
        timestamps: s_i, float array of length N_a.
        bundle: b_i, task ids in the order they were added.
        path: p_i, the same task ids in visiting order.
    """

    index: int
    winning_bids: np.ndarray
    winners: np.ndarray
    timestamps: np.ndarray
    bundle: list[int] = field(default_factory=list)
    path: list[int] = field(default_factory=list)

    @classmethod
    def initial(cls, index: int, n_agents: int, n_tasks: int) -> AgentState:
        """An agent that knows nothing: no bids, no winners, never heard from anyone."""
        return cls(
            index=index,
            winning_bids=np.zeros(n_tasks, dtype=np.float64),
            winners=np.full(n_tasks, NO_WINNER, dtype=np.int64),
            timestamps=np.zeros(n_agents, dtype=np.float64),
        )


@dataclass
class TeamState:
    """The views of all agents, stored as one array per quantity (one row per agent).

    Each agent's :class:`AgentState` holds row views into these arrays, so the pure
    per-agent functions and the batched ones act on the same numbers.
    """

    winning_bids: np.ndarray
    winners: np.ndarray
    timestamps: np.ndarray
    agents: list[AgentState]

    @classmethod
    def initial(cls, n_agents: int, n_tasks: int) -> TeamState:
        """A team in which no agent knows anything."""
        bids = np.zeros((n_agents, n_tasks), dtype=np.float64)
        winners = np.full((n_agents, n_tasks), NO_WINNER, dtype=np.int64)
        stamps = np.zeros((n_agents, n_agents), dtype=np.float64)
        agents = [AgentState(i, bids[i], winners[i], stamps[i]) for i in range(n_agents)]
        return cls(bids, winners, stamps, agents)
