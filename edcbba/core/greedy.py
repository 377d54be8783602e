"""Sequential greedy allocation: CBBA's fixed point under a DMG score, computed centrally.

Repeatedly give the single best (agent, task) pair its task, where each agent's bid is
its marginal gain with best insertion, until every agent is full or no bid is positive.
Written with direct path-score evaluations, independently of the vectorised bids used
by the agents, so that it can check them.
"""

from __future__ import annotations

from edcbba.core.score import TimeDiscountedReward


def sequential_greedy(
    score: TimeDiscountedReward, bundle_size: int
) -> tuple[list[list[int]], dict[int, tuple[int, float]]]:
    """Allocate centrally by sequential greedy selection.

    Returns:
        ``(paths, winners)``: each agent's path, and task -> (agent, bid) for every
        assigned task. Ties go to the lower agent index, then the lower task index.
    """
    world = score.world
    paths: list[list[int]] = [[] for _ in range(world.n_agents)]
    winners: dict[int, tuple[int, float]] = {}
    while True:
        best: tuple[float, int, int, int] | None = None  # (gain, agent, task, position)
        for agent in range(world.n_agents):
            path = paths[agent]
            if len(path) >= bundle_size:
                continue
            base = score.path_score(agent, path)
            for task in range(world.n_tasks):
                if task in winners:
                    continue
                gain, position = max(
                    (score.path_score(agent, path[:q] + [task] + path[q:]) - base, -q)
                    for q in range(len(path) + 1)
                )
                if best is None or gain > best[0]:
                    best = (gain, agent, task, -position)
        if best is None or best[0] <= 0.0:
            return paths, winners
        gain, agent, task, position = best
        paths[agent].insert(position, task)
        winners[task] = (agent, gain)
