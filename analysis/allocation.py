"""A picture of one run, as the ED-CBBA paper's Fig. 1 draws it, plus its sends per round."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def protocol_colors(protocols: Sequence[str]) -> dict[str, tuple]:
    """One tab10 colour per protocol, in the order given (the sweep's)."""
    cmap = plt.get_cmap("tab10")
    return {p: cmap(i % 10) for i, p in enumerate(dict.fromkeys(protocols))}


def _draw_map(ax, agents_m, tasks_m, links, paths, color, paths_by: str, area_m) -> None:
    """Links, paths (in the colour of the protocol that made them), tasks and agents."""
    for a, b in links:
        ax.plot(*zip(agents_m[a], agents_m[b], strict=True), color="0.8", lw=0.8, zorder=1)
    for agent, tasks in enumerate(paths):
        if not tasks:
            continue
        route = np.vstack([agents_m[agent], tasks_m[list(tasks)]])
        ax.plot(route[:, 0], route[:, 1], "-", color=color, lw=1.4, zorder=2)
    ax.scatter(tasks_m[:, 0], tasks_m[:, 1], marker="s", s=22, color="0.35",
               label="task", zorder=3)  # fmt: skip
    ax.scatter(agents_m[:, 0], agents_m[:, 1], marker="^", s=40, color="black",
               label="agent (UAV)", zorder=4)  # fmt: skip
    ax.plot([], [], color="0.8", label="communication link")
    ax.plot([], [], color=color, label=f"path ({paths_by})")
    ax.set_xlim(0, area_m[0])
    ax.set_ylim(0, area_m[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    # Below the map, so that it never covers an agent or a task.
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4,
              frameon=False)  # fmt: skip
    ax.set_title("allocation", fontsize=10)


def _draw_sends(bx, broadcasts_per_round, digests_per_round, colors, xlabel: str) -> None:
    """Each protocol's full broadcasts (solid) and digests (dashed) per round."""
    for protocol, counts in broadcasts_per_round.items():
        bx.step(range(len(counts)), counts, where="post", color=colors[protocol],
                label=f"{protocol.upper()} full")  # fmt: skip
        digests = (digests_per_round or {}).get(protocol, ())
        if any(digests):
            bx.step(range(len(digests)), digests, where="post", color=colors[protocol],
                    ls="--", label=f"{protocol.upper()} digests")  # fmt: skip
    bx.set_xlabel(xlabel)
    bx.set_ylabel("messages sent in the round")
    bx.set_title("full broadcasts (solid) and digests (dashed) per round", fontsize=10)
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3)


def draw_allocation(
    agents_m: np.ndarray,
    tasks_m: np.ndarray,
    links: Sequence[tuple[int, int]],
    paths: Sequence[Sequence[int]],
    broadcasts_per_round: Mapping[str, Sequence[int]],
    title: str,
    path: str | Path,
    area_m: tuple[float, float] = (100.0, 100.0),
    digests_per_round: Mapping[str, Sequence[int]] | None = None,
) -> None:
    """Agents, tasks, communication links and each agent's path; sends per round.

    Each protocol has one colour (tab10, in the order of ``broadcasts_per_round``):
    its full broadcasts solid, its digests dashed; the paths are the first protocol's.

    Args:
        agents_m: (N_a, 2) agent start positions.
        tasks_m: (N_t, 2) task positions.
        links: pairs of agents in communication range.
        paths: each agent's tasks in visiting order (by the first protocol).
        broadcasts_per_round: protocol name -> full broadcasts in each round.
        title: figure title.
        path: PNG file to write.
        area_m: the area's size, for the axes.
        digests_per_round: protocol name -> digests in each round; protocols that sent
            none are not drawn.
    """
    fig, (ax, bx) = plt.subplots(
        1, 2, figsize=(12, 5.8), constrained_layout=True, gridspec_kw={"width_ratios": [1.1, 1]}
    )
    colors = protocol_colors(list(broadcasts_per_round))
    first = next(iter(colors), "")
    _draw_map(ax, agents_m, tasks_m, links, paths, colors.get(first, "tab:blue"),
              first.upper(), area_m)  # fmt: skip
    _draw_sends(bx, broadcasts_per_round, digests_per_round, colors, "iteration (round)")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_mission(
    mission,
    broadcasts_per_round: Mapping[str, Sequence[int]],
    title: str,
    path: str | Path,
    area_m: tuple[float, float],
    digests_per_round: Mapping[str, Sequence[int]] | None = None,
) -> None:
    """A mission: each agent's flown track, its crash or join, each task's fate; sends.

    Args:
        mission: the run's `edcbba.mission.Mission` (its tracks, plan and record).
        broadcasts_per_round: protocol name -> full broadcasts in each round.
        title: figure title.
        path: PNG file to write.
        area_m: the area's size, for the axes.
        digests_per_round: protocol name -> digests in each round.
    """
    fig, (ax, bx) = plt.subplots(
        1, 2, figsize=(12, 5.8), constrained_layout=True, gridspec_kw={"width_ratios": [1.1, 1]}
    )
    colors = protocol_colors(list(broadcasts_per_round))
    cmap = plt.get_cmap("tab20")
    plan, record = mission.plan, mission.record
    for agent in range(plan.world.n_agents):
        track = mission.track(agent)
        if len(track):
            ax.plot(track[:, 0], track[:, 1], "-", color=cmap(agent % 20), lw=1.2, zorder=2)
            ax.scatter(*track[0], marker="^", s=40, color="black", zorder=4)
    crashes = [e for e in record.events if e[1] == "agent_failure"]
    for _, _, agent, _, _ in crashes:
        track = mission.track(agent)
        if len(track):
            ax.scatter(*track[-1], marker="x", s=60, color="tab:red", zorder=5)
    tasks = plan.world.task_positions_m
    done = ~np.isnan(record.completed_s)
    twice = record.services >= 2
    ax.scatter(tasks[done, 0], tasks[done, 1], marker="s", s=22, color="tab:green", zorder=3)
    ax.scatter(tasks[~done, 0], tasks[~done, 1], marker="s", s=22, facecolors="none",
               edgecolors="0.35", zorder=3)  # fmt: skip
    if twice.any():
        ax.scatter(tasks[twice, 0], tasks[twice, 1], marker="o", s=110, facecolors="none",
                   edgecolors="tab:orange", lw=1.4, zorder=3)  # fmt: skip
    ax.scatter([], [], marker="^", s=40, color="black", label="agent start (or join)")
    ax.scatter([], [], marker="x", s=60, color="tab:red", label="crash")
    ax.scatter([], [], marker="s", s=22, color="tab:green", label="task done")
    ax.scatter([], [], marker="s", s=22, facecolors="none", edgecolors="0.35",
               label="task unfinished")  # fmt: skip
    ax.scatter([], [], marker="o", s=110, facecolors="none", edgecolors="tab:orange",
               label="served twice")  # fmt: skip
    ax.plot([], [], color="0.4", label="track flown (one colour per agent)")
    ax.set_xlim(0, area_m[0])
    ax.set_ylim(0, area_m[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3,
              frameon=False)  # fmt: skip
    ax.set_title(f"mission: {int(done.sum())} of {int(mission.known.sum())} tasks done",
                 fontsize=10)  # fmt: skip
    _draw_sends(bx, broadcasts_per_round, digests_per_round, colors, "round (s / round_s)")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
