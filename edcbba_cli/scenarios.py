"""``edcbba validate`` and ``edcbba protocols``: what a scenario holds, what it can name."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from edcbba.scenario import Scenario, ScenarioError, load_scenario
from edcbba_cli.output import console, fail


def load_point(
    path: Path, replicate: int, point: int
) -> tuple[Scenario, dict[str, Any], Scenario]:
    """One run of a scenario file, for the commands that draw one: exit 2 if bad.

    Returns:
        The scenario as loaded, the sweep values of point ``point``, and the scenario
        with them applied.
    """
    try:
        sc, _ = load_scenario(path)
        points = sc.run_settings()
    except ScenarioError as exc:
        fail(str(exc))
    if not 0 <= replicate < sc.replicates:
        fail(f"--replicate = {replicate}: allowed 0..{sc.replicates - 1}")
    if not 0 <= point < len(points):
        fail(f"--point = {point}: allowed 0..{len(points) - 1}")
    swept, resolved = points[point]
    return sc, swept, resolved


def validate(scenario: Path = typer.Argument(..., help="scenario YAML file")) -> None:
    """Check a scenario file without running it."""
    try:
        sc, _ = load_scenario(scenario)
        n_runs = sc.n_runs  # counted, not built: the file's points were validated on loading
    except ScenarioError as exc:
        fail(str(exc))
    console.print(f"{scenario}: valid, {n_runs} runs ({sc.replicates} replicates)")


def protocols() -> None:
    """List every protocol, one a line: its name, its parameters, what it does."""
    from edcbba.protocols import PROTOCOLS, protocol_parameters

    for name, cls in PROTOCOLS.items():
        params = protocol_parameters(name)
        shown = ", ".join(f"{k}={v!r}" for k, v in params.items()) or "-"
        console.print(
            f"{name}  [{shown}]  {cls.summary}", markup=False, highlight=False, soft_wrap=True
        )
