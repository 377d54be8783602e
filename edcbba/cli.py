"""The ``edcbba`` command: run a scenario, check a scenario."""

from __future__ import annotations

import time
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

from edcbba.experiment import chunked, default_workers, expand, make_executor
from edcbba.scenario import ScenarioError, load_scenario
from edcbba.store import ResultsStore, StoreConflict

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
        0, "--workers", help="worker processes; 1 runs in-process [default: one per core]"
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="Dask scheduler address tcp://HOST:PORT, or 'local' to start a LocalCluster",
    ),
    force: bool = typer.Option(
        False, "--force", help="if --out holds another scenario's runs, move them aside"
    ),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
) -> None:
    """Run every replicate of every sweep point into a results folder; resumes if stopped."""
    try:
        sc, text = load_scenario(scenario)
        specs = expand(sc)
    except ScenarioError as exc:
        _fail(str(exc))
    if workers < 0:
        _fail(f"--workers = {workers}: must be 0 (one per core) or a positive count")
    if scheduler is not None and not (scheduler == "local" or "://" in scheduler):
        _fail(f"--scheduler = {scheduler!r}: give tcp://HOST:PORT or 'local'")
    n_workers = workers or default_workers()
    out_dir = out if out is not None else Path("results") / sc.name
    if out_dir.exists() and not out_dir.is_dir():
        _fail(f"--out = {str(out_dir)!r}: exists and is not a folder")
    store = ResultsStore(out_dir, sc, text)
    try:
        store.open(force=force)
    except StoreConflict as exc:
        _fail(str(exc))
    stored = store.completed_ids()
    todo = [spec for spec in specs if spec.run_id not in stored]
    if stored:
        console.print(f"resuming: {len(specs) - len(todo)} of {len(specs)} runs already stored")
    try:
        executor = make_executor(n_workers, scheduler)
    except OSError as exc:
        _fail(f"--scheduler = {scheduler!r}: cannot connect ({exc})")

    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("failed {task.fields[failed]}"),
        TextColumn("{task.fields[rate]} runs/s"),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=console,
        disable=quiet or not console.is_terminal,
    )
    failed = 0
    interrupted = False
    started = time.perf_counter()
    try:
        with progress:
            bar = progress.add_task(sc.name, total=len(todo), failed=0, rate="-")
            for results in executor.run(chunked(todo, executor.workers)):
                store.write_chunk(results)
                failed += sum(1 for r in results if r.run.get("error"))
                done = progress.tasks[bar].completed + len(results)
                rate = done / max(time.perf_counter() - started, 1e-9)
                progress.update(bar, advance=len(results), failed=failed, rate=f"{rate:.1f}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        executor.close()
    frames = store.consolidate(specs)
    runs = frames["runs"]
    ok = runs[runs["error"].isna()] if "error" in runs else runs
    if len(ok):
        console.print(summary_table(ok, [key for key, _ in specs[0].swept]))
    n_failed = len(runs) - len(ok)
    backend = f"Dask scheduler {scheduler}" if scheduler else f"{executor.workers} worker(s)"
    console.print(
        f"{len(runs)} of {len(specs)} runs stored ({n_failed} failed) with {backend} "
        f"in {time.perf_counter() - started:.1f} s -> {out_dir}/"
    )
    if n_failed:
        first = runs.loc[runs["error"].notna(), "error"].iloc[0]
        console.print(f"failed runs are in runs.parquet with their error; first: {first}")
    if interrupted:
        errors.print("interrupted: run the same command again to resume", soft_wrap=True)
        raise typer.Exit(code=130)


@app.command()
def protocols() -> None:
    """List every protocol, one a line: its name, its parameters, what it does."""
    from edcbba.protocols import PROTOCOLS, protocol_parameters

    for name, cls in PROTOCOLS.items():
        params = protocol_parameters(name)
        shown = ", ".join(f"{k}={v!r}" for k, v in params.items()) or "-"
        console.print(
            f"{name}  [{shown}]  {cls.summary}", markup=False, highlight=False, soft_wrap=True
        )


@app.command()
def report(
    results: Path = typer.Argument(..., help="results folder written by 'edcbba run'"),
    out: Path | None = typer.Option(None, "--out", help="where to write [default: RESULTS]"),
) -> None:
    """Figures and REPORT.md for a results folder.

    A folder of CBBA and ED-CBBA runs on the ideal channel gets the paper's figures;
    any other (more protocols, loss, MAC) gets a protocol comparison with CIs.
    """
    import pandas as pd

    try:
        from analysis.paper import write_report
        from analysis.study import write_study_report
    except ImportError as exc:
        _fail(f"report needs the plotting extra ({exc.name} missing): pip install 'edcbba[plot]'")

    if not (results / "runs.parquet").exists():
        _fail(f"RESULTS = {str(results)!r}: no runs.parquet there (not a results folder)")
    runs = pd.read_parquet(results / "runs.parquet", columns=["protocol", "loss_p"])
    paper = set(runs["protocol"]) <= {"cbba", "ed-cbba"} and (runs["loss_p"] == 0).all()
    try:
        path = write_report(results, out) if paper else write_study_report(results, out)
    except ValueError as exc:
        _fail(str(exc))
    console.print(f"wrote {path} and {path.parent / 'figures'}/")


@app.command()
def show(
    scenario: Path = typer.Argument(..., help="scenario YAML file"),
    replicate: int = typer.Option(0, "--replicate", help="which replicate to draw"),
    point: int = typer.Option(0, "--point", help="which sweep point (0 = the first)"),
    out: Path | None = typer.Option(None, "--out", help="PNG file [default: SCENARIO-rR.png]"),
) -> None:
    """Draw one run: agents, tasks, links, each agent's path, and broadcasts per round.

    Where the scenario sweeps the protocol, every protocol is run on the same world and
    its broadcasts drawn; the allocation shown is the first protocol's.
    """
    try:
        from analysis.allocation import draw_allocation
    except ImportError as exc:
        _fail(f"show needs the plotting extra ({exc.name} is missing): pip install 'edcbba[plot]'")
    from edcbba.run import RunSpec, simulate

    try:
        sc, _ = load_scenario(scenario)
        points = sc.run_settings()
    except ScenarioError as exc:
        _fail(str(exc))
    if not 0 <= replicate < sc.replicates:
        _fail(f"--replicate = {replicate}: allowed 0..{sc.replicates - 1}")
    if not 0 <= point < len(points):
        _fail(f"--point = {point}: allowed 0..{len(points) - 1}")
    swept, resolved = points[point]
    protocols = [p for p in sc.sweep.get("algorithm.protocol", [resolved.algorithm.protocol])]
    curves: dict[str, list[int]] = {}
    drawn = None
    for protocol in protocols:
        variant = resolved.model_copy(
            update={"algorithm": resolved.algorithm.model_copy(update={"protocol": protocol})}
        )
        outcome = simulate(RunSpec(variant, replicate))
        # The last logged round is the one at whose start the run ended: nobody sent.
        curves[protocol] = [entry.broadcasts for entry in outcome.log.entries[:-1]]
        if drawn is None:
            drawn = (outcome, protocol)
    outcome, protocol = drawn
    world, states = outcome.world, outcome.states
    target = out or scenario.with_name(f"{scenario.stem}-r{replicate}.png")
    others = ", ".join(f"{k}={v}" for k, v in swept.items() if k != "algorithm.protocol")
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
    )
    console.print(f"wrote {target}")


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
            f"{int(frame['converged'].sum())}/{len(frame)}",
            f"{frame['rounds'].mean():.1f}",
            f"{frame['broadcasts'].mean():.1f}",
            f"{frame['broadcasts_total'].mean():.1f}",
            f"{frame['total_score'].mean():.1f}",
        )
    return table


def main() -> None:
    """Entry point for ``python -m edcbba``."""
    app()
