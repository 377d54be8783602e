"""``edcbba run``: a scenario's batch into a results folder, with progress and a summary."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from edcbba.experiment import Executor, chunked, default_workers, expand, make_executor
from edcbba.scenario import ScenarioError, load_scenario
from edcbba.store import ResultsStore, StoreConflict
from edcbba_cli.output import console, errors, fail
from edcbba_cli.summary import summary_table

if TYPE_CHECKING:
    from edcbba.run import RunSpec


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
        fail(str(exc))
    if workers < 0:
        fail(f"--workers = {workers}: must be 0 (one per core) or a positive count")
    if scheduler is not None and not (scheduler == "local" or "://" in scheduler):
        fail(f"--scheduler = {scheduler!r}: give tcp://HOST:PORT or 'local'")
    n_workers = workers or default_workers()
    out_dir = out if out is not None else Path("results") / sc.name
    if out_dir.exists() and not out_dir.is_dir():
        fail(f"--out = {str(out_dir)!r}: exists and is not a folder")
    store = ResultsStore(out_dir, sc, text)
    try:
        store.open(force=force)
    except StoreConflict as exc:
        fail(str(exc))
    stored = store.completed_ids()
    todo = [spec for spec in specs if spec.run_id not in stored]
    if stored:
        console.print(f"resuming: {len(specs) - len(todo)} of {len(specs)} runs already stored")
    try:
        executor = make_executor(n_workers, scheduler)
    except OSError as exc:
        fail(f"--scheduler = {scheduler!r}: cannot connect ({exc})")

    started = time.perf_counter()
    interrupted = _execute(executor, store, todo, sc.name, quiet, started)
    backend = f"Dask scheduler {scheduler}" if scheduler else f"{executor.workers} worker(s)"
    _finish(store, specs, backend, out_dir, started)
    if interrupted:
        errors.print("interrupted: run the same command again to resume", soft_wrap=True)
        raise typer.Exit(code=130)


def _progress(quiet: bool) -> Progress:
    """The progress bar: runs done, failed, rate, time spent and left."""
    return Progress(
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


def _execute(
    executor: Executor,
    store: ResultsStore,
    todo: list[RunSpec],
    name: str,
    quiet: bool,
    started: float,
) -> bool:
    """Run ``todo`` on ``executor``, storing each chunk as it completes.

    Returns:
        Whether the batch was interrupted (Ctrl-C); the executor is closed either way.
    """
    progress = _progress(quiet)
    failed = 0
    try:
        with progress:
            bar = progress.add_task(name, total=len(todo), failed=0, rate="-")
            for results in executor.run(chunked(todo, executor.workers)):
                store.write_chunk(results)
                failed += sum(1 for r in results if r.run.get("error"))
                done = progress.tasks[bar].completed + len(results)
                rate = done / max(time.perf_counter() - started, 1e-9)
                progress.update(bar, advance=len(results), failed=failed, rate=f"{rate:.1f}")
    except KeyboardInterrupt:
        return True
    finally:
        executor.close()
    return False


def _finish(
    store: ResultsStore, specs: list[RunSpec], backend: str, out_dir: Path, started: float
) -> None:
    """Consolidate the stored parts; print the summary, the run count and the first error."""
    frames = store.consolidate(specs)
    runs = frames["runs"]
    ok = runs[runs["error"].isna()] if "error" in runs else runs
    if len(ok):
        console.print(summary_table(ok, [key for key, _ in specs[0].swept]))
    n_failed = len(runs) - len(ok)
    console.print(
        f"{len(runs)} of {len(specs)} runs stored ({n_failed} failed) with {backend} "
        f"in {time.perf_counter() - started:.1f} s -> {out_dir}/"
    )
    if n_failed:
        first = runs.loc[runs["error"].notna(), "error"].iloc[0]
        console.print(f"failed runs are in runs.parquet with their error; first: {first}")
