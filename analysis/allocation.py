"""A picture of one run, as the ED-CBBA paper's Fig. 1 draws it, plus its broadcasts."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def draw_allocation(
    agents_m: np.ndarray,
    tasks_m: np.ndarray,
    links: Sequence[tuple[int, int]],
    paths: Sequence[Sequence[int]],
    broadcasts_per_round: Mapping[str, Sequence[int]],
    title: str,
    path: str | Path,
    area_m: tuple[float, float] = (100.0, 100.0),
) -> None:
    """Agents, tasks, communication links and each agent's path; broadcasts per round.

    Args:
        agents_m: (N_a, 2) agent start positions.
        tasks_m: (N_t, 2) task positions.
        links: pairs of agents in communication range.
        paths: each agent's tasks in visiting order.
        broadcasts_per_round: protocol name -> broadcasts in each round.
        title: figure title.
        path: PNG file to write.
        area_m: the area's size, for the axes.
    """
    fig, (ax, bx) = plt.subplots(
        1, 2, figsize=(12, 5.4), constrained_layout=True, gridspec_kw={"width_ratios": [1.1, 1]}
    )
    for a, b in links:
        ax.plot(*zip(agents_m[a], agents_m[b], strict=True), color="0.75", lw=0.8, zorder=1)
    colors = plt.cm.tab10(np.linspace(0, 1, 10))
    for agent, tasks in enumerate(paths):
        if not tasks:
            continue
        route = np.vstack([agents_m[agent], tasks_m[list(tasks)]])
        ax.plot(route[:, 0], route[:, 1], "-", color=colors[agent % 10], lw=1.4, zorder=2)
    ax.scatter(tasks_m[:, 0], tasks_m[:, 1], marker="s", s=22, color="tab:orange",
               label="task", zorder=3)  # fmt: skip
    ax.scatter(agents_m[:, 0], agents_m[:, 1], marker="^", s=40, color="black",
               label="agent (UAV)", zorder=4)  # fmt: skip
    ax.plot([], [], color="0.75", label="communication link")
    ax.plot([], [], color=colors[0], label="assigned path")
    ax.set_xlim(0, area_m[0])
    ax.set_ylim(0, area_m[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("allocation", fontsize=10)
    styles = {"cbba": ("tab:red", "-"), "ed-cbba": ("tab:blue", "-")}
    for protocol, counts in broadcasts_per_round.items():
        color, style = styles.get(protocol, (None, "--"))
        bx.step(range(len(counts)), counts, where="post", color=color, ls=style,
                label=protocol.upper())  # fmt: skip
    bx.set_xlabel("iteration (round)")
    bx.set_ylabel("broadcasts in the round")
    bx.set_title("broadcasts per round", fontsize=10)
    bx.legend(fontsize=8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
