"""One run drawn round by round, as a GIF or an mp4.

Each frame of the animation is one round: the communication links, every agent's path
as it stands at the round, the agents that sent a full message (filled red) or a digest
(filled blue), an arrow from each sender to the neighbours it reached, and the agents in
range that lost a frame of the round (orange ring). In a mission the agents are drawn
where they are, the tasks that have arrived coloured open, being served or done, and
the links of that moment. The data come from
`edcbba.replay.Replay` (any object with its attributes); nothing here simulates.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter  # noqa: E402

KIND_COLORS = {"full": "tab:red", "digest": "tab:blue"}


class MissingToolError(RuntimeError):
    """The writer a format needs is not installed (ffmpeg for mp4)."""


def _writer(path: Path, fps: float):
    """The matplotlib writer for the file's suffix: Pillow for .gif, ffmpeg for .mp4."""
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return PillowWriter(fps=fps)
    if suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise MissingToolError("mp4 needs ffmpeg, which is not installed (write a .gif)")
        return FFMpegWriter(fps=fps)
    raise ValueError(f"{path.name}: the animation must be a .gif or an .mp4 file")


#: A mission's task status (`edcbba.replay.Replay.task_status`) -> colour; 0: not drawn.
TASK_COLORS = {1: "0.35", 2: "tab:olive", 3: "tab:green"}


def _moving(run) -> bool:
    return getattr(run, "positions", None) is not None


def _draw_base(ax, run) -> None:
    """What stays the same in every frame: the area, links, tasks, agents (if static)."""
    agents, tasks = run.agents_m, run.tasks_m
    if not _moving(run):
        for a, b in run.links:
            ax.plot(*zip(agents[a], agents[b], strict=True), color="0.85", lw=0.8, zorder=1)
        ax.scatter(tasks[:, 0], tasks[:, 1], marker="s", s=22, color="0.35", zorder=3,
                   label="task")  # fmt: skip
        ax.scatter(agents[:, 0], agents[:, 1], marker="^", s=44, color="black", zorder=4,
                   label="agent")  # fmt: skip
    else:
        ax.scatter([], [], marker="s", s=22, color=TASK_COLORS[1], label="task, open")
        ax.scatter([], [], marker="s", s=22, color=TASK_COLORS[2], label="being served")
        ax.scatter([], [], marker="s", s=22, color=TASK_COLORS[3], label="done")
        ax.scatter([], [], marker="^", s=44, color="black", label="agent")
    ax.set_xlim(0, run.area_m[0])
    ax.set_ylim(0, run.area_m[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.scatter([], [], marker="^", s=90, color=KIND_COLORS["full"], label="sent full")
    ax.scatter([], [], marker="^", s=90, color=KIND_COLORS["digest"], label="sent digest")
    ax.scatter([], [], marker="o", s=170, facecolors="none", edgecolors="tab:orange", lw=1.6,
               label="lost a frame")  # fmt: skip
    ax.plot([], [], color="tab:green", lw=1.4, label="agent's current path")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3,
              frameon=False)  # fmt: skip


def _draw_moving(ax, run, r: int) -> tuple[list, list[set[int]]]:
    """A mission's round: links, tasks by status and live agents where they are now."""
    agents, tasks = run.positions[r], run.tasks_m
    live = np.flatnonzero(run.live[r])
    artists: list = []
    neighbours: list[set[int]] = [set() for _ in range(len(agents))]
    for n, a in enumerate(live):
        for b in live[n + 1 :]:
            if np.hypot(*(agents[a] - agents[b])) <= run.range_m:
                artists += ax.plot(*zip(agents[a], agents[b], strict=True), color="0.85",
                                   lw=0.8, zorder=1)  # fmt: skip
                neighbours[a].add(int(b))
                neighbours[b].add(int(a))
    status = run.task_status[r]
    for code, color in TASK_COLORS.items():
        shown = tasks[status == code]
        if len(shown):
            artists.append(ax.scatter(shown[:, 0], shown[:, 1], marker="s", s=22, color=color,
                                      zorder=3))  # fmt: skip
    if live.size:
        artists.append(ax.scatter(agents[live, 0], agents[live, 1], marker="^", s=44,
                                  color="black", zorder=4))  # fmt: skip
    return artists, neighbours


def _draw_round(ax, run, r: int, title: str) -> list:
    """The artists of round ``r``: paths, senders, arrows to receivers, losses."""
    agents, tasks = run.agents_m, run.tasks_m
    artists = []
    neighbours = _neighbours(run)
    if _moving(run):
        agents = run.positions[r]
        artists, neighbours = _draw_moving(ax, run, r)
    for agent, path in enumerate(run.paths[r]):
        if path and (not _moving(run) or run.live[r][agent]):
            route = np.vstack([agents[agent], tasks[path]])
            artists += ax.plot(route[:, 0], route[:, 1], color="tab:green", lw=1.4, zorder=2)
    frames = run.frames[r]
    for sender, kind, lost in zip(frames.senders, frames.kinds, frames.lost, strict=True):
        color = KIND_COLORS.get(kind, "tab:purple")
        artists.append(ax.scatter(*agents[sender], marker="^", s=90, color=color, zorder=5))
        for receiver in neighbours[sender] - set(lost):
            artists.append(ax.annotate(
                "", agents[receiver], agents[sender], zorder=2,
                arrowprops={"arrowstyle": "->", "color": color, "alpha": 0.5, "lw": 0.8},
            ))  # fmt: skip
        if lost:
            # A ring around each receiver that lost it: visible over a sender's triangle.
            artists.append(ax.scatter(agents[lost, 0], agents[lost, 1], marker="o", s=170,
                                      facecolors="none", edgecolors="tab:orange", lw=1.6,
                                      zorder=6))  # fmt: skip
    n_lost = sum(len(lost) for lost in frames.lost)
    agreed = run.convergence_round is not None and r >= run.convergence_round
    artists.append(ax.set_title(
        f"{title}\n{_when(run, r)}: {len(frames.senders)} frames sent, {n_lost} receptions lost"
        + (" (agreed)" if agreed else ""), fontsize=9,
    ))  # fmt: skip
    return artists


def _when(run, r: int) -> str:
    """Round ``r`` (sync) or its slice of time (async)."""
    if getattr(run, "mode", "sync") == "sync":
        return f"round {r}"
    return f"t = {r * run.round_s:g}-{(r + 1) * run.round_s:g} s"


def _neighbours(run) -> list[set[int]]:
    """Each agent's neighbours, from the links."""
    out: list[set[int]] = [set() for _ in range(len(run.agents_m))]
    for a, b in run.links:
        out[a].add(b)
        out[b].add(a)
    return out


def animate_run(run, title: str, path: str | Path, fps: float = 2.0) -> int:
    """Write ``run`` as an animation, one frame per round; returns the frame count.

    Args:
        run: a `edcbba.replay.Replay` (agents_m, tasks_m, links, area_m, paths, frames,
            convergence_round).
        title: the first line of every frame's title.
        path: a .gif (Pillow) or .mp4 (ffmpeg) file.
        fps: rounds per second.

    Raises:
        MissingToolError: an .mp4 without ffmpeg.
        ValueError: any other suffix.
    """
    path = Path(path)
    writer = _writer(path, fps)
    fig, ax = plt.subplots(figsize=(6.4, 7.0), constrained_layout=True)
    _draw_base(ax, run)
    drawn: list = []

    def update(r: int) -> list:
        for artist in drawn:
            if artist is not ax.title:
                artist.remove()
        drawn[:] = _draw_round(ax, run, r, title)
        return drawn

    n_frames = len(run.paths)
    animation = FuncAnimation(fig, update, frames=n_frames, blit=False, repeat=False)
    animation.save(str(path), writer=writer, dpi=90)
    plt.close(fig)
    return n_frames
