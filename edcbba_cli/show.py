"""``edcbba show``: a picture of one run, every swept protocol on the same world."""

from __future__ import annotations

from pathlib import Path

import typer

from edcbba.experiment import same_world_runs
from edcbba_cli.output import console, fail
from edcbba_cli.scenarios import load_point


def show(
    scenario: Path = typer.Argument(..., help="scenario YAML file"),
    replicate: int = typer.Option(0, "--replicate", help="which replicate to draw"),
    point: int = typer.Option(0, "--point", help="which sweep point (0 = the first)"),
    out: Path | None = typer.Option(
        None, "--out", help="PNG file or folder [default: ./SCENARIO-rR.png]"
    ),
) -> None:
    """Draw one run: agents, tasks, links, each agent's path, and broadcasts per round.

    A mission is drawn as the tracks the agents flew, their crashes, and which tasks
    were done, unfinished or served twice (the first protocol's run).

    Where the scenario sweeps the protocol, every protocol is run on the same world and
    its broadcasts (solid) and digests (dashed) drawn in its colour; the allocation shown
    is the first protocol's. The picture goes to ``--out`` (a file, or a folder to put
    SCENARIO-rR.png in) or to the current folder, never beside the scenario.
    """
    try:
        from analysis.allocation import draw_allocation
    except ImportError as exc:
        fail(f"show needs the plotting extra ({exc.name} is missing): pip install 'edcbba[plot]'")

    sc, swept, resolved = load_point(scenario, replicate, point)
    default_name = f"{scenario.stem}-r{replicate}.png"
    target = out / default_name if out and out.is_dir() else out or Path(default_name)
    if not target.parent.is_dir():
        fail(f"--out = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    outcomes = same_world_runs(sc, point, replicate)
    # The last logged round is the one at whose start the run ended: nobody sent.
    curves = {
        protocol: [entry.broadcasts for entry in outcome.log.entries[:-1]]
        for protocol, outcome in outcomes.items()
    }
    digests = {
        protocol: [entry.digests for entry in outcome.log.entries[:-1]]
        for protocol, outcome in outcomes.items()
    }
    protocol, outcome = next(iter(outcomes.items()))
    world, states = outcome.world, outcome.states
    others = ", ".join(f"{k}={v}" for k, v in swept.items() if k != "algorithm.protocol")
    if outcome.mission is not None:
        from analysis.allocation import draw_mission

        record = outcome.mission.record
        draw_mission(
            outcome.mission,
            curves,
            f"{sc.name}, replicate {replicate}{', ' + others if others else ''}: "
            f"{protocol.upper()}, reward {record.reward.sum():.0f}, "
            f"{int((record.services >= 2).sum())} served twice",
            target,
            resolved.world.area_m,
            digests,
        )
        console.print(f"wrote {target}")
        return
    draw_allocation(
        world.agent_positions_m,
        world.task_positions_m,
        list(outcome.graph.edges()),
        [s.path for s in states],
        curves,
        f"{sc.name}, replicate {replicate}{', ' + others if others else ''}: "
        f"{world.n_agents} agents, {world.n_tasks} tasks, K = {resolved.algorithm.bundle_size}; "
        f"paths by {protocol.upper()}, agreement at round {outcome.log.convergence_round}",
        target,
        resolved.world.area_m,
        digests,
    )
    console.print(f"wrote {target}")
