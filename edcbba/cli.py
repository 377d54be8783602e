"""The ``edcbba`` command: run a scenario, check a scenario."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from edcbba.experiment import default_workers, expand, run_batch
from edcbba.scenario import ScenarioError, load_scenario
from edcbba.store import write_results

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Simulate CBBA and ED-CBBA task allocation over a radio network.",
)
console = Console()
# Piped output (logs, CI) gets a width the summary table fits in, not rich's 80.
if not console.is_terminal:
    console = Console(width=120)
errors = Console(stderr=True)


def _fail(message: str) -> None:
    # The message may hold brackets (lists of values): never read it as markup.
    errors.print(f"error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code=2)


@app.command()
def validate(scenario: Path = typer.Argument(..., help="scenario YAML file")) -> None:
    """Check a scenario file without running it."""
    try:
        sc, _ = load_scenario(scenario)
        n_runs = len(expand(sc))
    except ScenarioError as exc:
        _fail(str(exc))
    console.print(f"{scenario}: valid, {n_runs} runs ({sc.replicates} replicates)")


@app.command()
def run(
    scenario: Path = typer.Argument(..., help="scenario YAML file"),
    out: Path | None = typer.Option(None, "--out", help="results folder [default: results/NAME]"),
    workers: int = typer.Option(
        0, "--workers", help="local worker processes; 1 runs in-process [default: one per core]"
    ),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
) -> None:
    """Run every replicate of every sweep point and write the results folder."""
    try:
        sc, text = load_scenario(scenario)
        specs = expand(sc)
    except ScenarioError as exc:
        _fail(str(exc))
    if workers < 0:
        _fail(f"--workers = {workers}: must be 0 (one per core) or a positive count")
    n_workers = workers or default_workers()
    out_dir = out if out is not None else Path("results") / sc.name
    if out_dir.exists() and not out_dir.is_dir():
        _fail(f"--out = {str(out_dir)!r}: exists and is not a folder")

    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=console,
        disable=quiet or not console.is_terminal,
    )
    with progress:
        bar = progress.add_task(f"{sc.name}", total=len(specs))
        results = run_batch(
            specs, workers=n_workers, on_result=lambda spec, res: progress.advance(bar)
        )
    write_results(out_dir, sc, text, results)
    runs = pd.DataFrame([r.run for r in results])
    console.print(summary_table(runs, [key for key, _ in specs[0].swept]))
    console.print(f"{len(results)} runs with {n_workers} worker(s) -> {out_dir}/")


def summary_table(runs: pd.DataFrame, swept: list[str]) -> Table:
    """Per protocol and swept value: mean broadcasts, convergence rate, mean total score."""
    keys = ["protocol"] + [k for k in swept if k != "algorithm.protocol"]
    grouped = runs.groupby(keys, sort=False, dropna=False)
    table = Table(title="summary (means over replicates)")
    for key in keys:
        table.add_column(".".join(key.split(".")[-2:]).replace(".", "\n"), no_wrap=True)
    for column in (
        "runs",
        "converged",
        "rounds",
        "broadcasts\nto conv.",
        "broadcasts\ntotal",
        "total\nscore",
    ):
        table.add_column(column, justify="right", no_wrap=True)
    for group, frame in grouped:
        values = group if isinstance(group, tuple) else (group,)
        table.add_row(
            *(str(v) for v in values),
            str(len(frame)),
            f"{frame['converged'].mean():.0%}",
            f"{frame['rounds'].mean():.1f}",
            f"{frame['broadcasts'].mean():.1f}",
            f"{frame['broadcasts_total'].mean():.1f}",
            f"{frame['total_score'].mean():.1f}",
        )
    return table


def main() -> None:
    """Entry point for ``python -m edcbba``."""
    app()
