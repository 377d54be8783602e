"""Placing agents and tasks: the paper's chained layout, uniform, or explicit."""

from __future__ import annotations

import numpy as np

from edcbba.core.score import World
from edcbba.scenario import AgentsConfig, TasksConfig, WorldConfig
from edcbba.scenario_hetero import compatibility_mask, expand_types, per_entity
from netsim.mobility import GaussMarkov, Mobility, RandomWaypoint, Trace


def chained_positions(
    count: int, area_m: tuple[float, float], link_range_m: float, rng: np.random.Generator
) -> np.ndarray:
    """The ED-CBBA paper's layout: each agent within ``link_range_m`` of an earlier one.

    The first agent is uniform in the area; each next one picks an earlier agent
    uniformly and lands uniformly in the disk of radius ``link_range_m`` around it
    (redrawn if it falls outside the area), so the unit-disk graph is connected.
    """
    width, height = area_m
    points = np.empty((count, 2))
    points[0] = rng.uniform((0.0, 0.0), (width, height))
    for n in range(1, count):
        while True:
            parent = points[rng.integers(n)]
            radius = link_range_m * np.sqrt(rng.random())
            angle = rng.uniform(0.0, 2.0 * np.pi)
            candidate = parent + radius * np.array([np.cos(angle), np.sin(angle)])
            if 0.0 <= candidate[0] <= width and 0.0 <= candidate[1] <= height:
                # Strictly inside the link range, so float rounding cannot cut the chain.
                if np.linalg.norm(candidate - parent) < link_range_m:
                    points[n] = candidate
                    break
    return points


def agent_positions(
    cfg: AgentsConfig, area_m: tuple[float, float], rng: np.random.Generator
) -> np.ndarray:
    """Start positions of the agents, (N_a, 2)."""
    if cfg.placement == "explicit":
        return np.asarray(cfg.positions, dtype=np.float64)
    if cfg.placement == "uniform":
        return rng.uniform((0.0, 0.0), area_m, size=(cfg.count, 2))
    return chained_positions(cfg.count, area_m, cfg.link_range_m, rng)


def task_positions(
    cfg: TasksConfig, area_m: tuple[float, float], rng: np.random.Generator
) -> np.ndarray:
    """Positions of the tasks, (N_t, 2)."""
    if cfg.placement == "explicit":
        return np.asarray(cfg.positions, dtype=np.float64)
    return rng.uniform((0.0, 0.0), area_m, size=(cfg.count, 2))


def make_world(
    cfg: WorldConfig,
    discount_per_s: float,
    agent_rng: np.random.Generator,
    task_rng: np.random.Generator,
) -> World:
    """The instance for one run."""
    agents = agent_positions(cfg.agents, cfg.area_m, agent_rng)
    tasks = task_positions(cfg.tasks, cfg.area_m, task_rng)
    n_agents, n_tasks = cfg.agents.count, cfg.tasks.count
    available = per_entity(cfg.agents.available_s, n_agents)
    return World(
        agent_positions_m=agents,
        agent_speeds_mps=per_entity(cfg.agents.speed_mps, n_agents),
        task_positions_m=tasks,
        task_values=per_entity(cfg.tasks.value, n_tasks),
        task_durations_s=per_entity(cfg.tasks.duration_s, n_tasks),
        discount_per_s=discount_per_s,
        agent_available_s=available if available.any() else None,
        compatible=compatibility_mask(
            expand_types(cfg.agents.types, n_agents),
            expand_types(cfg.tasks.types, n_tasks),
            cfg.compatibility,
        ),
        task_windows_s=(
            None
            if cfg.tasks.window_s is None
            else per_entity(cfg.tasks.window_s, n_tasks, "window_s")
        ),
    )


def make_mobility(cfg: WorldConfig, start_m: np.ndarray, rng: np.random.Generator) -> Mobility:
    """The agents' mobility model for one run, from the run's own stream.

    Each agent draws its motion from its own child of `rng`, so its path does not
    depend on how many agents there are.
    """
    mob = cfg.agents.mobility
    params = mob.params()
    n = start_m.shape[0]
    if mob.model in ("static", "follow_plan"):
        # follow_plan: the mission moves the agents (edcbba.mission.Mission).
        return Mobility(start_m)
    if mob.model == "trace":
        return Trace([tuple(row) for row in params["samples"]], n)
    rngs = rng.spawn(n)
    if mob.model == "random_waypoint":
        return RandomWaypoint(start_m, cfg.area_m, params["speed_min_mps"],
                              params["speed_max_mps"], params["pause_s"], rngs)  # fmt: skip
    return GaussMarkov(
        start_m, cfg.area_m, params["mean_speed_mps"], params["speed_sigma_mps"],
        params["heading_sigma_rad"], params["alpha"], params["step_s"], rngs,
    )  # fmt: skip
